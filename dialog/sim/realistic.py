"""The ``realistic`` simulated person: fixations and saccades, eyes ahead of the voice, errors that last.

What differs from the simple person (``dialog.sim.person``); every parameter is in the domain's
``simulation.realistic`` section, with its source (docs/simulation.md):

- **Gaze moves in fixations** (gamma-distributed durations, mean 275 ms) with saccades between
  them (main-sequence durations). To ask for an item the person looks at it, at each other item
  of its kind that the request must tell it from (each with ``p_compare``), and back at it; the
  first word that refers begins ``eye_voice_s`` after that last look began (Griffin & Bock 2000),
  so the speech starts when the eyes allow. From that word on the person looks at the robot, the
  listener. A question draws the gaze, after a saccadic latency, to the item the person read it
  as (7.3.2), then to the desired item if that is another, then back to the robot.
- **The eye tracker** reports a ray every ``1 / frame_hz`` s wherever the eyes are, the robot's
  face included: the fixation's direction (landing somewhere on the object), the person's
  calibration offset (drawn once per person and held for the session) and frame noise. The eyes
  move alike with or without a tracker: ``gaze.enabled`` says only whether one reports them, so
  the speech's timing does not depend on it.
- **Pointing**, on top of the simple person's held aim and frame jitter, has the person's own
  bias and the skeleton tracker's error for that person (both held for the session) and a slow
  drift within each held gesture (an Ornstein-Uhlenbeck process); rays come at the Kinect's 30 Hz.

``meet(rng)`` draws a participant's offsets; the runner calls it for each simulated participant
with a generator of that participant's own, so that results do not depend on the workers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from dialog.model import DialogModel
from dialog.observation import Observation, ray
from dialog.sim.config import RealisticConfig, RealisticGazeConfig, SimulationConfig
from dialog.sim.person import SimulatedPerson
from dialog.sim.rays import RayMaker, Segment, offset_directions, tangent_basis
from dialog.world import World


def isotropic(rms: float, rng: np.random.Generator, size: int | None = None) -> np.ndarray:
    """2-D angular offsets whose RMS length is ``rms`` (each axis ``rms / √2``)."""
    shape = (2,) if size is None else (size, 2)
    return rng.normal(0.0, rms / math.sqrt(2.0), shape)


def gamma_duration(mean: float, sd: float, rng: np.random.Generator) -> float:
    """A gamma-distributed duration with the given mean and SD (shape (mean / sd)²)."""
    shape = (mean / sd) ** 2
    return float(rng.gamma(shape, mean / shape))


def unit(vector: np.ndarray) -> np.ndarray:
    return vector / np.linalg.norm(vector)


def participant_offsets(config: RealisticConfig, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A participant's eye-tracker calibration and pointing offset (the person's bias plus the skeleton
    tracker's error for their body), each a 2-D angle held for the session, drawn in this order."""
    calibration = isotropic(config.gaze.calibration_sd, rng)
    pointing = isotropic(config.gesture.person_sd, rng) + isotropic(config.gesture.tracker_sd, rng)
    return calibration, pointing


def same_kind(world: World) -> list[list[int]]:
    """Per item, the other items of its kind (the same first word, its noun): what a request for it must
    tell it from, and so what the eyes compare it with."""
    nouns = [item.words[0] if item.words else None for item in world.items]
    return [[k for k in range(world.n) if k != i and nouns[k] == nouns[i]] for i in range(world.n)]


def drift_frames(last: np.ndarray, shocks: np.ndarray, keep: float) -> np.ndarray:
    """An Ornstein-Uhlenbeck drift through frames: ``shocks`` (frames, gestures, 2) give the drift
    of each frame, each keeping ``keep`` of the one before; a gesture whose ``last`` drift (gestures, 2)
    is NaN has had no frame yet, and its first frame draws from the stationary distribution. Frames
    come first so that each step of the chain works on one contiguous slab of every gesture's drift."""
    drift = np.empty_like(shocks)
    if not len(shocks):
        return drift
    fresh = math.sqrt(1 - keep * keep)
    drift[0] = np.where(np.isnan(last), shocks[0], keep * last + fresh * shocks[0])
    for k in range(1, len(shocks)):
        np.multiply(drift[k - 1], keep, out=drift[k])
        drift[k] += fresh * shocks[k]
    return drift


@dataclass
class Fixation:
    """The eyes rest on ``target`` (an item's index, or -1: the robot's face) from ``start`` to ``end``."""

    start: float
    end: float
    target: int
    direction: np.ndarray  # where the eyes point, the landing offset included
    basis: tuple[np.ndarray, np.ndarray]


@dataclass
class Eyes:
    """Where the eyes point through a trial, and the eye tracker's rays of them.

    The plan is a list of fixations; between two, a saccade, whose rays turn from the one to the
    other. A new plan from time t cuts the old one there (``look``).
    """

    head: np.ndarray
    targets: np.ndarray  # (n + 1, 3): the items, then the robot's face (index -1)
    config: RealisticGazeConfig
    calibration: np.ndarray = field(default_factory=lambda: np.zeros(2))
    fixations: list[Fixation] = field(default_factory=list)
    next_time: float = 0.0
    end: float = math.inf
    kind: str = "gaze"

    def start(self, time: float, rng: np.random.Generator) -> None:
        """A new trial at ``time``: the eyes on the robot, the tracker's next ray at ``time``."""
        self.fixations = [self._fixation(-1, -math.inf, math.inf, rng)]
        self.next_time = time

    def _fixation(self, target: int, start: float, end: float, rng: np.random.Generator) -> Fixation:
        true = unit(self.targets[target] - self.head)
        basis = tangent_basis(true)
        landing = isotropic(self.config.landing_sd, rng) if target >= 0 else np.zeros(2)
        direction = offset_directions(true, basis, landing[None, :])[0]
        return Fixation(start, end, target, direction, basis)

    def where(self, time: float) -> np.ndarray:
        """The direction of the fixation going on at ``time``, or of the last one before it."""
        before = [f for f in self.fixations if f.start <= time]
        return before[-1].direction

    def arrival(self, target: int, time: float) -> float:
        """When a saccade that starts at ``time`` lands on ``target``: the main sequence's duration."""
        c = self.config
        amplitude = math.degrees(math.acos(np.clip(self.where(time) @ unit(self.targets[target] - self.head), -1, 1)))
        return time + c.saccade_base_s + c.saccade_per_degree_s * amplitude

    def look(
        self, target: int, time: float, rng: np.random.Generator, until: float | None = None
    ) -> tuple[float, float]:
        """A saccade at ``time`` to ``target``, then fixations on it until ``until`` (at least one; None:
        one; inf: until the next plan). Whatever was planned from ``time`` on is cut. Returns when the
        eyes arrive and when they leave."""
        self.fixations = [f for f in self.fixations if f.start < time]
        self.fixations[-1].end = min(self.fixations[-1].end, time)
        begin = self.arrival(target, time)
        if until == math.inf:
            self.fixations.append(self._fixation(target, begin, math.inf, rng))
            return begin, math.inf
        c, at = self.config, begin
        while True:
            duration = gamma_duration(c.fixation_mean_s, c.fixation_sd_s, rng)
            if until is not None and until > at:
                duration = min(duration, until - at)
            self.fixations.append(self._fixation(target, at, at + duration, rng))
            at += duration
            if until is None or at >= until:
                return begin, at
            if at + c.saccade_base_s >= until:  # no time left to refixate: the dwell ends here
                return begin, at
            at += c.saccade_base_s  # a small saccade within the object, and another fixation on it

    def frames(self, until: float, rng: np.random.Generator) -> list[Observation]:
        """The tracker's rays from ``next_time`` up to ``until``."""
        period = 1.0 / self.config.frame_hz
        count = math.floor((until - self.next_time) / period + 1e-9) + 1
        if count <= 0:
            return []
        times = self.next_time + period * np.arange(count)
        self.next_time = float(times[-1] + period)
        directions, bases = self._directions(times)
        offsets = self.calibration + isotropic(self.config.precision_sd, rng, count)
        turned = offset_directions(directions, bases, offsets)
        head = self.head.tolist()
        return [ray("gaze", head, d, float(t), "sim") for t, d in zip(times, turned.tolist(), strict=True)]

    def _directions(self, times: np.ndarray) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray]]:
        """Where the eyes point at each time (m, 3), and a tangent basis for each (the fixation's)."""
        starts = np.array([f.start for f in self.fixations])
        ends = np.array([f.end for f in self.fixations])
        dirs = np.array([f.direction for f in self.fixations])
        b0 = np.array([f.basis[0] for f in self.fixations])
        b1 = np.array([f.basis[1] for f in self.fixations])
        i = np.searchsorted(starts, times, side="right") - 1  # the last fixation begun (the first starts at -inf)
        out = dirs[i].copy()
        moving = (times >= ends[i]) & (i + 1 < len(starts))  # between two fixations: a saccade
        if moving.any():
            j = i[moving]
            span = starts[j + 1] - ends[j]
            share = np.clip((times[moving] - ends[j]) / np.where(span > 0, span, 1.0), 0.0, 1.0)[:, None]
            mixed = (1 - share) * dirs[j] + share * dirs[j + 1]
            out[moving] = mixed / np.linalg.norm(mixed, axis=1, keepdims=True)
        return out, (b0[i], b1[i])


@dataclass
class HeldGesture(Segment):
    """A pointing gesture: the simple person's held aim and jitter, plus the person's session-long
    offset and a slow drift (Ornstein-Uhlenbeck: each frame keeps ``exp(-Δ/τ)`` of the last)."""

    person: np.ndarray = field(default_factory=lambda: np.zeros(2))
    drift_sd: float = 0.0
    drift_s: float = 1.0
    drift: np.ndarray | None = None

    def offsets(self, count: int, rng: np.random.Generator) -> np.ndarray:
        shocks = isotropic(self.drift_sd, rng, count)[:, None]
        last = np.full((1, 2), np.nan) if self.drift is None else self.drift[None]
        drift = drift_frames(last, shocks, math.exp(-self.period / self.drift_s))[:, 0]
        self.drift = drift[-1]
        return self.person + drift + super().offsets(count, rng)


class RealisticPerson(SimulatedPerson):
    name = "realistic"

    def __init__(self, model: DialogModel, config: SimulationConfig, rng: np.random.Generator):
        super().__init__(model, config, rng)
        world, realistic = model.world, config.realistic
        self.eyes: Eyes | None = None
        if world.spatial:
            self.eyes = Eyes(world.head, np.vstack([world.positions, world.face]), realistic.gaze)
        if self.pointing is not None:  # the simple person's ray maker, at the skeleton tracker's rate
            gesture = config.gesture.model_copy(update={"frame_hz": realistic.gesture.frame_hz})
            self.pointing = RayMaker(world, gesture, "gesture")
        self.kinds = same_kind(world)
        self.pointing_offset = np.zeros(2)
        self.meet(rng)

    def meet(self, rng: np.random.Generator) -> None:
        """A new participant: their eye tracker's calibration, their pointing bias and their skeleton's error."""
        calibration, self.pointing_offset = participant_offsets(self.config.realistic, rng)
        if self.eyes is not None:
            self.eyes.calibration = calibration

    def start_trial(self, desired: int, time: float) -> None:
        if self.eyes is not None:
            self.eyes.start(time, self.rng)
        super().start_trial(desired, time)
        if self.eyes is not None and self.looking is not None:
            self._rays.append(self.eyes)

    def _request(self, start: float, first: bool) -> None:
        """Look at the item, at the others of its kind, back at it; name it ``eye_voice_s`` later."""
        request = self.speaker.request(self.desired, first, self._item_words, self.rng)
        self._item_words = request.item_words
        lead = request.referring / self.config.speech.words_per_s  # the words before the one that refers
        refers = start + lead
        if self.eyes is not None:
            eyes, c = self.eyes, self.config.realistic.gaze
            at = eyes.look(self.desired, start, self.rng)[1]
            for other in self.rng.permutation(self.kinds[self.desired]):
                if self.rng.random() < c.p_compare:
                    at = eyes.look(int(other), at, self.rng)[1]
            refers = max(eyes.arrival(self.desired, at) + c.eye_voice_s, refers)
            eyes.look(self.desired, at, self.rng, until=refers)
            eyes.look(-1, refers, self.rng, until=math.inf)  # then at the listener
        spoken = self._say(request.words, refers - lead)
        g = self.config.gesture
        if self.pointing is not None and self.rng.random() < g.p_point:
            stroke = spoken[request.referring].start + g.onset_s
            self._rays.append(self._gesture(stroke))

    def _gesture(self, start: float) -> HeldGesture:
        assert self.pointing is not None
        plain = self.pointing.segment(self.desired, start, self.config.gesture.hold_s, self.rng)
        r = self.config.realistic.gesture
        return HeldGesture(**vars(plain), person=self.pointing_offset, drift_sd=r.drift_sd, drift_s=r.drift_s)

    def _attend(self, reading: int, time: float) -> None:
        """Gaze follows the question to the item read (7.3.2), to the desired one if that is another, then
        back to the robot."""
        if self.eyes is None:
            return
        eyes, c = self.eyes, self.config.realistic.gaze
        at = eyes.look(reading, time + c.latency_s, self.rng, until=time + c.latency_s + self.config.gaze.drawn_s)[1]
        if reading != self.desired:
            at = eyes.look(self.desired, at, self.rng)[1]
        eyes.look(-1, at, self.rng, until=math.inf)
