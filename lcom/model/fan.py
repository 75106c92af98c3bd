"""The fan-shaped sensor region V(r), precomputed for every pose (docs/design.md §3).

V(r) holds the cells whose centre lies

* within the field of view: |angle(centre − r) − θ| ≤ fov/2,
* between ``min_range`` and ``max_range`` metres of the robot's cell centre,
* with line of sight: the segment between the two centres crosses no WALL
  cell (furniture does not block: objects stand on it),

and that are not walls themselves (a wall holds no object). The robot's own
cell is never in V: the camera stands over it. |V| is the **count** of those
cells, never an analytic sector area.

The table is built once per map, vectorised over all robot positions, and
stored as CSR arrays: ``cells(pose)`` is a slice, no per-look geometry.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from lcom.model.grid import WALL, Direction, GridMap, Pose


@dataclass(frozen=True)
class FanParams:
    """Geometry of the fan sensor: field of view (degrees), ranges (metres)."""

    fov_deg: float = 90.0
    min_range: float = 0.5
    max_range: float = 4.0

    def __post_init__(self) -> None:
        if not 0 < self.fov_deg <= 360:
            raise ValueError(f"fov_deg must be in (0, 360], got {self.fov_deg}")
        if self.min_range < 0 or self.max_range <= self.min_range:
            raise ValueError(
                f"need 0 <= min_range < max_range, got min_range={self.min_range}, max_range={self.max_range}"
            )


@functools.lru_cache(maxsize=16)  # depends only on geometry: shared by every map
def _offsets_and_rays(params: FanParams, resolution: float) -> tuple[np.ndarray, np.ndarray, tuple]:
    """All cell offsets within range, their distance, and the cells each ray crosses.

    Returns ``offsets`` [M, 2] (dx, dy in cells), ``angles`` [M] and ``rays``:
    per offset, a [k, 2] array of the cells strictly between the two centres
    that the segment from (0, 0) to the offset passes through.
    """
    r = int(math.ceil(params.max_range / resolution))
    dx, dy = np.meshgrid(np.arange(-r, r + 1), np.arange(-r, r + 1), indexing="xy")
    dx, dy = dx.ravel(), dy.ravel()
    dist = np.hypot(dx, dy) * resolution
    keep = (dist >= params.min_range - 1e-9) & (dist <= params.max_range + 1e-9) & (dist > 0)
    dx, dy = dx[keep], dy[keep]
    offsets = np.stack([dx, dy], axis=1)
    angles = np.arctan2(dy, dx)
    # The exact cells a ray crosses: those whose open square the segment
    # from (0, 0) to the offset enters (touching a corner does not count).
    # In cell-centre coordinates cell (cx, cy) is the square |x−cx|<½, |y−cy|<½.
    rays_list = []
    for ox, oy in offsets.tolist():
        xs = np.arange(min(0, ox), max(0, ox) + 1)
        ys = np.arange(min(0, oy), max(0, oy) + 1)
        cx, cy = (a.ravel() for a in np.meshgrid(xs, ys))
        lo, hi = np.zeros(cx.size), np.ones(cx.size)
        for c, o in ((cx, ox), (cy, oy)):
            if o == 0:
                inside = np.abs(c) < 0.5
                hi = np.where(inside, hi, -1.0)
            else:
                t1, t2 = (c - 0.5) / o, (c + 0.5) / o
                lo, hi = np.maximum(lo, np.minimum(t1, t2)), np.minimum(hi, np.maximum(t1, t2))
        crossed = (hi - lo > 1e-12) & ~((cx == 0) & (cy == 0)) & ~((cx == ox) & (cy == oy))
        rays_list.append(list(zip(cx[crossed].tolist(), cy[crossed].tolist())))
    return offsets, angles, tuple(np.array(c, dtype=np.int64).reshape(-1, 2) for c in rays_list)


def _sector_mask(angles: np.ndarray, theta: int, fov_deg: float) -> np.ndarray:
    diff = np.angle(np.exp(1j * (angles - Direction(theta).yaw)))
    return np.abs(diff) <= math.radians(fov_deg) / 2 + 1e-9


class FanTable:
    """V(r) for every pose of ``grid``.

    Pose index: ``flat(x, y) * 4 + θ``. Poses on non-free cells have empty V.
    """

    def __init__(self, grid: GridMap, params: FanParams | None = None):
        self.grid = grid
        self.params = params or FanParams()
        w, h = grid.width, grid.height
        offsets, angles, rays = _offsets_and_rays(self.params, grid.resolution)
        sectors = [_sector_mask(angles, t, self.params.fov_deg) for t in range(4)]
        # Vectorised over robot positions: for a relative cell (dx, dy), the
        # array "is the cell at (x+dx, y+dy) a wall" for every (x, y) is a
        # slice of the wall grid padded by the range. A ray is blocked where
        # any of its cells' slices is True.
        R = int(np.abs(offsets).max()) if offsets.size else 0
        wall_p = np.zeros((h + 2 * R, w + 2 * R), dtype=bool)
        wall_p[R : R + h, R : R + w] = grid.cells == WALL
        target_p = np.zeros_like(wall_p)  # in the map and not a wall: may be in V
        target_p[R : R + h, R : R + w] = grid.cells != WALL

        def shifted(a: np.ndarray, dx: int, dy: int) -> np.ndarray:
            return a[R + dy : R + dy + h, R + dx : R + dx + w]

        free = grid.cells == 0
        visible = np.empty((len(offsets), h * w), dtype=bool)
        for m, ((ox, oy), ray) in enumerate(zip(offsets.tolist(), rays)):
            v = free & shifted(target_p, ox, oy)
            for dx, dy in ray.tolist():
                v &= ~shifted(wall_p, dx, dy)
            visible[m] = v.ravel()
        flat_offset = offsets[:, 1] * w + offsets[:, 0]
        pose_parts, cell_parts = [], []
        for t in range(4):
            ms = np.flatnonzero(sectors[t])
            rows, pos = np.nonzero(visible[ms])
            pose_parts.append(pos * 4 + t)
            cell_parts.append(pos + flat_offset[ms[rows]])
        poses = np.concatenate(pose_parts)
        cells = np.concatenate(cell_parts)
        order = np.lexsort((cells, poses))  # by pose, then cell: each V sorted ascending
        n_poses = grid.n_cells * 4
        indptr = np.zeros(n_poses + 1, dtype=np.int64)
        np.cumsum(np.bincount(poses, minlength=n_poses), out=indptr[1:])
        self.indptr, self.indices = indptr, cells[order].astype(np.int32)
        self.indptr.setflags(write=False)
        self.indices.setflags(write=False)

    def pose_index(self, pose: Pose) -> int:
        return (pose[1] * self.grid.width + pose[0]) * 4 + pose[2]

    def pose_of(self, index: int) -> Pose:
        """The pose of a pose index (the inverse of :meth:`pose_index`)."""
        flat, theta = divmod(int(index), 4)
        y, x = divmod(flat, self.grid.width)
        return Pose(x, y, theta)

    def cells(self, pose: Pose) -> np.ndarray:
        """Flat indices of the cells in V(pose), sorted ascending (a read-only view)."""
        p = self.pose_index(pose)
        return self.indices[self.indptr[p] : self.indptr[p + 1]]

    def size(self, pose: Pose) -> int:
        """|V(pose)|, counted in cells."""
        p = self.pose_index(pose)
        return int(self.indptr[p + 1] - self.indptr[p])

    def contains(self, pose: Pose, cell: tuple[int, int]) -> bool:
        v = self.cells(pose)
        i = self.grid.flat(*cell)
        j = np.searchsorted(v, i)
        return bool(j < v.size and v[j] == i)

    def view_counts(self) -> np.ndarray:
        """For each flat cell, the number of poses whose V contains it (0: never seen)."""
        counts = np.zeros(self.grid.n_cells, dtype=np.int64)
        np.add.at(counts, self.indices, 1)
        return counts
