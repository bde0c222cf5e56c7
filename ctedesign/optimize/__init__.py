"""Design optimisation: core (DesignProblem, SLSQP and differential evolution, the result and the
problem registry) and one problem per joint, cte (CTEProblem) and wrist (WristProblem), registered
here under the names of ``optimize.problem``.

Layer 7 (optimize): imports the layers below it (errors ... spring)."""

from .core import register_problem
from .cte import CTEProblem
from .wrist import WristProblem

register_problem("cte", CTEProblem)
register_problem("wrist", WristProblem)
