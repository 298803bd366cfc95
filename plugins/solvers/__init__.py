"""The built-in solvers: sparse sampling, Perseus, QMDP and the user studies' baselines."""

from dialog import hookimpl
from plugins.solvers.baselines import AlwaysAsk, NoFeedback
from plugins.solvers.perseus import Perseus
from plugins.solvers.qmdp import Qmdp
from plugins.solvers.sparse_sampling import SparseSampling


@hookimpl
def register_solvers(register):
    for solver in (SparseSampling(), Perseus(), Qmdp(), NoFeedback(), AlwaysAsk()):
        register(solver)
