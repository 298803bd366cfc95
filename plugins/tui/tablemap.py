"""The map: the table seen from above, with the person's rays and the robot's own deixis.

The robot is at the bottom looking up the table at the person (``P``), x to its right;
items are their marks (as in the belief bars). Drawn on it: the person's last pointing
ray (green, from the hand) and gaze ray (cyan, from the head) of the trial, each to
where it meets the table, and the robot's last question: a pointing ray to the item
(solid magenta), a look (dashed), a highlight (a ring on the item); the item asked
about is shown reversed. The axes are scaled apart to fill the panel: not to scale.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from rich.text import Text
from textual.widget import Widget

from dialog.display import markup
from dialog.world import World
from plugins.tui.canvas import Canvas
from plugins.tui.marks import item_mark

RAY_STYLES = {"gesture": "green", "gaze": "cyan"}
ROBOT_STYLE = "magenta"
FAR = 10.0  # metres: how far a ray that never meets the table is drawn
Project = Callable[[np.ndarray], tuple[float, float]]


def projection(points: np.ndarray, width: int, height: int, margin: tuple[int, int] = (4, 4)) -> Project:
    """World (x, y) -> dot (x, y) so that ``points`` fill ``width`` × ``height`` dots, +y up."""
    low, high = points[:, :2].min(axis=0), points[:, :2].max(axis=0)
    span = high - low
    room = np.maximum(np.array([width - 1, height - 1], dtype=float) - 2 * np.asarray(margin), 0.0)

    def project(point: np.ndarray) -> tuple[float, float]:
        # an axis along which every point lies at one value is drawn through the middle
        x = margin[0] + (point[0] - low[0]) / span[0] * room[0] if span[0] > 0 else (width - 1) / 2
        y = margin[1] + (high[1] - point[1]) / span[1] * room[1] if span[1] > 0 else (height - 1) / 2
        return float(x), float(y)

    return project


def ray_end(origin: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """Where a ray meets the table plane (z = 0), or a point far along it if it never does."""
    if direction[2] < 0:
        return origin + direction * (-origin[2] / direction[2])
    return origin + direction / np.linalg.norm(direction) * FAR


class TableMap(Widget):
    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self.world: World | None = None
        self.note = "starting…"
        self.rays: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        self.asked: tuple[str, int] | None = None

    def show_world(self, world: World) -> None:
        self.world = world if world.spatial else None
        self.note = f"no map: domain {world.domain.name} has no layouts (voice only)"
        self.border_title = "table from above · P you · R robot" if world.spatial else "map"
        self.set_class(not world.spatial, "-voice-only")
        self.clear()

    def on_mount(self) -> None:
        self.border_title = "map"

    def show_prior(self, prior: str) -> None:
        """The trial began from ``prior``: said in the title, beside the legend."""
        if self.world is None:
            return
        legend = "table from above · P you · R robot"
        self.border_title = legend if prior == "uniform" else f"{legend} · from {markup(prior)}"

    def clear(self) -> None:
        """A new trial: forget the rays and the question."""
        self.rays, self.asked = {}, None
        self.refresh()

    def observed(self, kind: str, data: dict) -> None:
        if "origin" in data and "direction" in data:
            self.rays[kind] = (
                np.asarray(data["origin"], dtype=float),
                np.asarray(data["direction"], dtype=float),
            )
            self.refresh()

    def robot_asked(self, kind: str, item: int) -> None:
        self.asked = (kind, item)
        self.refresh()

    def render(self) -> Text:
        width, height = self.size
        if self.world is None or width < 4 or height < 2:
            return Text(self.note, style="dim")
        return self.draw(Canvas(width, height)).to_text()

    def draw(self, canvas: Canvas) -> Canvas:
        world = self.world
        assert world is not None
        people = [world.head, world.hand, world.face] + ([world.elbow] if world.elbow is not None else [])
        project = projection(np.vstack([world.positions, *people]), *canvas.dot_size)
        for kind, (origin, direction) in self.rays.items():
            canvas.line(
                *project(origin),
                *project(ray_end(origin, direction)),
                RAY_STYLES.get(kind, "yellow"),
            )
        if self.asked is not None:
            kind, item = self.asked
            target = project(world.positions[item])
            if kind == "highlight":
                canvas.ring(*target, 3.5, ROBOT_STYLE)
            elif kind in ("point", "look"):
                canvas.line(*project(world.face), *target, ROBOT_STYLE, dashed=kind == "look")
        self._mark(canvas, project(world.face), "R", f"bold {ROBOT_STYLE}")
        self._mark(canvas, project(world.head), "P", "bold green")
        asked_item = None if self.asked is None else self.asked[1]
        for index, position in enumerate(world.positions):
            style = f"bold reverse {ROBOT_STYLE}" if index == asked_item else "bold"
            self._mark(canvas, project(position), item_mark(index), style)
        return canvas

    @staticmethod
    def _mark(canvas: Canvas, dot: tuple[float, float], char: str, style: str) -> None:
        """Put ``char`` in the cell under ``dot``, or the nearest free one beside it."""
        col, row = int(dot[0] // 2), int(dot[1] // 4)
        for offset in (0, 1, -1, 2, -2):
            if canvas.free(col + offset, row):
                canvas.put(col + offset, row, char, style)
                return
