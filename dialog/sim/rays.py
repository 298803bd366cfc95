"""The simulated person's pointing gestures and gazes: held rays at an item, frame by frame.

A gesture (or a fixation) starts at the tracked joint and aims at an item's centre with
a 2-D angular offset on the sphere around the true direction: an aiming error drawn once
and held while the gesture lasts (chapter 3.4.3 blames wrong hand-overs on a skeleton
drawn "slightly above the actual location", an error that lasts), plus tracker jitter
drawn afresh for every frame, its RMS growing linearly with the distance to the item.
Frames come at ``frame_hz`` for as long as the person keeps pointing or looking
(chapter 3: "gesture remains a continuous input throughout the entire interaction").
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from dialog.errors import UserError
from dialog.observation import Observation, ray
from dialog.sim.config import RayConfig
from dialog.world import World


def tangent_basis(direction: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors perpendicular to ``direction`` and each other: horizontal, then "up".

    The cross products are written out (the same arithmetic as ``np.cross``, and the length as
    ``np.linalg.norm`` takes it, so the same values): ``np.cross`` costs tens of microseconds a
    call on 3-vectors, and a simulated person calls this for every fixation and gesture."""
    x, y, z = (float(v) for v in direction)
    horizontal = np.array([-y, x, 0.0])  # up × direction
    length = math.sqrt(horizontal.dot(horizontal))
    if length < 1e-9:  # pointing straight up or down
        hx, hy = 1.0, 0.0
    else:
        hx, hy = -y / length, x / length
    return np.array([hx, hy, 0.0]), np.array([-z * hy, z * hx, x * hy - y * hx])


def offset_directions(direction: np.ndarray, basis: tuple[np.ndarray, np.ndarray], offsets: np.ndarray) -> np.ndarray:
    """Unit rays (m, 3) turned from ``direction`` by the 2-D angular ``offsets`` (m, 2), radians.

    The angle between each ray and ``direction`` is exactly the offset's length.
    """
    return offset_rows(direction, basis[0], basis[1], offsets)


def offset_rows(direction: np.ndarray, horizontal: np.ndarray, up: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """``offset_directions`` with a direction and a basis per row (each (m, 3), or one (3,) for all).

    The angle is the offset's length as ``np.linalg.norm`` takes it (the same values, without its
    overhead: this runs for every simulated frame)."""
    x, y = offsets[:, :1], offsets[:, 1:]
    angle = np.sqrt(x * x + y * y)
    safe = np.where(angle > 0, angle, 1.0)
    sideways = (x * horizontal + y * up) / safe
    return np.cos(angle) * direction + np.sin(angle) * sideways


class RayStream(Protocol):
    """Rays of one kind made over time (a gesture, a fixation, an eye tracker): ``frames`` gives those
    made up to a time and not given before; ``next_time`` is the next one's, ``end`` when they stop."""

    kind: str
    next_time: float
    end: float

    def frames(self, until: float, rng: np.random.Generator) -> list[Observation]: ...


@dataclass
class Segment:
    """One gesture or fixation: frames every ``period`` seconds in ``[next_time, end)``."""

    kind: str
    origin: np.ndarray
    direction: np.ndarray
    basis: tuple[np.ndarray, np.ndarray]
    aim: np.ndarray  # (2,) held angular offset
    jitter_sd: float  # RMS of the per-frame offset
    period: float
    next_time: float
    end: float

    def frames(self, until: float, rng: np.random.Generator) -> list[Observation]:
        """The frames made up to ``until`` and not returned before."""
        before_end = math.ceil((self.end - self.next_time) / self.period - 1e-9)
        up_to = math.floor((until - self.next_time) / self.period + 1e-9) + 1
        count = min(before_end, up_to)
        if count <= 0:
            return []
        times = self.next_time + self.period * np.arange(count)
        directions = offset_directions(self.direction, self.basis, self.offsets(count, rng))
        self.next_time = float(times[-1] + self.period)
        origin = self.origin.tolist()
        return [ray(self.kind, origin, d, float(t), "sim") for t, d in zip(times, directions.tolist(), strict=True)]

    def offsets(self, count: int, rng: np.random.Generator) -> np.ndarray:
        """The angular offsets (count, 2) of the next ``count`` frames: the held aim plus jitter."""
        return self.aim + rng.normal(0.0, self.jitter_sd / np.sqrt(2.0), (count, 2))


class RayMaker:
    """Makes the gestures (or fixations) of one kind for a world and a ``RayConfig``."""

    def __init__(self, world: World, config: RayConfig, kind: str):
        self.config, self.kind = config, kind
        origin = {"head": world.head, "hand": world.hand, "elbow": world.elbow}[config.origin]
        if origin is None:
            raise UserError(f"simulation.{kind}.origin: the layout {world.layout_name!r} has no person.{config.origin}")
        self.origin = origin
        to_items = world.positions - origin
        self.distances = np.linalg.norm(to_items, axis=1)
        self.directions = to_items / self.distances[:, None]
        self.bases = [tangent_basis(d) for d in self.directions]

    def jitter_sd(self, item: int) -> float:
        return self.config.jitter_sd_per_m * float(self.distances[item])

    def segment(self, item: int, start: float, duration: float, rng: np.random.Generator) -> Segment:
        aim = rng.normal(0.0, self.config.aim_sd / np.sqrt(2.0), 2)
        return Segment(
            self.kind,
            self.origin,
            self.directions[item],
            self.bases[item],
            aim,
            self.jitter_sd(item),
            1.0 / self.config.frame_hz,
            start,
            start + duration,
        )
