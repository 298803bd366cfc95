"""One simulated trial's gaze and pointing against the items: what a reader looks at to believe the person.

``record_trial(spec, k)`` runs trial ``k`` of a run again, with the same seeds and the same
simulated participant, and keeps everything the person made and every action of the robot's;
``plot_trace`` draws, for gaze and for pointing, the angle between each ray and the direction
from the ray's origin to each item over time, with the words (said, and heard by the robot)
and the robot's actions. ``traced_trial`` chooses a trial worth looking at: the first of the
first participant in which the robot asked something, found by running them again.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from dialog.actions import PICK, Action
from dialog.errors import UserError
from dialog.model import DialogModel
from dialog.observation import Observation
from dialog.sim.runner import RunSpec, participant_size, worker_for
from dialog.sim.speech import Spoken
from dialog.sim.trial import Person, TrialResult

TRACE_SUFFIX = "-traces"


@dataclass
class Recording:
    """A person, with everything it made and every action it was told of kept on the way."""

    person: Person
    made: list[Observation] = field(default_factory=list)
    acted: list[tuple[float, Action]] = field(default_factory=list)

    def start_trial(self, desired: int, time: float) -> None:
        self.person.start_trial(desired, time)

    def observations(self, until: float) -> list[Observation]:
        out = self.person.observations(until)
        self.made.extend(out)
        return out

    def robot_acted(self, action: Action, time: float) -> None:
        self.acted.append((time, action))
        self.person.robot_acted(action, time)

    def next_time(self) -> float:
        return self.person.next_time()


@dataclass(frozen=True)
class Trace:
    model: DialogModel
    spec: RunSpec
    trial: int
    desired: int
    made: tuple[Observation, ...]
    words: tuple[Spoken, ...]
    acted: tuple[tuple[float, Action], ...]
    result: TrialResult


def record_trial(spec: RunSpec, k: int) -> Trace:
    """Trial ``k`` of ``spec`` run again by the per-trial runner, recorded (the run's own numbers
    unless the run was in lockstep)."""
    worker = worker_for(spec)
    desired = worker.prepare(k)
    recording = Recording(worker.person)
    result = worker.runner.run(recording, desired, worker.clock)
    words = tuple(worker.person.transcript)
    return Trace(worker.model, spec, k, desired, tuple(recording.made), words, tuple(recording.acted), result)


def traced_trial(spec: RunSpec) -> Trace:
    """The first trial of the first simulated participant in which the robot asked a question (else
    its first trial), recorded. The trials are run again one at a time and chosen from what they do:
    a run of many trials in lockstep (``dialog.sim.lockstep``) has the per-trial runner's trials in
    distribution, not trial for trial, so its table cannot say which trial asked."""
    first = None
    for k in range(participant_size(len(spec.loaded.items))):
        trace = record_trial(spec, k)
        if trace.result.questions > 0:
            return trace
        first = first or trace
    assert first is not None  # a participant has at least one trial
    return first


def traces_path(path: str) -> str:
    """Where ``--plot FILE.png`` puts the traces: ``FILE-traces.png``."""
    p = Path(path)
    return str(p.with_name(p.stem + TRACE_SUFFIX + (p.suffix or ".png")))


def angles(model: DialogModel, rays: list[Observation]) -> np.ndarray:
    """(m, n): the angle (rad) between each ray and the direction from its origin to each item."""
    positions = model.world.positions
    out = np.empty((len(rays), model.world.n))
    for r, o in enumerate(rays):
        origin, direction = np.asarray(o.data["origin"]), np.asarray(o.data["direction"], dtype=float)
        to_items = positions - origin
        to_items /= np.linalg.norm(to_items, axis=1, keepdims=True)
        out[r] = np.arccos(np.clip(to_items @ (direction / np.linalg.norm(direction)), -1.0, 1.0))
    return out


def plot_trace(trace: Trace, path: str, title: str) -> None:
    """Angle to each item over time for gaze and pointing, the words, and the robot's actions."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise UserError("--plot needs matplotlib: pip install 'deixis[plot]'") from None
    model = trace.model
    kinds = [k for k in ("gaze", "gesture") if any(o.kind == k for o in trace.made)]
    panels = max(1, len(kinds))
    figure, axes = plt.subplots(panels + 1, 1, figsize=(11, 2.6 * panels + 1.6), sharex=True)
    axes = list(np.atleast_1d(axes))
    end = trace.result.time_s if trace.result.timed_out else _end_time(trace)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    ids = model.item_ids
    for ax, kind in zip(axes, kinds, strict=False):
        rays = [o for o in trace.made if o.kind == kind]
        times = np.array([o.time for o in rays])
        degrees = np.degrees(angles(model, rays))
        for i in range(model.world.n):
            wanted = i == trace.desired
            ax.plot(
                times,
                degrees[:, i],
                ".",
                ms=3.5 if wanted else 2,
                color=colours[i % len(colours)],
                label=f"{ids[i]}{' (wanted)' if wanted else ''}",
                alpha=1.0 if wanted else 0.6,
            )
        threshold = getattr(getattr(model.modalities.get(kind), "config", None), "threshold", None)
        if threshold is not None:  # the robot's model reads a ray beyond it from every item as none
            ax.axhline(math.degrees(threshold), color="grey", lw=0.8, ls="--")
        ax.set_ylim(0, 25)
        ax.set_ylabel(f"{'gaze' if kind == 'gaze' else 'pointing'}: angle\nto each item (°)")
        ax.grid(alpha=0.3)
        _actions(ax, trace)
    axes[0].legend(fontsize="x-small", ncol=min(model.world.n, 6), loc="lower left", bbox_to_anchor=(0.0, 1.0))
    opened = _opened(trace)
    if opened:
        for ax in axes:
            ax.axvspan(0.0, opened, color="grey", alpha=0.12)
        axes[-1].text(
            0.02, 1.6, "the robot takes nothing in before the first word it hears (7.4.3)", fontsize="x-small"
        )
    _words(axes[-1], trace)
    axes[-1].set_xlabel("time from the end of the countdown (s)")
    axes[-1].set_xlim(0, max(end, 1.0) + 0.5)
    figure.suptitle(title, fontsize="medium")
    figure.tight_layout()
    try:
        figure.savefig(path, dpi=110)
    except OSError as exc:
        raise UserError(f"cannot write {path}: {exc.strerror or exc}") from None
    finally:
        plt.close(figure)


def _opened(trace: Trace) -> float:
    """When a trial timed from the first word heard opened (0 for one timed from the start)."""
    if trace.spec.clock != "heard":
        return 0.0
    return min((o.time for o in trace.made if o.kind == "speech"), default=0.0)


def _end_time(trace: Trace) -> float:
    picks = [t for t, a in trace.acted if a.kind == PICK]
    return picks[-1] if picks else trace.result.time_s


def _actions(ax, trace: Trace) -> None:
    """The robot's questions as shaded spans (their duration), its pick as a line."""
    model = trace.model
    for time, action in trace.acted:
        if action.is_question:
            assert action.item is not None
            ax.axvspan(time, time + model.feedback[action.kind].duration_s, color="orange", alpha=0.18)
            ax.text(time, 24, action.label(model.item_ids), fontsize="x-small", va="top", color="darkorange")
        elif action.kind == PICK:
            ax.axvline(time, color="black", lw=1.2)
            ax.text(time, 24, action.label(model.item_ids), fontsize="x-small", va="top")


def _words(ax, trace: Trace) -> None:
    """Each word from its onset to its end, and when (and as what) the robot heard it."""
    heard = [o for o in trace.made if o.kind == "speech"]
    for word in trace.words:
        y = 1.0 if word.role != "answer" else 0.6
        ax.plot([word.start, word.end], [y, y], color="tab:blue", lw=3, solid_capstyle="butt")
        ax.text(word.start, y + 0.12, word.word, fontsize="x-small", rotation=30)
    for o in heard:
        said = o.data.get("made_at", o.time)
        ax.annotate(
            " ".join(o.data.get("words", ())),
            (o.time, 0.2),
            fontsize="x-small",
            color="tab:green",
            rotation=30,
        )
        ax.plot([said, o.time], [0.35, 0.2], color="tab:green", lw=0.6)
    for time, action in trace.acted:
        if action.is_question or action.kind == PICK:
            ax.axvline(time, color="darkorange" if action.is_question else "black", lw=0.8)
    ax.set_ylim(0, 1.8)
    ax.set_yticks([0.25, 0.8])
    ax.set_yticklabels(["heard by\nthe robot", "said"], fontsize="small")
    ax.grid(alpha=0.3, axis="x")


def plot_one_trial(spec: RunSpec, path: str, label: str) -> None:
    """``--plot``'s second figure: one trial of the first simulated participant (``traced_trial``)."""
    trace = traced_trial(spec)
    wants = trace.model.item_ids[trace.desired]
    title = f"{label}: the {spec.person} person, participant 1, trial {trace.trial + 1}, wants {wants}"
    plot_trace(trace, traces_path(path), title)
