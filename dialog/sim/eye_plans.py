"""The realistic person's eyes for a block of lockstep trials: ``dialog.sim.realistic.Eyes`` as arrays.

The lockstep takes no gaze the person makes (``dialog.sim.lockstep.lockstep_problem``: no eye
tracker reports it), so the eyes matter to a trial through one thing: when a request's speech
begins, ``eye_voice_s`` after the eyes land on the item for the last time, which depends on how
long the saccades before take (the main sequence: the angle from where the eyes were). This keeps
each trial's plan of fixations, their starts, targets and where they landed in time order, and plans
looks as ``Eyes.look`` does, with the same draws from the same distributions: a look at time t cuts
what was planned from t on and then saccades from the last fixation left. So the eyes are always
"where the plan's last fixation points" when a look begins, and the ends of fixations are never
needed. The angle of a saccade comes from tables of the targets' directions and tangent bases
against each other: a fixation landing at offset o (angle |o|) from target t points along
cos|o| t + sin|o| (o_x h_t + o_y v_t) / |o| (``dialog.sim.rays.offset_directions``), so its cosine
with target u is cos|o| (t·u) + sin|o| (o_x (h_t·u) + o_y (v_t·u)) / |o|.
"""

from __future__ import annotations

import math

import numpy as np

from dialog.rowwise import row_sum
from dialog.sim.arrays import cells
from dialog.sim.config import RealisticGazeConfig
from dialog.sim.rays import tangent_basis


class EyePlans:
    """The fixations planned for each trial of a block (trials × slots), the robot's face as target ``n``."""

    def __init__(self, head: np.ndarray, targets: np.ndarray, config: RealisticGazeConfig, drawn_s: float, trials: int):
        self.config, self.drawn_s = config, drawn_s  # drawn_s: how long a question holds the gaze (``GazeConfig``)
        to_targets = targets - head
        true = to_targets / np.linalg.norm(to_targets, axis=1, keepdims=True)  # (n + 1, 3)
        bases = [tangent_basis(d) for d in true]
        # [t, u]: t·u, h_t·u, v_t·u (t's direction and tangent basis against u)
        self.against = np.stack([true @ true.T, *(np.array([b[k] for b in bases]) @ true.T for k in (0, 1))], -1)
        self.face = len(targets) - 1
        self.start = np.full((trials, 32), np.inf)
        self.target = np.zeros((trials, 32), dtype=np.int64)
        # where each fixation points, landing at offset o from its target t: cos|o| t + sin|o| (o_x h_t + o_y v_t) / |o|,
        # kept as (cos|o|, sin|o| o_x / |o|, sin|o| o_y / |o|), so a saccade's cosine is a dot with ``against``
        self.mix = np.zeros((trials, 32, 3))
        self.count = np.zeros(trials, dtype=np.int64)

    def begin(self, rows: np.ndarray) -> None:
        """``Eyes.start``: a new trial, the eyes on the robot's face since ever."""
        self.start[rows] = np.inf
        self.start[rows, 0] = -np.inf
        self.target[rows, 0] = self.face
        self.mix[rows, 0] = (1.0, 0.0, 0.0)
        self.count[rows] = 1

    # one look ----------------------------------------------------------------------
    def look(self, rows, target, time, rng: np.random.Generator, after_own: bool = False) -> np.ndarray:
        """``Eyes.look(target, time)``: a saccade, then one fixation. Returns when the eyes leave it.
        ``after_own``: ``time`` is when the plan's own last fixation ends, after it began, so the look
        cuts nothing (a request's and a question's looks after their first)."""
        begin = self._saccade(rows, target, time, cut=not after_own)
        duration = self._durations(len(rows), rng)
        self._fixate(rows, target, begin, rng)
        return begin + duration

    def look_until(self, rows, target, time, until, rng: np.random.Generator) -> np.ndarray:
        """``Eyes.look(target, time, until=until)``: fixations on the target, with small saccades within
        it, until ``until`` (at least one; none begins less than a saccade before the end). Returns when
        the dwell ends.

        Several fixations a row are drawn at once (about as many as the mean dwell left holds), and only
        the rows whose dwell outlasts them go round again: the durations a row does not reach are drawn
        and dropped, which leaves those it uses distributed as ``Eyes.look``'s."""
        return self._dwell(rows, target, self._saccade(rows, target, time), until, rng)

    def _dwell(self, rows, target, landed, until, rng: np.random.Generator) -> np.ndarray:
        """``look_until`` from when the eyes land on the target."""
        c = self.config
        base, cycle = c.saccade_base_s, c.fixation_mean_s + c.saccade_base_s
        at = landed.copy()
        active = np.arange(len(rows))  # positions in ``rows`` still dwelling
        while len(active):
            begin, end = at[active], until[active]
            k = max(1, math.ceil(float(np.mean(end - begin)) / cycle) + 1)
            duration = self._durations(len(active) * k, rng).reshape(len(active), k)
            ends = begin[:, None] + duration.cumsum(axis=1) + np.arange(k) * base  # if none is cut short
            starts = ends - duration
            again = (ends < end[:, None]) & (ends + base < end[:, None])  # another fixation follows (in order)
            made = np.minimum(1 + row_sum(again[:, :-1]), k)
            self._append(rows[active], target[active], starts, made, rng)
            on = again[:, -1]
            last = made - 1
            ends_at = ends[np.arange(len(active)), last]
            start = starts[np.arange(len(active)), last]
            left = end - start
            at[active] = np.where(left > 0, np.minimum(ends_at, end), ends_at)  # the last fixation cut at ``until``
            active = active[on]
            at[active] += base
        return at

    def look_on(self, rows, target, time, rng: np.random.Generator, after_own: bool = False) -> None:
        """``Eyes.look(target, time, until=inf)``: one fixation that lasts until the next plan (``after_own``: as
        ``look``'s)."""
        self._fixate(rows, target, self._saccade(rows, target, time, cut=not after_own), rng)

    def arrival(self, rows, target, time) -> np.ndarray:
        """``Eyes.arrival``: when a saccade from the plan's last fixation, begun at ``time``, lands on ``target``."""
        c = self.config
        last = self.count[rows] - 1
        at = cells(self.start, rows, last)
        was, mix = self.target.take(at), self.mix.reshape(-1, 3).take(at, axis=0)
        against = self.against.reshape(-1, 3).take(was * len(self.against) + target, axis=0)
        cosine = np.clip(row_sum(mix * against), -1.0, 1.0)
        return time + c.saccade_base_s + c.saccade_per_degree_s * np.degrees(np.arccos(cosine))

    # a request and a question -------------------------------------------------------
    def request(self, rows, desired, others, start, referring_at, rng: np.random.Generator) -> np.ndarray:
        """``RealisticPerson._request``'s eyes: the item, each other of its kind (``others``, (m, k),
        -1 padded) with ``p_compare`` in a random order, the item again until the word that refers,
        then the listener. Returns when that word begins: ``eye_voice_s`` after the last look at the
        item began, or ``referring_at`` (the speech's own pace) if later."""
        c = self.config
        at = self.look(rows, desired, start, rng)
        if others.shape[1]:
            order = np.argsort(np.where(others >= 0, rng.random(others.shape), np.inf), axis=1, kind="stable")
            others = np.take_along_axis(others, order, axis=1)
            for j in range(others.shape[1]):
                compare = (others[:, j] >= 0) & (rng.random(len(rows)) < c.p_compare)
                at[compare] = self.look(rows[compare], others[compare, j], at[compare], rng, after_own=True)
        landed = self.arrival(rows, desired, at)  # ``at`` ends the plan's last fixation: nothing to cut
        refers = np.maximum(landed + c.eye_voice_s, referring_at)
        self._dwell(rows, desired, landed, refers, rng)
        self.look_on(rows, np.full(len(rows), self.face), refers, rng)  # may cut (no voice lag: refers = landed)
        return refers

    def attend(self, rows, reading, desired, time: float, rng: np.random.Generator) -> None:
        """``RealisticPerson._attend``: the robot began a question at ``time``; after a saccadic latency,
        the item it was read as, the desired one if that is another, then back to the robot."""
        at = np.full(len(rows), time + self.config.latency_s)
        at = self.look_until(rows, reading, at, at + self.drawn_s, rng)
        other = reading != desired
        at[other] = self.look(rows[other], desired[other], at[other], rng, after_own=True)
        self.look_on(rows, np.full(len(rows), self.face), at, rng, after_own=True)

    # the plan --------------------------------------------------------------------------
    def _saccade(self, rows, target, time, cut: bool = True) -> np.ndarray:
        """Cut each plan at ``time`` (what starts then or later is dropped: the slots from ``count`` on are
        never read again; ``cut`` False: nothing can start then, see ``look``); when the eyes land on
        ``target``. Most looks begin after the whole plan: a plan's starts are in time order (each look
        appends at or after its own time), so its last start says."""
        if not cut:
            return self.arrival(rows, target, time)
        cuts = (time <= self.start.take(cells(self.start, rows, self.count[rows] - 1))).nonzero()[0]
        if len(cuts):
            r, count = rows[cuts], self.count[rows[cuts]]
            width = int(count.max())
            planned = np.arange(width) < count[:, None]
            self.count[r] = row_sum(planned & (self.start[r, :width] < time[cuts, None]))
        return self.arrival(rows, target, time)

    def _fixate(self, rows, target, start, rng: np.random.Generator) -> None:
        """A fixation from ``start`` on each row's ``target``, appended to the plan (``_append``)."""
        self._append(rows, target, start[:, None], np.ones(len(rows), dtype=np.int64), rng)

    def _append(self, rows, target, starts, made, rng: np.random.Generator) -> None:
        """Fixations on each row's ``target`` from ``starts`` (m, k), the first ``made`` of a row, each
        landing ``landing_sd`` around an item's centre (the face: on it); appended to the plan."""
        if not len(rows):
            return
        slot = self.count[rows]
        while int((slot + made).max()) > self.start.shape[1]:
            self._grow()
        k = starts.shape[1]
        if k == 1:  # one fixation a row
            trial, at, start, on = rows, slot, starts[:, 0], target
        else:
            r_idx, j_idx = np.divmod((np.arange(k) < made[:, None]).ravel().nonzero()[0], k)
            trial, at, start, on = rows[r_idx], slot[r_idx] + j_idx, starts[r_idx, j_idx], target[r_idx]
        at = cells(self.start, trial, at)
        self.start.put(at, start)
        self.target.put(at, on)
        self.mix.reshape(-1, 3)[at] = self._landings(on, rng)  # a view: the plan's arrays are made C-contiguous
        self.count[rows] = slot + made

    def _landings(self, target, rng: np.random.Generator) -> np.ndarray:
        """Where fixations on ``target`` point (``mix``): ``landing_sd`` around an item's centre, on the face."""
        mix = np.zeros((len(target), 3))
        mix[:, 0] = 1.0
        items = (target != self.face).nonzero()[0]
        if len(items):
            offset = rng.normal(0.0, self.config.landing_sd / math.sqrt(2.0), (len(items), 2))
            angle = np.sqrt(row_sum(offset * offset))
            mix[items, 0] = np.cos(angle)
            mix[items, 1:] = offset * (np.sin(angle) / np.where(angle > 0, angle, 1.0))[:, None]
        return mix

    def _durations(self, m: int, rng: np.random.Generator) -> np.ndarray:
        """Gamma-distributed fixation durations (``dialog.sim.realistic.gamma_duration``)."""
        c = self.config
        shape = (c.fixation_mean_s / c.fixation_sd_s) ** 2
        return rng.gamma(shape, c.fixation_mean_s / shape, m)

    def _grow(self) -> None:
        pad = self.start.shape[1]
        self.start = np.pad(self.start, ((0, 0), (0, pad)), constant_values=np.inf)
        self.target = np.pad(self.target, ((0, 0), (0, pad)))
        self.mix = np.pad(self.mix, ((0, 0), (0, pad), (0, 0)))
