"""The occupancy grid map M and robot poses r = (x, y, θ) (docs/design.md §2).

Conventions used everywhere in lcom (the simulator, the fan region, the
camera and the planners all rely on them):

* World frame: x points east, y points north, z up; metres.
* Cell (x, y) is column x, row y; its centre is at ((x + ½)·res, (y + ½)·res).
  Arrays are indexed ``cells[y, x]``; a flat cell index is ``y * width + x``.
* Headings θ ∈ {N, E, S, W} are the ints 0..3 of :class:`Direction`.
* The text format draws the map as seen from above with north at the top:
  the first line is row ``y = height - 1``. ``.`` free, ``=`` furniture,
  ``#`` wall.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import Iterable, NamedTuple

import numpy as np

FREE, FURNITURE, WALL = 0, 1, 2
_CHARS = {".": FREE, "=": FURNITURE, "#": WALL}
_CHAR_OF = {v: k for k, v in _CHARS.items()}


class Direction(enum.IntEnum):
    """Headings θ; the value is the index used in fan tables and poses."""

    N = 0
    E = 1
    S = 2
    W = 3

    @property
    def delta(self) -> tuple[int, int]:
        """(dx, dy) of one step in this direction."""
        return _DELTAS[self]

    @property
    def yaw(self) -> float:
        """Heading angle in radians, counter-clockwise from +x (east)."""
        return _YAWS[self]


_DELTAS = {Direction.N: (0, 1), Direction.E: (1, 0), Direction.S: (0, -1), Direction.W: (-1, 0)}
_YAWS = {Direction.N: math.pi / 2, Direction.E: 0.0, Direction.S: -math.pi / 2, Direction.W: math.pi}


class Pose(NamedTuple):
    """Robot pose r = (x, y, θ) on the grid; hashable and immutable."""

    x: int
    y: int
    theta: int  # a Direction value

    @property
    def cell(self) -> tuple[int, int]:
        return (self.x, self.y)


class MapError(ValueError):
    """A map that cannot hold a search task (bad characters, no free cell, ...)."""


@dataclass(frozen=True, eq=False)
class GridMap:
    """An m×n occupancy grid of FREE / FURNITURE / WALL cells.

    Free cells are traversable; furniture is not traversable but objects can
    sit on it; walls neither hold objects nor let the sensor see through.
    """

    cells: np.ndarray  # int8 [height, width]
    resolution: float = 0.25  # metres per cell

    def __post_init__(self) -> None:
        cells = np.asarray(self.cells)
        if cells.ndim != 2 or cells.size == 0:
            raise MapError(f"a grid map needs a non-empty 2-D array of cells, got shape {cells.shape}")
        bad = ~np.isin(cells, (FREE, FURNITURE, WALL))
        if bad.any():
            y, x = np.argwhere(bad)[0]
            raise MapError(
                f"cell ({x}, {y}) has value {cells[y, x]!r}; use lcom.model.grid.FREE (0), FURNITURE (1) or WALL (2)"
            )
        if not (cells == FREE).any():
            raise MapError("the map has no free cell: the robot has nowhere to stand; add '.' cells")
        if not self.resolution > 0:
            raise MapError(f"resolution must be positive metres per cell, got {self.resolution}")
        cells = cells.astype(np.int8, copy=True)
        cells.setflags(write=False)
        object.__setattr__(self, "cells", cells)

    # ---------------------------------------------------------------- building
    @classmethod
    def from_text(cls, text: str, resolution: float = 0.25) -> GridMap:
        """Parse the text format (north at the top; ``.`` free, ``=`` furniture, ``#`` wall)."""
        lines = [ln.strip() for ln in text.strip("\n").splitlines() if ln.strip()]
        if not lines:
            raise MapError("empty map text")
        widths = {len(ln) for ln in lines}
        if len(widths) != 1:
            first = next(r for r, ln in enumerate(lines) if len(ln) != len(lines[0]))
            raise MapError(f"map row {first + 1} (1-based, from the top) has {len(lines[first])} cells where row 1 "
                           f"has {len(lines[0])}; every row needs the same width")
        rows = []
        for r, ln in enumerate(lines):
            try:
                rows.append([_CHARS[ch] for ch in ln])
            except KeyError as e:
                raise MapError(
                    f"unknown map character {e.args[0]!r} in row {r + 1} (1-based, from the top), "
                    f"column {ln.index(e.args[0]) + 1}: use '.' free, '=' furniture, '#' wall"
                ) from None
        return cls(np.array(rows[::-1], dtype=np.int8), resolution)

    @classmethod
    def from_file(cls, path: str, resolution: float = 0.25) -> GridMap:
        """:meth:`from_text` of a file; errors name the file."""
        try:
            with open(path, encoding="utf-8") as f:
                text = f.read()
        except OSError as e:
            raise MapError(f"cannot read map file {path!r}: {e.strerror or e}") from None
        try:
            return cls.from_text(text, resolution)
        except MapError as e:
            raise MapError(f"map file {path!r}: {e}") from None

    def to_text(self) -> str:
        return "\n".join("".join(_CHAR_OF[int(v)] for v in row) for row in self.cells[::-1])

    # ---------------------------------------------------------------- queries
    @property
    def width(self) -> int:
        return int(self.cells.shape[1])

    @property
    def height(self) -> int:
        return int(self.cells.shape[0])

    @property
    def n_cells(self) -> int:
        return int(self.cells.size)

    def in_bounds(self, x: int, y: int) -> bool:
        return 0 <= x < self.width and 0 <= y < self.height

    def is_free(self, x: int, y: int) -> bool:
        return self.in_bounds(x, y) and self.cells[y, x] == FREE

    def flat(self, x: int, y: int) -> int:
        return y * self.width + x

    def unflat(self, i: int) -> tuple[int, int]:
        return (int(i) % self.width, int(i) // self.width)

    @property
    def free_mask(self) -> np.ndarray:
        """Flat bool mask of cells the robot can stand on."""
        return (self.cells == FREE).ravel()

    @property
    def candidate_mask(self) -> np.ndarray:
        """Flat bool mask of cells that can hold the target (free or furniture)."""
        return (self.cells != WALL).ravel()

    def candidate_cells(self) -> list[tuple[int, int]]:
        return [self.unflat(i) for i in np.flatnonzero(self.candidate_mask)]

    def cell_center(self, x: float, y: float) -> tuple[float, float]:
        """World (metres) coordinates of a cell's centre."""
        return ((x + 0.5) * self.resolution, (y + 0.5) * self.resolution)

    def world_to_cell(self, wx: float, wy: float) -> tuple[int, int]:
        """The cell that contains world point (wx, wy) (may be out of bounds)."""
        return (int(math.floor(wx / self.resolution)), int(math.floor(wy / self.resolution)))

    def check_pose(self, pose: Pose) -> Pose:
        """Return ``pose`` as a Pose if the robot can stand there, else raise MapError."""
        pose = Pose(int(pose[0]), int(pose[1]), int(pose[2]))
        if pose.theta not in (0, 1, 2, 3):
            raise MapError(f"heading {pose.theta} is not one of N=0, E=1, S=2, W=3")
        if not self.in_bounds(pose.x, pose.y):
            raise MapError(f"pose {tuple(pose)} is outside the {self.width}x{self.height} map")
        kind = int(self.cells[pose.y, pose.x])
        if kind != FREE:
            what = "a wall" if kind == WALL else "furniture"
            raise MapError(f"pose {tuple(pose)} stands on {what}; the robot must start on a free '.' cell")
        return pose

    def move(self, pose: Pose, direction: int) -> Pose:
        """T for Move(DIR): turn to DIR, then step one cell if that cell is free."""
        d = Direction(direction)
        dx, dy = d.delta
        nx, ny = pose.x + dx, pose.y + dy
        if self.is_free(nx, ny):
            return Pose(nx, ny, int(d))
        return Pose(pose.x, pose.y, int(d))

    def free_poses(self) -> Iterable[Pose]:
        for y, x in np.argwhere(self.cells == FREE):
            for t in range(4):
                yield Pose(int(x), int(y), t)

    def __eq__(self, other: object) -> bool:
        return (
            isinstance(other, GridMap)
            and self.resolution == other.resolution
            and np.array_equal(self.cells, other.cells)
        )

    def __hash__(self) -> int:
        return hash((self.cells.shape, self.cells.tobytes(), self.resolution))
