"""Learning a domain's observation model from its session logs: ``deixis fit`` (docs/fitting.md).

- ``terms``: what a modality or feedback kind declares to be fitted (the plugin hook) and the
  generic fallback that recompiles a third-party modality for every set of values;
- ``records``: session logs read into per-trial evidence, each observation in the context it
  was read in (``logs``);
- ``estimate``: maximum likelihood, with the known outcomes and EM over the unknown ones;
- ``intervals``: trial-clustered (sandwich) confidence intervals;
- ``heldout``: log-likelihood and pick accuracy on trials the fit did not see;
- ``output``: the domain file with the fitted values in place.
"""
