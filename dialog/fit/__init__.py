"""Learning a domain's observation model from its session logs: ``deixis fit`` (docs/fitting.md).

- ``terms``: what a plugin declares it can fit (the hook's types) and the default terms, which
  recompile a third-party modality for every set of values;
- ``records``: session logs read into per-trial evidence, each observation in the context the
  filter read it in, with the trials' outcomes where they are known;
- ``problem``: the plugins' parameters and terms over that evidence, guarded;
- ``estimate``: maximum likelihood with the known outcomes, EM over the unknown ones;
- ``intervals``: trial-clustered (sandwich) confidence intervals;
- ``heldout``: log-likelihood and pick accuracy on trials the fit did not see;
- ``output``: the domain file with the fitted values in place;
- ``fitting``: all of it for a list of logs; ``payoff``: the study of docs/fitting.md.
"""
