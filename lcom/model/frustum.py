"""The visible volume V(r) of a camera that tilts, precomputed for every pose (the 3D fan of docs/design.md §3).

A 3D pose r = (x, y, θ, pitch, height) puts the camera centre c over the
centre of the free cell (x, y) at one of ``FrustumParams.heights`` (metres),
looking along the heading θ (yaw ψ), tilted by one of ``pitches_deg``
(φ, positive up, negative down). With

    f = (cos ψ cos φ, sin ψ cos φ, sin φ)      forward (the optical axis)
    s = (sin ψ, −cos ψ, 0)                     right
    u = (−cos ψ sin φ, −sin ψ sin φ, cos φ)    up

a voxel v, with centre p and d = p − c, is in V(r) when

* v can hold the object (``VoxelMap.holdable``),
* it lies in the frustum: d·f > 0, |atan2(d·s, d·f)| ≤ hfov/2 and
  |atan2(d·u, d·f)| ≤ vfov/2 (a pinhole image's rectangle),
* ``min_range`` ≤ ‖d‖ ≤ ``max_range`` (metres, 3D),
* the line of sight is clear: the segment from c to p enters no occupied
  voxel. "Enters" means the segment meets the voxel's *open* box in a piece of
  positive length (more than 10⁻⁹ of the segment): touching a face, an edge or
  a corner does not count, as in the 2D fan. The target voxel itself is free.

Furniture therefore hides what is behind it, under a table top and inside a
closed cabinet, and a shelf board hides the shelf below it from a camera above.
With one height level, pitch 0 and the camera at the level's centre this is
the 2D fan of :mod:`lcom.model.fan` on a map without furniture (the segment
stays in the level's slab and crosses the same cells).

The table (``FrustumTable``) is built once per map, vectorised over every
camera cell at once: the segments' voxels come from one exact traversal per
relative offset (the Amanatides–Woo walk, written as the sorted crossings of
the x, y and z voxel boundaries: between two consecutive crossings the
segment lies in one open voxel, the one holding the interval's midpoint), and
the occupancy is bit-packed along x so that "is any voxel of this segment
occupied" is an OR of 64-cell words, for all camera cells at once.
Stored as CSR arrays like ``FanTable``: ``voxels(pose)`` is a slice.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from lcom.model.camera import robot_camera_pose
from lcom.model.grid import FREE, Direction, Pose
from lcom.model.voxels import VoxelMap, VoxelMapError

EPS = 1e-9


class Pose3(NamedTuple):
    """A 3D camera pose: the robot's cell and heading, and indices into the pitches and heights."""

    x: int
    y: int
    theta: int  # a Direction value
    pitch: int = 0  # index into FrustumParams.pitches_deg
    height: int = 0  # index into FrustumParams.heights

    @property
    def pose2d(self) -> Pose:
        return Pose(self.x, self.y, self.theta)


@dataclass(frozen=True)
class FrustumParams:
    """The camera's fields of view (degrees), ranges (metres), tilts (degrees, + up) and heights (metres)."""

    hfov_deg: float = 90.0
    vfov_deg: float = 60.0
    min_range: float = 0.5
    max_range: float = 4.0
    pitches_deg: tuple[float, ...] = (30.0, 0.0, -20.0, -45.0)
    heights: tuple[float, ...] = (0.6, 1.1)  # a crouch and a stand

    def __post_init__(self) -> None:
        for name in ("hfov_deg", "vfov_deg"):
            if not 0 < getattr(self, name) < 180:
                raise ValueError(f"{name} must be in (0, 180) degrees (a pinhole camera), got {getattr(self, name)}")
        if self.min_range < 0 or self.max_range <= self.min_range:
            raise ValueError(
                f"need 0 <= min_range < max_range, got min_range={self.min_range}, max_range={self.max_range}")
        object.__setattr__(self, "pitches_deg", tuple(float(p) for p in self.pitches_deg))
        object.__setattr__(self, "heights", tuple(float(h) for h in self.heights))
        if not self.pitches_deg or any(not -90 < p < 90 for p in self.pitches_deg):
            raise ValueError(f"pitches_deg must be one or more tilts in (-90, 90) degrees, got {self.pitches_deg}")
        if not self.heights or any(not (h > 0 and math.isfinite(h)) for h in self.heights):
            raise ValueError(f"heights must be one or more positive camera heights in metres, got {self.heights}")


def frustum_mask(d: np.ndarray, yaw: float, pitch_deg: float, params: FrustumParams) -> np.ndarray:
    """For offsets d [n, 3] (metres, voxel centre − camera centre): inside the frustum and the ranges."""
    p = math.radians(pitch_deg)
    f = np.array([math.cos(yaw) * math.cos(p), math.sin(yaw) * math.cos(p), math.sin(p)])
    s = np.array([math.sin(yaw), -math.cos(yaw), 0.0])
    u = np.array([-math.cos(yaw) * math.sin(p), -math.sin(yaw) * math.sin(p), math.cos(p)])
    a, b, c = d @ f, d @ s, d @ u
    dist = np.linalg.norm(d, axis=1)
    return ((a > 0) & (np.abs(np.arctan2(b, a)) <= math.radians(params.hfov_deg) / 2 + EPS)
            & (np.abs(np.arctan2(c, a)) <= math.radians(params.vfov_deg) / 2 + EPS)
            & (dist >= params.min_range - EPS) & (dist <= params.max_range + EPS))


def segment_voxels(offsets: np.ndarray, z0: float) -> tuple[np.ndarray, np.ndarray]:
    """The voxels each segment enters, exactly, vectorised over segments.

    In voxel units (x, y in cells, z in levels; boundaries at the integers) the
    segment i runs from (½, ½, z0) to (dx_i + ½, dy_i + ½, k_i + ½). Its
    crossings of the boundary planes, t ∈ (0, 1), sorted, cut it into pieces;
    a piece longer than EPS lies in one open voxel (no boundary inside it),
    found from its midpoint. Returns ``cells`` int [n, L, 3] (dx, dy, k) of
    those voxels in order from the camera, the target's own voxel left out,
    and ``valid`` bool [n, L] (rows are padded to the longest).
    """
    dx, dy, k = (offsets[:, i].astype(np.float64) for i in range(3))
    n = len(offsets)
    zt = k + 0.5
    r = int(np.abs(offsets[:, :2]).max()) if n else 0
    j = np.arange(1, r + 1, dtype=np.float64)[None]
    # x (and y) crosses the boundary j − ½ cells from its start, j = 1 … |dx|, at t = (j − ½) / |dx|
    tx = np.where(j <= np.abs(dx)[:, None], (j - 0.5) / np.maximum(np.abs(dx), 1)[:, None], 1.0)
    ty = np.where(j <= np.abs(dy)[:, None], (j - 0.5) / np.maximum(np.abs(dy), 1)[:, None], 1.0)
    top = int(max(math.ceil(z0), int(k.max()) + 1 if n else 1)) + 1
    b = np.arange(0, top + 1, dtype=np.float64)[None]
    lo, hi = np.minimum(z0, zt)[:, None], np.maximum(z0, zt)[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        tz = np.where((b > lo) & (b < hi), (b - z0) / (zt - z0)[:, None], 1.0)
    ts = np.sort(np.concatenate([np.zeros((n, 1)), tx, ty, tz, np.ones((n, 1))], axis=1), axis=1)
    mid = (ts[:, :-1] + ts[:, 1:]) / 2
    valid = ts[:, 1:] - ts[:, :-1] > EPS
    cells = np.stack([np.floor(0.5 + dx[:, None] * mid), np.floor(0.5 + dy[:, None] * mid),
                      np.floor(z0 + (zt - z0)[:, None] * mid)], axis=2).astype(np.int64)
    valid &= ~((cells[..., 0] == offsets[:, None, 0]) & (cells[..., 1] == offsets[:, None, 1])
               & (cells[..., 2] == offsets[:, None, 2]))
    # the valid pieces first, in order along the segment; then cut the padding to the longest row
    order = np.argsort(~valid, axis=1, kind="stable")
    valid = np.take_along_axis(valid, order, axis=1)
    cells = np.take_along_axis(cells, order[..., None], axis=1)
    width = int(valid.sum(axis=1).max()) if n else 0
    return cells[:, :width], valid[:, :width]


@functools.lru_cache(maxsize=32)  # depends only on geometry: shared by every map of that shape
def _offsets(params: FrustumParams, resolution: float, level_height: float, levels: int, h: int):
    """The offsets (dx, dy, k) one camera of height index ``h`` may see, and per (θ, pitch) which of them
    lie in its frustum. k is absolute (the camera's height is), dx, dy relative to its cell."""
    r = int(math.ceil(params.max_range / resolution))
    cam_z = params.heights[h]
    k, dy, dx = (a.ravel() for a in np.meshgrid(np.arange(levels), np.arange(-r, r + 1), np.arange(-r, r + 1),
                                                 indexing="ij"))
    offsets = np.stack([dx, dy, k], axis=1)
    d = np.stack([dx * resolution, dy * resolution, (k + 0.5) * level_height - cam_z], axis=1)
    masks = np.array([[frustum_mask(d, Direction(t).yaw, p, params) for p in params.pitches_deg] for t in range(4)])
    keep = masks.any(axis=(0, 1))
    return offsets[keep], masks[:, :, keep], cam_z / level_height


def _packed(a: np.ndarray, r: int) -> np.ndarray:
    """uint64 [levels + 1, 2r + 1, height + 2r, words]: ``a`` [levels, height, width] bool, padded False by r
    cells (and one all-False level: the padding of the segments), shifted by dx = j − r along x and
    bit-packed along x, bit x of a row ↔ a[k, y, x + dx]."""
    levels, h, w = a.shape
    words = -(-w // 64)
    pad = np.zeros((levels + 1, h + 2 * r, w + 2 * r + words * 64), dtype=bool)
    pad[:levels, r : r + h, r : r + w] = a
    out = np.empty((levels + 1, 2 * r + 1, h + 2 * r, words), dtype=np.uint64)
    for j in range(2 * r + 1):
        bits = np.packbits(pad[:, :, j : j + words * 64], axis=2, bitorder="little")
        out[:, j] = bits.view(np.uint64).reshape(levels + 1, h + 2 * r, words)
    return out


class FrustumTable:
    """V(r) for every 3D pose of ``vmap``.

    Pose index: ``((height · 4 + θ) · n_pitches + pitch) · n_cells + y · width + x`` (one block of the
    grid's cells per camera setting). Poses on non-free cells have empty V. Each V is sorted ascending
    by flat voxel index.
    """

    def __init__(self, vmap: VoxelMap, params: FrustumParams | None = None):
        self.vmap, self.params = vmap, params or FrustumParams()
        g = vmap.grid
        w, h, n = g.width, g.height, g.n_cells
        self.n_pitches, self.n_heights = len(self.params.pitches_deg), len(self.params.heights)
        r = int(math.ceil(self.params.max_range / g.resolution))
        occ_bits = _packed(vmap.occupied, r)
        hold_bits = _packed(vmap.holdable, r)
        free_bits = _packed((g.cells == FREE)[None], 0)[0, 0]  # [h, words]
        rows = np.arange(h)[None, :]
        counts, parts = [], []
        for hi in range(self.n_heights):
            offsets, masks, z0 = _offsets(self.params, g.resolution, vmap.level_height, vmap.levels, hi)
            seg, valid = segment_voxels(offsets, z0)
            # longest segments first: step i of the walk then concerns a prefix of the rows (half the work)
            by_length = np.argsort(-valid.sum(axis=1), kind="stable")
            offsets, masks, seg, valid = offsets[by_length], masks[:, :, by_length], seg[by_length], valid[by_length]
            longer = valid.sum(axis=0)  # longer[i]: how many segments have an (i + 1)-th voxel
            # padding, and the camera's own voxel when it stands above the top level, → the all-free level
            seg = np.where((valid & (seg[..., 2] < vmap.levels))[..., None], seg, [0, 0, vmap.levels])
            # blocked[m] = OR over the segment's voxels of "occupied", for every camera cell (bits along x)
            blocked = np.zeros((len(offsets), h, free_bits.shape[1]), dtype=np.uint64)
            for i in range(seg.shape[1]):
                sx, sy, sk = (seg[: longer[i], i, a] for a in range(3))
                blocked[: longer[i]] |= occ_bits[sk[:, None], (sx + r)[:, None], r + sy[:, None] + rows]
            visible = hold_bits[offsets[:, 2, None], (offsets[:, 0] + r)[:, None], r + offsets[:, 1, None] + rows]
            visible &= ~blocked
            visible &= free_bits[None]
            rel = offsets[:, 2] * n + offsets[:, 1] * w + offsets[:, 0]
            for t in range(4):
                for p in range(self.n_pitches):
                    ms = np.flatnonzero(masks[t, p])
                    ms = ms[np.argsort(rel[ms], kind="stable")]  # so that each cell's voxels come out ascending
                    cell, col = self._unpack(visible[ms], w)
                    counts.append(np.bincount(cell, minlength=n))
                    parts.append((cell + rel[ms][col]).astype(np.int32))
        indptr = np.zeros(len(counts) * n + 1, dtype=np.int64)
        np.cumsum(np.concatenate(counts), out=indptr[1:])
        self.indptr, self.indices = indptr, np.concatenate(parts) if parts else np.zeros(0, np.int32)
        self.indptr.setflags(write=False)
        self.indices.setflags(write=False)

    @staticmethod
    def _unpack(bits: np.ndarray, w: int) -> tuple[np.ndarray, np.ndarray]:
        """(camera cell, offset row) of every set bit of ``bits`` [m, h, words], ordered by cell then row.

        V is sparse (a few hundred voxels of thousands of offsets), so only the non-zero words are expanded
        to bits, and one sort of the keys cell · m + row puts them in order."""
        m, h, words = bits.shape
        row, y, word = np.nonzero(bits)
        flags = np.unpackbits(bits[row, y, word].view(np.uint8).reshape(-1, 8), axis=1, bitorder="little")
        i, b = np.nonzero(flags)
        x = word[i] * 64 + b
        key = np.sort((y[i] * w + x) * m + row[i])
        return np.divmod(key, m)

    # ---------------------------------------------------------------- poses
    def check_pose(self, pose: Pose3) -> Pose3:
        """``pose`` as a Pose3 whose indices exist; a clear error otherwise (a non-free cell is allowed: empty V)."""
        pose = Pose3(*(int(v) for v in pose))
        g = self.vmap.grid
        if not g.in_bounds(pose.x, pose.y) or pose.theta not in range(4) or pose.pitch not in range(self.n_pitches) \
                or pose.height not in range(self.n_heights):
            raise VoxelMapError(f"pose {tuple(pose)} needs a cell of the {g.width}x{g.height} map, a heading 0..3, a "
                                f"pitch index 0..{self.n_pitches - 1} and a height index 0..{self.n_heights - 1}")
        return pose

    def pose_index(self, pose: Pose3) -> int:
        x, y, t, p, hi = self.check_pose(pose)
        return ((hi * 4 + t) * self.n_pitches + p) * self.vmap.n_cells + self.vmap.grid.flat(x, y)

    def pose_of(self, index: int) -> Pose3:
        """The pose of a pose index (the inverse of :meth:`pose_index`)."""
        setting, cell = divmod(int(index), self.vmap.n_cells)
        rest, p = divmod(setting, self.n_pitches)
        hi, t = divmod(rest, 4)
        x, y = self.vmap.grid.unflat(cell)
        return Pose3(x, y, t, p, hi)

    @property
    def n_poses(self) -> int:
        return self.indptr.size - 1

    def voxels(self, pose: Pose3) -> np.ndarray:
        """Flat indices of the voxels in V(pose), sorted ascending (a read-only view)."""
        i = self.pose_index(pose)
        return self.indices[self.indptr[i] : self.indptr[i + 1]]

    def size(self, pose: Pose3) -> int:
        """|V(pose)|, counted in voxels."""
        i = self.pose_index(pose)
        return int(self.indptr[i + 1] - self.indptr[i])

    def contains(self, pose: Pose3, voxel: tuple[int, int, int]) -> bool:
        v = self.voxels(pose)
        i = self.vmap.flat(*voxel)
        j = np.searchsorted(v, i)
        return bool(j < v.size and v[j] == i)

    def view_counts(self) -> np.ndarray:
        """For each flat voxel, the number of poses whose V contains it (0: never seen)."""
        return np.bincount(self.indices, minlength=self.vmap.n_voxels)

    @property
    def nbytes(self) -> int:
        """Bytes of the CSR arrays."""
        return int(self.indptr.nbytes + self.indices.nbytes)

    def camera(self, pose: Pose3) -> np.ndarray:
        """``T_world_cam`` of the camera at ``pose`` (lcom.model.camera's convention: its pitch is + down)."""
        pose = self.check_pose(pose)
        return robot_camera_pose(pose.pose2d, self.vmap.grid, height=self.params.heights[pose.height],
                                 pitch_deg=-self.params.pitches_deg[pose.pitch])
