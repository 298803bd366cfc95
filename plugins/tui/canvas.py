"""A grid of text cells to draw on: lines and rings in braille dots, marks as characters.

Each cell is a 2×4 block of braille dots (dot ``x`` runs right, ``y`` down, from the
top left), so a line is drawn at eight times the resolution of the cells; a character
put in a cell (an item's mark) covers the dots there. A cell's dots take the style of
the last thing drawn through it.
"""

from __future__ import annotations

import math

from rich.style import StyleType
from rich.text import Text

BRAILLE = 0x2800
DOT_BITS = ((0x01, 0x08), (0x02, 0x10), (0x04, 0x20), (0x40, 0x80))  # [y % 4][x % 2]


class Canvas:
    def __init__(self, width: int, height: int):
        self.width, self.height = width, height
        self.dots = [[0] * width for _ in range(height)]
        self.dot_styles: list[list[StyleType]] = [[""] * width for _ in range(height)]
        self.chars: dict[tuple[int, int], tuple[str, StyleType]] = {}

    @property
    def dot_size(self) -> tuple[int, int]:
        return self.width * 2, self.height * 4

    def dot(self, x: float, y: float, style: StyleType = "") -> None:
        col, row = math.floor(x), math.floor(y)
        if 0 <= col < self.width * 2 and 0 <= row < self.height * 4:
            self.dots[row // 4][col // 2] |= DOT_BITS[row % 4][col % 2]
            self.dot_styles[row // 4][col // 2] = style

    def line(
        self,
        x0: float,
        y0: float,
        x1: float,
        y1: float,
        style: StyleType = "",
        dashed: bool = False,
    ) -> None:
        steps = max(1, math.ceil(max(abs(x1 - x0), abs(y1 - y0))))
        for i in range(steps + 1):
            if dashed and i % 4 >= 2:
                continue
            t = i / steps
            self.dot(x0 + (x1 - x0) * t, y0 + (y1 - y0) * t, style)

    def ring(self, x: float, y: float, radius: float, style: StyleType = "") -> None:
        points = max(8, math.ceil(2 * math.pi * radius * 1.5))
        for i in range(points):
            angle = 2 * math.pi * i / points
            self.dot(x + radius * math.cos(angle), y + radius * math.sin(angle), style)

    def free(self, col: int, row: int) -> bool:
        return 0 <= col < self.width and 0 <= row < self.height and (col, row) not in self.chars

    def put(self, col: int, row: int, text: str, style: StyleType = "") -> None:
        """Write ``text`` from cell (col, row) rightwards, clipped to the canvas."""
        for offset, char in enumerate(text):
            if 0 <= col + offset < self.width and 0 <= row < self.height:
                self.chars[(col + offset, row)] = (char, style)

    def to_text(self) -> Text:
        text = Text(no_wrap=True)
        for row in range(self.height):
            for col in range(self.width):
                if (col, row) in self.chars:
                    text.append(*self.chars[(col, row)])
                elif self.dots[row][col]:
                    text.append(chr(BRAILLE + self.dots[row][col]), self.dot_styles[row][col])
                else:
                    text.append(" ")
            if row < self.height - 1:
                text.append("\n")
        return text
