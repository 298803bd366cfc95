"""Summaries of simulated trials: accuracy with a Wilson interval, time, questions, participants, a plot.

A simulated participant is a run of consecutive trials that gives every item three
times, as each participant of both studies did per condition (18 trials for six
items, 4.4.2 and 7.4.2); the thesis's per-participant spreads (Table 7.1, figure 4.6)
are over such means.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from dialog.errors import UserError
from dialog.sim.runner import Trials, participant_size

Z95 = 1.959963984540054  # the 97.5 % point of the standard normal


def wilson(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson's score interval for a binomial proportion (95 % by default), within [0, 1].

    With no successes the lower bound is 0 (``centre`` and ``half`` are equal, though their rounding is not:
    5.6e-17 for 0 of 3), and with all successes the upper bound is 1, so both are set there exactly."""
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    low = 0.0 if successes == 0 else max(0.0, centre - half)
    high = 1.0 if successes == n else min(1.0, centre + half)
    return (low, high)


def participants(trials: Trials, size: int) -> tuple[np.ndarray, np.ndarray]:
    """Per-participant accuracy and mean time, ``size`` consecutive trials each (the last may be short)."""
    starts = range(0, len(trials), size)
    accuracy = np.array([trials.correct[s : s + size].mean() for s in starts])
    time = np.array([trials.time_s[s : s + size].mean() for s in starts])
    return accuracy, time


def _sd(values: np.ndarray) -> float:
    return float(np.std(values, ddof=1)) if len(values) > 1 else 0.0


@dataclass(frozen=True)
class Summary:
    trials: int
    correct: int
    accuracy: float
    accuracy_ci95: tuple[float, float]
    mean_time_s: float
    sd_time_s: float
    mean_questions: float
    timeouts: int
    participants: int
    participant_accuracy_sd: float
    participant_time_sd_s: float

    def to_json(self) -> dict:
        return {
            "accuracy": self.accuracy,
            "accuracy_ci95": list(self.accuracy_ci95),
            "mean_time_s": self.mean_time_s,
            "sd_time_s": self.sd_time_s,
            "mean_questions": self.mean_questions,
            "trials": self.trials,
            "correct": self.correct,
            "timeouts": self.timeouts,
            "participants": self.participants,
            "participant_accuracy_sd": self.participant_accuracy_sd,
            "participant_time_sd_s": self.participant_time_sd_s,
        }


def summarise(trials: Trials, items: int) -> Summary:
    correct = int(trials.correct.sum())
    accuracy, time = participants(trials, participant_size(items))
    return Summary(
        trials=len(trials),
        correct=correct,
        accuracy=correct / len(trials),
        accuracy_ci95=wilson(correct, len(trials)),
        mean_time_s=float(trials.time_s.mean()),
        sd_time_s=_sd(trials.time_s),
        mean_questions=float(trials.questions.mean()),
        timeouts=int(trials.timed_out.sum()),
        participants=len(accuracy),
        participant_accuracy_sd=_sd(accuracy),
        participant_time_sd_s=_sd(time),
    )


def percent(x: float) -> str:
    return f"{100 * x:.1f} %"


def accuracy_text(s: Summary) -> str:
    low, high = s.accuracy_ci95
    return f"{percent(s.accuracy)} [{100 * low:.1f}, {100 * high:.1f}]"


def time_text(s: Summary) -> str:
    return f"{s.mean_time_s:.2f} ± {s.sd_time_s:.2f} s"


def plot_participants(groups: dict[str, tuple[np.ndarray, np.ndarray]], path: str, title: str) -> None:
    """Accuracy against time per simulated participant, with a one-SD ellipse per group (figure 4.6)."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        from matplotlib.patches import Ellipse
    except ImportError:
        raise UserError("--plot needs matplotlib: pip install 'deixis[plot]'") from None
    figure, axes = plt.subplots(figsize=(7, 5))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for k, (label, (accuracy, time)) in enumerate(groups.items()):
        colour = colours[k % len(colours)]
        axes.scatter(time, 100 * accuracy, s=18, color=colour, alpha=0.7, label=f"{label} ({len(time)})")
        if len(time) > 2:
            points = np.column_stack([time, 100 * accuracy])
            values, vectors = np.linalg.eigh(np.cov(points, rowvar=False))
            values = np.clip(values, 0.0, None)
            angle = math.degrees(math.atan2(vectors[1, 1], vectors[0, 1]))
            width, height = 2 * math.sqrt(values[1]), 2 * math.sqrt(values[0])
            axes.add_patch(
                Ellipse(
                    points.mean(axis=0),
                    width,
                    height,
                    angle=angle,
                    fill=False,
                    color=colour,
                    lw=1.5,
                )
            )
    axes.set_xlabel("mean interaction time per participant (s)")
    axes.set_ylabel("accuracy per participant (%)")
    axes.set_title(title)
    axes.legend(fontsize="small")
    axes.grid(alpha=0.3)
    figure.tight_layout()
    try:
        figure.savefig(path, dpi=120)
    except OSError as exc:
        raise UserError(f"cannot write {path}: {exc.strerror or exc}") from None
    finally:
        plt.close(figure)
