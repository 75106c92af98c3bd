"""The voxel map: the grid map M of docs/design.md §2 with height levels (the 3D search's space of o).

A voxel is (x, y, k): the grid's cell (x, y) and the height level k, the slab
k·h_ℓ ≤ z < (k + 1)·h_ℓ above the floor (h_ℓ = ``level_height``, 0.25 m by
default; 8 levels reach 2.0 m). Conventions beside those of :mod:`lcom.model.grid`:

* ``occupied[k, y, x]`` is True where something solid fills the voxel: walls
  over their full height, furniture from the floor up to its top, shelf boards
  as single levels with free levels between them.
* A voxel can hold the object (``holdable``) when it is free, its cell is not a
  wall, and something supports it: the floor (k = 0) or an occupied voxel
  directly below (k > 0 and ``occupied[k − 1, y, x]``)::

      H = {(x, y, k) : ¬occ(x, y, k) ∧ cell(x, y) ≠ WALL ∧ (k = 0 ∨ occ(x, y, k − 1))}

* The flat voxel index is ``k · n_cells + y · width + x``: level k's voxels are
  the grid's flat cells shifted by k · n_cells, so summing a flat vector over
  heights is ``v.reshape(levels, n_cells).sum(0)``.
* A voxel's world point is its centre ((x + ½)·res, (y + ½)·res, (k + ½)·h_ℓ).

The robot stands on the grid's FREE cells, so every voxel of a free cell must
be free (the camera's column): a map that breaks this is refused, as is a wall
that does not reach the top level.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

from lcom.model.grid import FREE, FURNITURE, WALL, GridMap, MapError

#: the default slab height (metres) and number of levels: 0.25 m bins from the floor up to 2.0 m
LEVEL_HEIGHT = 0.25
LEVELS = 8


class VoxelMapError(MapError):
    """A voxel map that is inconsistent with its grid, or a voxel outside it."""


@dataclass(frozen=True, eq=False)
class VoxelMap:
    """The grid's cells × ``levels`` height levels, with occupancy and the voxels that can hold the object."""

    grid: GridMap
    occupied: np.ndarray  # bool [levels, height, width]
    level_height: float = LEVEL_HEIGHT

    def __post_init__(self) -> None:
        occ = np.asarray(self.occupied)
        g = self.grid
        if occ.ndim != 3 or occ.shape[1:] != g.cells.shape or occ.shape[0] < 1:
            raise VoxelMapError(f"occupied must be a bool array [levels, {g.height}, {g.width}] for a "
                                f"{g.width}x{g.height} grid, got shape {occ.shape}")
        if occ.dtype != bool:
            raise VoxelMapError(f"occupied must be a bool array, got dtype {occ.dtype}")
        if not (self.level_height > 0 and math.isfinite(self.level_height)):
            raise VoxelMapError(f"level_height must be positive metres, got {self.level_height}")
        blocked_floor = occ.any(axis=0) & (g.cells == FREE)
        if blocked_floor.any():
            y, x = np.argwhere(blocked_floor)[0]
            raise VoxelMapError(f"cell ({x}, {y}) is free in the grid (the robot stands there) but has an occupied "
                                "voxel; mark it furniture or clear its column")
        open_wall = ~occ.all(axis=0) & (g.cells == WALL)
        if open_wall.any():
            y, x = np.argwhere(open_wall)[0]
            raise VoxelMapError(f"wall cell ({x}, {y}) is not occupied at every level; walls are full height")
        occ = occ.copy()
        occ.setflags(write=False)
        object.__setattr__(self, "occupied", occ)
        below = np.zeros_like(occ)
        below[0] = True  # the floor supports level 0
        below[1:] = occ[:-1]
        hold = ~occ & below & (g.cells != WALL)[None]
        hold.setflags(write=False)
        object.__setattr__(self, "_holdable", hold)

    # ---------------------------------------------------------------- building
    @classmethod
    def from_grid(cls, grid: GridMap, furniture_height: float | np.ndarray = 0.75, *, levels: int = LEVELS,
                  level_height: float = LEVEL_HEIGHT,
                  shelves: Mapping[tuple[int, int], Sequence[float]] | None = None) -> VoxelMap:
        """Extrude ``grid``: walls full height, each FURNITURE cell solid from the floor to its top.

        ``furniture_height`` is metres, one number or an array [height, width] (read at furniture
        cells only); the top is rounded up to whole levels, ⌈h / h_ℓ⌉, and clipped to ``levels``.
        ``shelves`` maps a furniture cell (x, y) to its boards' heights (metres): a shelf cell is
        occupied only at the level holding each board, ⌊b / h_ℓ⌋, so the levels between boards
        are free and the level above each board can hold the object.
        """
        if int(levels) != levels or levels < 1:
            raise VoxelMapError(f"levels must be a positive whole number, got {levels}")
        if not (level_height > 0 and math.isfinite(level_height)):
            raise VoxelMapError(f"level_height must be positive metres, got {level_height}")
        levels = int(levels)
        tops = np.broadcast_to(np.asarray(furniture_height, dtype=np.float64), grid.cells.shape)
        furn = grid.cells == FURNITURE
        bad = furn & ~(np.isfinite(tops) & (tops > 0))
        if bad.any():
            y, x = np.argwhere(bad)[0]
            raise VoxelMapError(f"furniture cell ({x}, {y}) has height {float(tops[y, x])}; give a positive finite "
                                "height in metres")
        # ⌈h / h_ℓ⌉ levels, the 1e-9 so that a height of exactly n levels fills n, not n + 1
        n_full = np.clip(np.ceil(tops / level_height - 1e-9), 1, levels).astype(np.int64)
        k = np.arange(levels)[:, None, None]
        occ = (k < n_full[None]) & furn[None]
        occ |= (grid.cells == WALL)[None]
        for (x, y), boards in (shelves or {}).items():
            if not grid.in_bounds(x, y) or grid.cells[y, x] != FURNITURE:
                raise VoxelMapError(f"shelf at ({x}, {y}) must stand on a furniture cell of the grid")
            occ[:, y, x] = False
            for b in boards:
                if not (0 <= b < levels * level_height):
                    raise VoxelMapError(f"shelf board at {b!r} m in cell ({x}, {y}) is outside the map's "
                                        f"0 .. {levels * level_height} m")
                occ[int(math.floor(b / level_height + 1e-9)), y, x] = True
        return cls(grid, occ, level_height)

    # ---------------------------------------------------------------- queries
    @property
    def levels(self) -> int:
        return int(self.occupied.shape[0])

    @property
    def n_cells(self) -> int:
        return self.grid.n_cells

    @property
    def n_voxels(self) -> int:
        return int(self.occupied.size)

    @property
    def holdable(self) -> np.ndarray:
        """bool [levels, height, width]: the voxels that can hold the object (H above; read-only)."""
        return self._holdable

    @property
    def holdable_mask(self) -> np.ndarray:
        """Flat bool mask of H."""
        return self._holdable.ravel()

    def in_bounds(self, x: int, y: int, k: int) -> bool:
        return self.grid.in_bounds(x, y) and 0 <= k < self.levels

    def flat(self, x: int, y: int, k: int) -> int:
        """The flat index k · n_cells + y · width + x of voxel (x, y, k)."""
        if not self.in_bounds(x, y, k):
            raise VoxelMapError(f"voxel ({x}, {y}, {k}) is outside the {self.grid.width}x{self.grid.height}"
                                f"x{self.levels} map")
        return int(k) * self.n_cells + self.grid.flat(int(x), int(y))

    def unflat(self, i: int) -> tuple[int, int, int]:
        """(x, y, k) of a flat voxel index."""
        if not 0 <= int(i) < self.n_voxels:
            raise VoxelMapError(f"flat voxel index {i} is outside 0 .. {self.n_voxels - 1}")
        k, cell = divmod(int(i), self.n_cells)
        x, y = self.grid.unflat(cell)
        return (x, y, k)

    def coords(self, indices: np.ndarray) -> np.ndarray:
        """int [n, 3]: (x, y, k) of each flat index (vectorised :meth:`unflat`, unchecked)."""
        indices = np.asarray(indices, dtype=np.int64)
        k, cell = np.divmod(indices, self.n_cells)
        return np.stack([cell % self.grid.width, cell // self.grid.width, k], axis=-1)

    def centers(self, indices: np.ndarray) -> np.ndarray:
        """float [n, 3]: the world point (voxel centre, metres) of each flat index."""
        c = self.coords(indices).astype(np.float64) + 0.5
        return c * np.array([self.grid.resolution, self.grid.resolution, self.level_height])

    def center(self, x: int, y: int, k: int) -> tuple[float, float, float]:
        """The world point of voxel (x, y, k): its centre."""
        self.flat(x, y, k)  # the bounds check
        res = self.grid.resolution
        return ((x + 0.5) * res, (y + 0.5) * res, (k + 0.5) * self.level_height)

    def world_to_voxel(self, wx: float, wy: float, wz: float) -> tuple[int, int, int]:
        """The voxel that contains world point (wx, wy, wz) (may be out of bounds)."""
        cx, cy = self.grid.world_to_cell(wx, wy)
        return (cx, cy, int(math.floor(wz / self.level_height)))

    def marginal(self, values: np.ndarray) -> np.ndarray:
        """A flat per-voxel vector summed over the height levels: flat over the grid's cells."""
        return np.asarray(values).reshape(self.levels, self.n_cells).sum(axis=0)

    def __eq__(self, other: object) -> bool:
        return (isinstance(other, VoxelMap) and self.grid == other.grid and self.level_height == other.level_height
                and np.array_equal(self.occupied, other.occupied))

    def __hash__(self) -> int:
        return hash((hash(self.grid), self.occupied.shape, self.occupied.tobytes(), self.level_height))


def random_room(seed: int, width: int = 10, height: int = 9, levels: int = LEVELS,
                level_height: float = LEVEL_HEIGHT, furniture: int = 3, shelves: int = 2,
                resolution: float = 0.25) -> VoxelMap:
    """A seeded random room for tests and benchmarks: border walls, an inner wall with a door,
    ``furniture`` boxes of random size and height and ``shelves`` shelf cells with 2–3 boards."""
    if width < 5 or height < 5:
        raise VoxelMapError(f"a random room needs at least 5x5 cells, got {width}x{height}")
    rng = np.random.default_rng(seed)
    cells = np.zeros((height, width), dtype=np.int8)
    cells[0, :] = cells[-1, :] = cells[:, 0] = cells[:, -1] = WALL
    wx = int(rng.integers(2, width - 2))  # an inner north-south wall with a two-cell door
    door = int(rng.integers(1, height - 3))
    cells[1:-1, wx] = WALL
    cells[door : door + 2, wx] = FREE
    tops = np.zeros((height, width))
    top_max = levels * level_height
    for _ in range(furniture):
        w, h = int(rng.integers(1, 4)), int(rng.integers(1, 3))
        x, y = int(rng.integers(1, width - w)), int(rng.integers(1, height - h))
        patch = cells[y : y + h, x : x + w]
        patch[patch == FREE] = FURNITURE
        tops[y : y + h, x : x + w] = rng.choice([0.4, 0.75, 0.9, 1.2, 1.8]) * top_max / 2.0
    boards = {}
    for _ in range(shelves):
        x, y = int(rng.integers(1, width - 1)), int(rng.integers(1, height - 1))
        if cells[y, x] == WALL:
            continue
        cells[y, x] = FURNITURE
        n = int(rng.integers(2, 4))
        boards[(x, y)] = sorted(rng.choice(levels, size=min(n, levels), replace=False) * level_height)
    if not (cells == FREE).any():
        cells[1, 1] = FREE
    tops[tops <= 0] = level_height
    return VoxelMap.from_grid(GridMap(cells, resolution), tops, levels=levels, level_height=level_height,
                              shelves=boards)
