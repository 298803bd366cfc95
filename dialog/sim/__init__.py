"""Simulated people and the thesis's user studies in simulation (docs/simulation.md).

``config`` holds the person's parameters (a domain's ``simulation`` section), ``person``
the person, ``trial`` one trial against a policy, ``runner`` many trials on many cores,
``study`` the studies' conditions and the thesis's figures, ``report`` tables and plots.
"""
