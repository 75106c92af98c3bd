"""The fan-shaped sensor region V(r), precomputed for every pose (DESIGN.md §3).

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

from lcom.grid import WALL, Direction, GridMap, Pose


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
def _offsets_and_rays(params: FanParams, resolution: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """All cell offsets within range, their distance, and the cells each ray crosses.

    Returns ``offsets`` [M, 2] (dx, dy in cells), ``angles`` [M] and ``rays``
    [M, L, 2]: the cells strictly between the centres that the segment from
    (0, 0) to the offset passes through, padded with (0, 0), which is never a
    wall for a robot that stands on a free cell.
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
    length = max(1, max(len(c) for c in rays_list))
    # Pad with (0, 0): the robot's own cell, never a wall for a robot on a free cell.
    rays = np.zeros((len(rays_list), length, 2), dtype=np.int64)
    for i, c in enumerate(rays_list):
        if c:
            rays[i, : len(c)] = c
    return offsets, angles, rays


def _sector_mask(angles: np.ndarray, theta: int, fov_deg: float) -> np.ndarray:
    diff = np.angle(np.exp(1j * (angles - Direction(theta).yaw)))
    return np.abs(diff) <= math.radians(fov_deg) / 2 + 1e-9


class FanTable:
    """V(r) for every pose of ``grid``.

    Pose index: ``flat(x, y) * 4 + θ``. Poses on non-free cells have empty V.
    """

    def __init__(self, grid: GridMap, params: FanParams | None = None, chunk: int = 256):
        self.grid = grid
        self.params = params or FanParams()
        w, h = grid.width, grid.height
        offsets, angles, rays = _offsets_and_rays(self.params, grid.resolution)
        sectors = [_sector_mask(angles, t, self.params.fov_deg) for t in range(4)]
        wall = grid.cells == WALL
        free_idx = np.flatnonzero(grid.free_mask)
        pose_parts, cell_parts = [], []
        for start in range(0, free_idx.size, chunk):
            idx = free_idx[start : start + chunk]
            x0, y0 = (idx % w)[:, None], (idx // w)[:, None]
            tx, ty = x0 + offsets[None, :, 0], y0 + offsets[None, :, 1]
            inside = (tx >= 0) & (tx < w) & (ty >= 0) & (ty < h)
            txc, tyc = np.clip(tx, 0, w - 1), np.clip(ty, 0, h - 1)
            ok = inside & ~wall[tyc, txc]
            rx = np.clip(x0[:, :, None] + rays[None, :, :, 0], 0, w - 1)
            ry = np.clip(y0[:, :, None] + rays[None, :, :, 1], 0, h - 1)
            # A ray cell outside the map cannot lie between two in-map centres,
            # so clipping only ever touches padding entries.
            visible = ok & ~wall[ry, rx].any(axis=2)
            flat_t = tyc * w + txc
            for t in range(4):
                rows, cols = np.nonzero(visible & sectors[t][None, :])
                pose_parts.append(idx[rows] * 4 + t)
                cell_parts.append(flat_t[rows, cols])
        poses = np.concatenate(pose_parts) if pose_parts else np.zeros(0, np.int64)
        cells = np.concatenate(cell_parts) if cell_parts else np.zeros(0, np.int64)
        order = np.lexsort((cells, poses))  # by pose, then cell: each V sorted ascending
        n_poses = grid.n_cells * 4
        indptr = np.zeros(n_poses + 1, dtype=np.int64)
        np.cumsum(np.bincount(poses, minlength=n_poses), out=indptr[1:])
        self.indptr, self.indices = indptr, cells[order].astype(np.int32)
        self.indptr.setflags(write=False)
        self.indices.setflags(write=False)

    def pose_index(self, pose: Pose) -> int:
        return (pose[1] * self.grid.width + pose[0]) * 4 + pose[2]

    def cells(self, pose: Pose) -> np.ndarray:
        """Flat indices of the cells in V(pose), sorted ascending (a read-only view)."""
        p = self.pose_index(pose)
        return self.indices[self.indptr[p] : self.indptr[p + 1]]

    def size(self, pose: Pose) -> int:
        """|V(pose)|, counted in cells."""
        p = self.pose_index(pose)
        return int(self.indptr[p + 1] - self.indptr[p])

    def mask(self, pose: Pose) -> np.ndarray:
        """Flat bool mask over all cells: True where the cell is in V(pose)."""
        m = np.zeros(self.grid.n_cells, dtype=bool)
        m[self.cells(pose)] = True
        return m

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
