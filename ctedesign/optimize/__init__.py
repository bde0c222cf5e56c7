"""Design optimisation: core (DesignProblem, SLSQP and differential evolution, the result and the
problem registry) and one problem per joint, cte (CTEProblem, or RequirementProblem for a design from its requirement) and wrist (WristProblem), registered
here under the names of ``optimize.problem``.

Layer 7 (optimize): imports the layers below it (errors ... spring)."""

from .core import register_problem
from .cte import CTEProblem
from .requirement import RequirementProblem
from .wrist import WristProblem


def cte_problem(study, progress=None):
    """The CTE problem of a study: over its [optimize.variables], or without them a design from
    its requirement (:mod:`ctedesign.optimize.requirement`)."""
    return (RequirementProblem if study.optimize.from_requirement else CTEProblem)(study, progress)


register_problem("cte", cte_problem)
register_problem("wrist", WristProblem)
