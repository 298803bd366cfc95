"""The ``gesture`` and ``gaze`` modalities: rays at items (docs/model.md §3.4).

``θ_i`` is the angle between the observed ray and the ray from its origin to item
``i``'s centre. ``Pr(g | i_d) = p_g N(θ_{i_d}; 0, σ²)`` for a ray, ``1 - p_g`` for none
(eq. 4.7, 7.9, 7.10); a ray more than ``threshold`` from every item is no gesture
(4.3.2, eq. 3.5). Several rays in one step (chapter 3's two arms) are independent
(eq. 3.2). Gaze is the same model, ignored for ``ignore_after_question_s`` after the
robot asks (gaze is drawn to the referenced item, 7.3.2). A ray with no usable direction
or origin (zero length, NaN: a tracker's bad frame) is no ray, not a reason to disable
the modality.

**Correlated frames** (``evidence``, not in the thesis): a tracker reports 14-30 rays a second,
and the thesis's filter multiplies them as independent (``frames``, the default). Real frames are
not: a fixation or a held gesture keeps its error for a while (docs/simulation.md). With
``effective`` the evidence of an interval is worth at most one independent ray per
``correlation_s``: each frame's log-likelihood is scaled by ``min(1, 1 / (frame_hz ·
correlation_s))``, the effective sample size of a frame, and the planners' one ray per step by
``min(1, 1 / (rate_hz · correlation_s))``, so that they expect what the filter will take in.

Sampling (the planners, the simulated person): with probability p_g a ray from the
configured origin whose angle to the true direction is ``|N(0, σ²)|``, turned about
it by a uniform angle. The planners draw from a bank of such rays made once per item.
A chat ``/point ITEM`` starts at that origin too, so a ray typed at an item is the model's
ideal ray at it (FETCH: head through the item, eq. 4.7; PVD: from the hand).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator

from dialog import hookimpl
from dialog.context import BatchContext, StepContext
from dialog.fit.terms import FitParameter, Records, arrival_log_likelihood
from dialog.modality import (
    ChatCommand,
    ChatCommandError,
    CompileContext,
    CompiledModality,
    Modality,
    frozen,
)
from dialog.observation import Observation, ray
from dialog.rowwise import row_max
from dialog.world import World

LOG_SQRT_2PI = 0.5 * np.log(2 * np.pi)


# A ray's direction resolves angles to about 1e-8 rad (the arccos of a dot product a rounding
# error from 1): a sigma or threshold below this would make every ray, even one typed straight at
# an item, impossible or no ray at all. A sigma far beyond pi is a flat distribution already, and
# past about 1e307 the angles sampled with it overflow.
FINEST_ANGLE = 1e-6
WIDEST_SIGMA = 1e6
# bounds of ``effective`` evidence: a frame's weight 1 / (frame_hz · correlation_s) stays above 1e-9,
# never 0 (0 · log 0 would be NaN)
MAX_CORRELATION_S = 86_400.0
MAX_FRAME_HZ = 10_000.0


class RayConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)
    sigma: float = Field(
        0.15,
        gt=0.0,
        description="Standard deviation of the angle, radians, 1e-6 to 1e6 (finer than a ray's direction "
        "resolves, or wider than flat) (FETCH 0.15, PVD 0.06).",
    )
    p_g: float = Field(0.1, ge=0.0, le=1.0, description="Probability that a step has a ray (FETCH 0.1, PVD 0.3).")
    threshold: float = Field(
        0.3, gt=0.0, description="A ray further than this (radians, finite, at least 1e-6) from every item is none."
    )
    origin: Literal["head", "hand", "elbow"] = Field(
        "hand", description="Where the model's rays start: sampled ones and those typed with a chat command."
    )
    ignore_after_question_s: float = Field(
        0.0, ge=0.0, description="Seconds after a question during which rays are ignored."
    )
    evidence: Literal["frames", "effective"] = Field(
        "frames",
        description="frames: every ray is independent evidence (the thesis); effective: rays within "
        "correlation_s of each other count as one (frames down-weighted by their effective sample size).",
    )
    correlation_s: float = Field(
        2.0,
        gt=0.0,
        le=MAX_CORRELATION_S,
        description="effective: how long a ray's error lasts, seconds, at most a day (a held gesture: "
        "the simulated person's hold, docs/simulation.md).",
    )
    frame_hz: float = Field(
        30.0,
        gt=0.0,
        le=MAX_FRAME_HZ,
        description="effective: the tracker's rays per second, at most 10,000 (Kinect: 30).",
    )

    @field_validator("sigma", "threshold")
    @classmethod
    def _resolvable(cls, angle: float) -> float:
        if angle < FINEST_ANGLE:
            raise ValueError(f"at least {FINEST_ANGLE:g} rad: a ray's direction resolves angles to about 1e-8 rad")
        return angle

    @field_validator("sigma")
    @classmethod
    def _not_flat(cls, sigma: float) -> float:
        if sigma > WIDEST_SIGMA:
            raise ValueError(f"at most {WIDEST_SIGMA:g} rad: far beyond pi the Gaussian is flat already")
        return sigma


class GazeConfig(RayConfig):
    sigma: float = Field(0.02, gt=0.0, description="Standard deviation of the angle, radians, 1e-6 to 1e6 (PVD 0.02).")
    p_g: float = Field(0.8, ge=0.0, le=1.0, description="Probability that a step has a gaze ray (PVD p_e = 0.8).")
    origin: Literal["head", "hand", "elbow"] = Field(
        "head", description="Where the model's rays start: sampled ones and those typed with a chat command."
    )
    ignore_after_question_s: float = Field(
        1.0, ge=0.0, description="Gaze is ignored this long after a question (7.3.2)."
    )
    correlation_s: float = Field(
        0.275,
        gt=0.0,
        le=MAX_CORRELATION_S,
        description="effective: how long a gaze ray's error lasts, seconds: one fixation (Rayner 1998, "
        "table 1: 275 ms in visual search).",
    )
    frame_hz: float = Field(
        30.0,
        gt=0.0,
        le=MAX_FRAME_HZ,
        description="effective: the eye tracker's rays per second (HoloLens 2: about 30).",
    )


def evidence_weights(config: RayConfig, rate_hz: float) -> tuple[float, float]:
    """The weights of one frame's log-likelihood and of the planners' one ray per step: 1 for
    ``frames``; for ``effective``, at most one independent ray per ``correlation_s``."""
    if config.evidence == "frames":
        return 1.0, 1.0
    per_frame = min(1.0, 1.0 / config.frame_hz / config.correlation_s)
    return per_frame, min(1.0, 1.0 / rate_hz / config.correlation_s)


def ray_origin(world: World, origin: str) -> np.ndarray:
    point = {"head": world.head, "hand": world.hand, "elbow": world.elbow}[origin]
    if point is None:
        raise ValueError(f"the layout has no person.{origin}")
    return point


def on_an_item(origin: Sequence[float] | np.ndarray, items: dict[str, Sequence[float]]) -> str | None:
    """The id of an item at exactly ``origin`` (a ray from there to it has no direction), or None."""
    return next((item for item, at in items.items() if tuple(map(float, at)) == tuple(map(float, origin))), None)


def joint_on_item_message(layout: str, joint: str, item: str) -> str:
    return f"layouts.{layout}.person.{joint} is at item {item}'s position: rays from it have no direction"


def cross_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``np.cross`` of two arrays of rows of 3-vectors (m, 3), spelled out: the same products and
    differences, so the same numbers, without its axis handling (a fifth of a sampled ray's cost)."""
    a0, a1, a2 = a[:, 0], a[:, 1], a[:, 2]
    b0, b1, b2 = b[:, 0], b[:, 1], b[:, 2]
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    np.subtract(a1 * b2, a2 * b1, out=out[:, 0])
    np.subtract(a2 * b0, a0 * b2, out=out[:, 1])
    np.subtract(a0 * b1, a1 * b0, out=out[:, 2])
    return out


def perturb(directions: np.ndarray, sigma: float, rng: np.random.Generator) -> np.ndarray:
    """Turn each unit direction (m, 3) by an angle |N(0, σ²)| about a uniform axis."""
    return turn(tangent_frames(directions), sigma, rng)


def tangent_frames(directions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each direction (m, 3) made unit, ``d``, and two unit vectors ``u``, ``v`` perpendicular to it
    and to each other: what ``perturb`` turns a direction about. Row by row, so a table of them (a
    ray model's directions to its items) gives any rows' frames, the same numbers."""
    d = directions / np.linalg.norm(directions, axis=1, keepdims=True)
    helper = np.where(np.abs(d[:, :1]) < 0.9, np.array([[1.0, 0, 0]]), np.array([[0, 1.0, 0]]))
    u = cross_rows(d, helper)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    return d, u, cross_rows(d, u)


def turn(frames: tuple[np.ndarray, np.ndarray, np.ndarray], sigma: float, rng: np.random.Generator) -> np.ndarray:
    """``perturb`` of the directions whose ``tangent_frames`` are ``frames``."""
    d, u, v = frames
    theta = np.abs(rng.normal(0.0, sigma, len(d)))[:, None]
    phi = rng.uniform(0, 2 * np.pi, len(d))[:, None]
    return np.cos(theta) * d + np.sin(theta) * (np.cos(phi) * u + np.sin(phi) * v)


def _unit_rows(vectors: np.ndarray) -> np.ndarray:
    """Rows scaled to length 1; a zero row (an item at the ray's origin) stays zero, 90° from every ray."""
    length = np.linalg.norm(vectors, axis=1, keepdims=True)
    return np.divide(vectors, length, out=np.zeros_like(vectors), where=length > 0)


def _person_points(world: World) -> list[np.ndarray]:
    return [p for p in (world.head, world.hand, world.elbow) if p is not None]


class CompiledRay(CompiledModality):
    def __init__(self, config: RayConfig, world: World, kind: str):
        self.config, self.world, self.kind = config, world, kind
        self.positions = world.positions
        self.origin = ray_origin(world, config.origin)
        if not (np.all(np.isfinite(self.positions)) and np.all(np.isfinite(self.origin))):
            raise ValueError(f"layout {world.layout_name!r} has a position that is not a finite number")
        item = on_an_item(self.origin, dict(zip(world.item_ids, self.positions.tolist(), strict=True)))
        if item is not None:  # the model's rays at that item would have no direction
            raise ValueError(joint_on_item_message(str(world.layout_name), config.origin, item))
        self.unit_to_items = _unit_rows(self.positions - self.origin)  # from the model's origin
        self._frames = tangent_frames(self.unit_to_items)  # what a sampled ray at each item turns about
        self.log_gauss_norm = -np.log(config.sigma) - LOG_SQRT_2PI
        self._bank: np.ndarray | None = None
        self._bank_rows: np.ndarray = np.empty((0, world.n))
        self.depends_on_context = config.ignore_after_question_s > 0
        # compiled once for log_likelihood: unit vectors to the items from the person's head, hand
        # and elbow (where rays start), the constants of the Gaussian, read-only constant rows
        self._units = {tuple(map(float, o)): _unit_rows(self.positions - o) for o in _person_points(world)}
        self._log_peak = float(np.log(config.p_g)) + self.log_gauss_norm if config.p_g > 0 else -np.inf
        self._half_precision = 1.0 / (2.0 * config.sigma**2)
        # every item more than ``threshold`` away <=> every cosine below cos(threshold)
        self._far_cos = float(np.cos(config.threshold)) if config.threshold < np.pi else -np.inf
        self._none = frozen(np.full(world.n, np.log1p(-config.p_g) if config.p_g < 1 else -np.inf))
        self._ignore = frozen(np.zeros(world.n))
        # the weight of a frame's log-likelihood, and of the planners' one ray per step (1: independent)
        self.frame_weight, self.step_weight = evidence_weights(config, world.domain.rate_hz)

    def _ignored(self, ctx: StepContext) -> bool:
        return ctx.since_question < self.config.ignore_after_question_s

    def _log_rays(self, angles: np.ndarray) -> np.ndarray:
        """Log-likelihood rows for rays with the given angles (m, n) to every item."""
        far = np.all(angles > self.config.threshold, axis=-1, keepdims=True)
        return np.where(far, self._none, self._log_peak - angles**2 * self._half_precision)

    def log_likelihood(self, observations: Sequence[Observation], ctx: StepContext) -> np.ndarray:
        if self._ignored(ctx):
            return self._ignore
        if not observations:
            return self._none
        if len(observations) > 2:  # a held gesture: many rays a step, one matrix product
            total = self._log_many(observations)
        else:  # several rays (two arms) multiply, eq. 3.2
            total = self._log_ray(observations[0].data["origin"], observations[0].data["direction"])
            for observation in observations[1:]:
                total = total + self._log_ray(observation.data["origin"], observation.data["direction"])
        return total if self.frame_weight == 1.0 else total * self.frame_weight

    def _log_many(self, observations: Sequence[Observation]) -> np.ndarray:
        """The sum of ``_log_ray`` over the rays, those from the person's joints in one product."""
        total = np.zeros(self.world.n)
        by_origin: dict[tuple, list] = {}
        for observation in observations:
            origin, direction = tuple(observation.data["origin"]), observation.data["direction"]
            length = math.hypot(*direction)
            if not 0.0 < length < math.inf:
                total += self._none
            elif origin in self._units:
                by_origin.setdefault(origin, []).append([d / length for d in direction])
            else:
                total += self._log_ray(origin, direction)
        for origin, directions in by_origin.items():
            rows, far = self.joint_ray_rows(origin, np.asarray(directions))
            if far.any():  # 0 · log(1 - p_g) would be NaN at p_g = 1
                total += far.sum() * self._none
            total += rows[~far].sum(axis=0)
        return total

    def joint_ray_rows(self, origin: tuple[float, ...], directions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per-ray log-likelihood rows (k, n) of unit ``directions`` (k, 3) from one of the person's
        joints (``origin``, a key of the compiled unit vectors), before ``frame_weight``, and which
        rays are no gesture (``far``: their rows are left as computed; the caller counts ``_none``).
        ``_log_many`` sums them; the lockstep simulator (``dialog.sim.lockstep``) reads them per ray."""
        cos = np.clip(directions @ self._units[origin].T, -1.0, 1.0)  # (k, n)
        far = row_max(cos) < self._far_cos
        theta = np.arccos(cos)
        return self._log_peak - theta * theta * self._half_precision, far

    def refers_to_an_item(self, observations: Sequence[Observation], ctx: StepContext) -> bool:
        """A ray within ``threshold`` of an item is a gesture at it (4.3.2), however alike the items
        look along it; one the question's window ignores is not heeded at all."""
        if self._ignored(ctx):
            return False
        for observation in observations:
            cos = self._cosines(observation.data["origin"], observation.data["direction"])
            if cos is not None and cos.max() >= self._far_cos:
                return True
        return False

    def _cosines(self, origin: Sequence[float], direction: Sequence[float]) -> np.ndarray | None:
        """The cosines of a ray's angles to every item; None for a ray with no usable direction or
        origin (zero, NaN), which is no ray."""
        dx, dy, dz = direction
        length = math.hypot(dx, dy, dz)
        if not 0.0 < length < math.inf:
            return None
        units = self._units.get(tuple(origin))  # a float and a numpy float of one value hash alike
        if units is None:  # a ray from anywhere else (a tracked skeleton)
            start = np.asarray(origin, dtype=float)
            if not np.all(np.isfinite(start)):
                return None
            units = _unit_rows(self.positions - start)
        return units.dot((dx / length, dy / length, dz / length))

    def _log_ray(self, origin: Sequence[float], direction: Sequence[float]) -> np.ndarray:
        """One ray's log-likelihood row."""
        cos = self._cosines(origin, direction)
        if cos is None:
            return self._none
        top = cos.max()
        if top < self._far_cos:
            return self._none  # more than the threshold from every item: no gesture (4.3.2)
        np.maximum(cos, -1.0, out=cos)  # rounding may put a cosine a hair outside [-1, 1]
        if top > 1.0:
            np.minimum(cos, 1.0, out=cos)
        theta = np.arccos(cos, out=cos)
        theta *= theta  # in place from here: log p_g N(θ; 0, σ²) = log_peak - θ² / (2σ²)
        theta *= -self._half_precision
        theta += self._log_peak
        return theta

    def sample(self, item: int, ctx: StepContext, rng: np.random.Generator) -> list[Observation]:
        if rng.random() >= self.config.p_g:
            return []
        direction = perturb(self.unit_to_items[item][None, :], self.config.sigma, rng)[0]
        return [ray(self.kind, self.origin, direction)]

    def sample_likelihoods(self, items: np.ndarray, batch: BatchContext, rng: np.random.Generator) -> np.ndarray:
        """Likelihood rows of sampled rays (or of "no ray", with probability 1 - p_g).

        With few items, rows come from a bank of ``BANK`` rays per item made once (the
        planners call this in their inner loop); with many, rays are drawn afresh, since
        a bank would hold n × BANK × n numbers.
        """
        seen_rows, seen = self.sample_likelihood_rows(items, batch, rng)
        if seen is None:
            return seen_rows
        rows = np.ones((len(items), self.world.n))
        rows[seen] = seen_rows
        return rows

    def sample_likelihood_rows(
        self, items: np.ndarray, batch: BatchContext, rng: np.random.Generator
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """The rows of the rays not ignored (``ignore_after_question_s``) and which rows those are."""
        seen, every = self._seen(batch)
        if self.world.n <= self.BANK_MAX_ITEMS:
            if self._bank is None:
                bank_items = np.repeat(np.arange(self.world.n), self.BANK)
                self._bank = self._draw(bank_items, np.random.default_rng(0)).reshape(self.world.n, self.BANK, -1)
                self._bank_rows = self._bank.reshape(-1, self.world.n)  # item i's ray k: row i * BANK + k
            if every:  # no ray ignored (always, without an ignore window): one gather
                return self._bank_rows.take(items * self.BANK + rng.integers(0, self.BANK, len(items)), axis=0), None
            return self._bank[items[seen], rng.integers(0, self.BANK, int(seen.sum()))], seen
        if every:
            return self._draw(items, rng), None
        return self._draw(items[seen], rng), seen

    BANK = 512
    BANK_MAX_ITEMS = 24

    def _seen(self, batch: BatchContext) -> tuple[np.ndarray, bool]:
        """Which rows' rays are not ignored (``ignore_after_question_s``), and whether that is every
        row; kept with the batch, since a planner's levels recur."""
        found = batch.derived.get(self)
        if found is None:
            seen = batch.since >= self.config.ignore_after_question_s
            found = batch.derived[self] = (seen, bool(seen.all()))
        return found

    def _draw(self, items: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Rays at ``items`` (each with probability p_g, else none), as likelihood rows. Every row's
        ray is drawn, so that the draws do not depend on which rows have one, but only those rows'
        angles are taken (an arccos and an exp per item: most of a row's cost)."""
        c = self.config
        d, u, v = self._frames
        directions = turn((d[items], u[items], v[items]), c.sigma, rng)  # perturb's, unit vectors
        cos = directions @ self.unit_to_items.T  # all rays share the origin
        pointed = rng.random(len(items)) < c.p_g
        rows = np.full(cos.shape, (1.0 - c.p_g) ** self.step_weight)
        if pointed.any():
            log = self._log_rays(np.arccos(np.clip(cos[pointed], -1.0, 1.0)))
            rows[pointed] = np.exp(log if self.step_weight == 1.0 else log * self.step_weight)
        return rows


IDEAL = 1e-7  # rad: a ray this close to an item's centre was typed at it (the chat's /point ITEM, /gaze ITEM)


class RayTerms:
    """``deixis fit``'s terms for a ray modality (eq. 4.7, 7.9, 7.10): per trial, the rays near some
    item and their squared angles to every item, so that ``w·[−near·(log σ + ½ log 2π) − Σθ²/(2σ²)]``
    is the σ-dependent part of the filter's sum over the trial's steps (``w`` the frame weight of
    ``effective`` evidence). p_g is the planner's chance that a wait brings a ray (docs/model.md
    §5c): estimated from the waits that did and did not bring one near an item
    (``arrival_log_likelihood``), a factor common to every item. ``threshold``, ``origin`` and the
    ignore window stay as configured. A ray exactly at an item's centre (within ``IDEAL``) is a
    typed ``/point ITEM``, the model's ideal ray: it says nothing about how a person points, and
    is left out (the belief still takes it in)."""

    uses_feedback = False

    def __init__(self, config: RayConfig, world: World, records: Records):
        count = len(records)
        self.frame_weight = evidence_weights(config, world.domain.rate_hz)[0]
        self.near, self.squares = np.zeros(count), np.zeros((count, world.n))
        where, origins, directions = [], [], []  # (trial, group) of every ray not ignored
        for t, groups in enumerate(records.trials):
            for g, (ctx, observations) in enumerate(groups):
                if ctx.since_question >= config.ignore_after_question_s:
                    for observation in observations:
                        where.append((t, g))
                        origins.append(observation.data["origin"])
                        directions.append(observation.data["direction"])
        near = self._angles(config, world, np.array(where, dtype=int).reshape(-1, 2), origins, directions)
        waits = [{e for e, kind in enumerate(openers) if kind == "wait"} for openers in records.openers]
        brought: list[set[int]] = [set() for _ in range(count)]
        for t, g in near:
            brought[t].add(records.epochs[t][g])
        self.waits = np.array([len(w) for w in waits], dtype=float)
        self.arrived = np.array([len(b & w) for b, w in zip(brought, waits, strict=True)], dtype=float)

    def _angles(self, config: RayConfig, world: World, where: np.ndarray, origins, directions) -> set:
        """Add up the squared angles of the usable rays near some item, by trial; return their (trial, group)s."""
        if not len(where):
            return set()
        origin, direction = np.asarray(origins, dtype=float), np.asarray(directions, dtype=float)
        length = np.linalg.norm(direction, axis=1)
        usable = np.isfinite(length) & (length > 0) & np.all(np.isfinite(origin), axis=1)  # else no ray
        where, origin, direction = where[usable], origin[usable], direction[usable] / length[usable, None]
        near_at = []
        for start in range(0, len(where), 65_536):  # (rays, n, 3) in slices
            part = slice(start, start + 65_536)
            to_items = world.positions[None, :, :] - origin[part, None, :]
            reach = np.linalg.norm(to_items, axis=2)[..., None]
            units = np.divide(to_items, reach, out=np.zeros_like(to_items), where=reach > 0)
            theta = np.arccos(np.clip(np.einsum("rnk,rk->rn", units, direction[part]), -1.0, 1.0))
            near = ~np.all(theta > config.threshold, axis=1)  # beyond it from every item: no ray (4.3.2)
            near &= theta.min(axis=1) > IDEAL  # a typed /point ITEM: the model's own ray, no evidence of σ
            trial = where[part][near, 0]
            np.add.at(self.near, trial, 1.0)
            np.add.at(self.squares, trial, theta[near] ** 2)
            near_at.append(where[part][near])
        return {(int(t), int(g)) for t, g in np.concatenate(near_at)}

    def log_likelihood(self, values, interpretations) -> np.ndarray:
        sigma = values["sigma"]
        rays = -self.near[:, None] * (np.log(sigma) + LOG_SQRT_2PI) - self.squares / (2.0 * sigma**2)
        return rays * self.frame_weight + arrival_log_likelihood(self.waits, self.arrived, values["p_g"])[:, None]


RAY_PARAMETERS = (FitParameter("sigma", FINEST_ANGLE, np.pi), FitParameter("p_g", 0.0, 1.0))


def _leading_numbers(args: Sequence[str]) -> list[float]:
    numbers = []
    for arg in args:
        try:
            numbers.append(float(arg))
        except ValueError:
            break
    return numbers


def target_command(modality: str, kind: str, noun: str, config: type[RayConfig]) -> ChatCommand:
    """``/point ITEM`` or ``/point X Y Z``: a ray at a target from the joint the domain's ``modality``
    section names as ``origin``, where the model's rays start, so that a ray typed at an item is
    the model's ideal ray at it (FETCH: from the head through the item, eq. 4.7; PVD: from the hand)."""

    def parse(args: Sequence[str], world: World) -> tuple[Observation, int]:
        if not args:
            raise ChatCommandError(f"/{noun} needs an item id or X Y Z (items: {', '.join(world.item_ids)})")
        if not world.spatial:
            raise ChatCommandError(f"/{noun} needs positions, but domain {world.domain.name!r} has no layouts")
        start = config.model_validate(world.domain.modalities.get(modality) or {}).origin
        origin = ray_origin(world, start)
        numbers = _leading_numbers(args[:3])
        if numbers:
            if len(numbers) < 3:
                raise ChatCommandError(f"/{noun} X Y Z needs three numbers (got {len(numbers)})")
            target, used = np.array(numbers), 3
        else:
            target, used = world.positions[world.index(args[0])], 1
        if not np.all(np.isfinite(target)):  # "nan" and "1e999" parse as floats
            raise ChatCommandError(f"/{noun} needs a finite point, not {' '.join(args[:3])}")
        direction = target - origin
        if not np.any(direction):
            raise ChatCommandError(f"/{noun} at the person's {start}, where the ray starts, has no direction")
        return ray(kind, origin, direction), used

    return ChatCommand(
        noun,
        f"/{noun} ITEM | /{noun} X Y Z",
        f"{kind} at an item or a point, from the person's joint that the domain's {modality}.origin names",
        parse,
    )


def origin_problems(domain, config: RayConfig):
    """Checks for validation: every layout has the person's joint the rays start from, and that
    joint is not on an item (the rays to it would have no direction)."""
    for name, layout in domain.layouts.items():
        joint = getattr(layout.person, config.origin)
        if joint is None:
            yield ("origin",), f"rays start at the {config.origin}, but layout {name!r} has no person.{config.origin}"
            continue
        item = on_an_item(joint, layout.items)
        if item is not None:
            yield ("origin",), joint_on_item_message(name, config.origin, item)


class Gesture(Modality):
    name = "gesture"
    reads = ("gesture",)
    spatial = True
    Config = RayConfig
    description = "Pointing rays: Gaussian on the angle (3.3-3.5, 4.7, 7.9)."

    def commands(self) -> Sequence[ChatCommand]:
        return (target_command(self.name, "gesture", "point", RayConfig),)

    def compile(self, config: RayConfig, context: CompileContext) -> CompiledModality:
        return CompiledRay(config, context.world, "gesture")

    def check_domain(self, domain, config: RayConfig):
        return origin_problems(domain, config)

    def fit_parameters(self, config: RayConfig) -> Sequence[FitParameter]:
        return RAY_PARAMETERS

    def fit_terms(self, config: RayConfig, context: CompileContext, records: Records) -> RayTerms:
        return RayTerms(config, context.world, records)


class Gaze(Modality):
    name = "gaze"
    reads = ("gaze",)
    spatial = True
    Config = GazeConfig
    description = "Eye gaze rays, ignored for a while after a question (7.10)."

    def commands(self) -> Sequence[ChatCommand]:
        return (target_command(self.name, "gaze", "gaze", GazeConfig),)

    def compile(self, config: GazeConfig, context: CompileContext) -> CompiledModality:
        return CompiledRay(config, context.world, "gaze")

    def check_domain(self, domain, config: GazeConfig):
        return origin_problems(domain, config)

    def fit_parameters(self, config: GazeConfig) -> Sequence[FitParameter]:
        return RAY_PARAMETERS

    def fit_terms(self, config: GazeConfig, context: CompileContext, records: Records) -> RayTerms:
        return RayTerms(config, context.world, records)


@hookimpl
def register_modalities(register):
    register(Gesture())
    register(Gaze())
