"""Feedback kinds: the robot's questions (point, look, highlight, speak, ...).

Each kind has a reward and a duration from the domain and an interpretation model
``Pr(k | j)``: how likely the person reads a question about item ``j`` as being
about item ``k`` (docs/model.md §3.3). The response modality uses that matrix.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

if TYPE_CHECKING:
    from dialog.domain.schema import Domain
    from dialog.fit.terms import FitParameter
    from dialog.world import World


class FeedbackConfig(BaseModel):
    """Options every feedback kind has; a kind's own ``Config`` subclasses this."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    enabled: bool = Field(True, description="Whether the robot may ask this kind of question.")
    reward: float = Field(-3.0, description="Reward (cost) of asking.")
    duration_s: float = Field(2.0, ge=0.0, description="Seconds the question takes.")
    answer_wait_s: float = Field(
        2.0,
        ge=0.0,
        description="Seconds the robot listens for the answer after asking before it decides again; "
        "a spoken yes/no ends it early (assumption: thesis 3.4.3 reports 1.2 s from a request's end to the robot's reaction).",
    )


@dataclass(frozen=True, eq=False)
class CompiledFeedback:
    name: str
    reward: float
    duration_s: float
    interpretation: np.ndarray  # (n, n): row j is Pr(k | question about j)
    phrases: tuple[str, ...]  # the question as a line of text, per item
    spoken: tuple[str, ...] = ()  # the question as said aloud, per item (speak)
    voice: str = "en"
    answer_wait_s: float = 2.0  # listening for the answer after the question (FeedbackConfig)

    def describe(self, item: int) -> str:
        return self.phrases[item]


ROW_SUM_TOLERANCE = 1e-6  # a row of Pr(k | j) may miss 1 by rounding, not by more


def compiled_feedback_problem(compiled: Any, n: int) -> str | None:
    """What is wrong with what a feedback kind's ``compile`` gave for ``n`` items, or None.

    Everything the response modality, the planner and every front end read from it is checked
    here, once, so that a kind's mistake is named at start-up instead of surfacing later as a
    fault of the built-in modality that reads its matrix (docs/plugins.md).
    """
    if not isinstance(compiled, CompiledFeedback):
        return f"compile should give a CompiledFeedback, not {compiled!r:.80}"
    for field, value in (("reward", compiled.reward), ("duration_s", compiled.duration_s)):
        if not isinstance(value, (int, float)) or not np.isfinite(value):
            return f"its {field} is not a finite number: {value!r:.40}"
    if not isinstance(compiled.answer_wait_s, (int, float)) or not 0 <= compiled.answer_wait_s < np.inf:
        return f"its answer_wait_s is not a finite number of seconds: {compiled.answer_wait_s!r:.40}"
    if compiled.duration_s < 0:
        return f"its duration_s is negative: {compiled.duration_s:g}"
    matrix = compiled.interpretation
    if not isinstance(matrix, np.ndarray) or matrix.shape != (n, n) or not np.issubdtype(matrix.dtype, np.number):
        shape = getattr(matrix, "shape", type(matrix).__name__)
        return f"its interpretation should be a ({n}, {n}) array of numbers (one row per item), not {shape}"
    if not np.all(np.isfinite(matrix)) or matrix.min(initial=0.0) < 0:
        return "its interpretation holds NaN, infinite or negative probabilities"
    worst = float(np.abs(matrix.sum(axis=1) - 1.0).max(initial=0.0))
    if worst > ROW_SUM_TOLERANCE:
        return f"its interpretation's rows should each sum to 1 (Pr(k | j)); one is off by {worst:.3g}"
    for field, texts in (("phrases", compiled.phrases), ("spoken", compiled.spoken)):
        if field == "spoken" and texts == ():
            continue  # optional: only a kind said aloud has them
        if not isinstance(texts, (tuple, list)) or len(texts) != n or not all(isinstance(t, str) for t in texts):
            return f"its {field} should be {n} strings, one per item, not {texts!r:.80}"
    return None


class FeedbackKind:
    name: ClassVar[str]
    spatial: ClassVar[bool] = True
    Config: ClassVar[type[FeedbackConfig]] = FeedbackConfig
    description: ClassVar[str] = ""

    def compile(self, config: Any, world: World) -> CompiledFeedback:
        raise NotImplementedError

    def perform(self, feedback: CompiledFeedback, item: int, world: World) -> str:
        """Carry out the question; return the line of text every front end shows."""
        return feedback.describe(item)

    def check_domain(self, domain: Domain, config: Any) -> Iterable[tuple[tuple[Any, ...], str]]:
        """Checks of a domain file beyond ``Config`` (phase two of ``deixis validate``): yield
        ``(key_path, message)`` pairs, the key path below this plugin's section. None by default."""
        return ()

    # Fitting (``deixis fit``, docs/fitting.md): optional, as for modalities. The answers to a
    # question are read through the kind's interpretation, so its options are fitted with the
    # modalities that read answers.

    def fit_parameters(self, config: Any) -> Sequence[FitParameter]:
        """The options of this kind's section that ``deixis fit`` may estimate; none by default."""
        return ()

    def fitted_interpretation(self, config: Any, world: World, values: Mapping[str, float]) -> np.ndarray:
        """``Pr(k | j)`` with ``values`` in place of those options (by default: compiled again)."""
        from dialog.fit.terms import with_values

        return self.compile(with_values(config, values), world).interpretation
