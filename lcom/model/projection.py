"""h_L's geometric half: a detector's mask → the observation z (docs/design.md §6).

Shared by every mask-producing detector and by a real robot (which supplies
its own intrinsics and extrinsics in :class:`lcom.model.camera.Camera`). Every mask
pixel (u, v) with a valid depth d (finite, > 0; the others are ignored) is
back-projected and pushed back along its horizontal viewing ray, then the
grid cell that holds most of those points wins the vote:

    p_i   = T_world_cam · ((u − cx)·d/fx, (v − cy)·d/fy, d)      (camera → world)
    r_i   = (p_i,xy − c_xy) / ‖p_i,xy − c_xy‖                     (c: the camera centre)
    q_i   = p_i + δ · (r_i, 0)                                    (δ = ``depth_offset``)
    cell  = the most frequent ⌊q_i,xy / resolution⌋  (ties → the one whose centre is
            nearest the mean of the q_i, then the lowest (x, y))
    point = mean of the q_i in that cell
         → grid cell → snapped into V (the nearest cell of V if it fell outside)

Why (measured on household_large/val, docs/hu.md "Localisation"):

* δ: a camera sees an object's front surface, which lies about half the
  object's depth *in front of* its centre (the position a Find must name);
  δ = :data:`DEPTH_OFFSET` = 8 cm, about the half-depth of a typical household
  object (footprint radii 5–20 cm). 0 projects the visible surface itself.
* the vote: a detector's mask often leaks onto the furniture, the floor or
  the wall around the object; a mean (or the centroid pixel at the mean
  depth) is dragged a cell or more by those pixels, the majority cell is not
  while most pixels are the object's.

An empty mask, a mask with no valid depth, or an empty V give z = NULL (None).
"""

from __future__ import annotations

import numpy as np

from lcom.model.camera import Camera
from lcom.model.grid import GridMap

Cell = tuple[int, int]

#: Default push-back δ (metres) of the visible surface towards the object's centre
#: along the horizontal viewing ray: about half the depth of a household object.
DEPTH_OFFSET = 0.08
#: Default cell size (metres) of the vote when no grid is given (lcom's grids use 0.25 m).
RESOLUTION = 0.25


def mask_points(mask: np.ndarray, depth: np.ndarray, camera: Camera) -> np.ndarray:
    """World points (N, 3) of the mask's pixels with a valid depth (finite, > 0); N may be 0."""
    mask = np.asarray(mask, dtype=bool)
    depth = np.asarray(depth)
    if mask.shape != depth.shape:
        raise ValueError(f"mask shape {mask.shape} does not match depth shape {depth.shape}")
    k = camera.intrinsics
    if mask.shape != (k.height, k.width):
        raise ValueError(f"mask shape {mask.shape} does not match the camera's {k.height}x{k.width} image")
    d = depth.astype(np.float64, copy=False)
    with np.errstate(invalid="ignore"):
        valid = mask & np.isfinite(d) & (d > 0)
    vs, us = np.nonzero(valid)
    z = d[vs, us]
    p_cam = np.stack([(us - k.cx) * z / k.fx, (vs - k.cy) * z / k.fy, z], axis=1)
    T = np.asarray(camera.T_world_cam, dtype=np.float64)
    return p_cam @ T[:3, :3].T + T[:3, 3]


def mask_to_point(
    mask: np.ndarray,
    depth: np.ndarray,
    camera: Camera,
    resolution: float = RESOLUTION,
    depth_offset: float = DEPTH_OFFSET,
) -> np.ndarray | None:
    """World point (3,) of the object the mask shows (module docstring); None if none can be formed."""
    p = mask_points(mask, depth, camera)
    if len(p) == 0:
        return None
    ray = p[:, :2] - np.asarray(camera.T_world_cam, dtype=np.float64)[:2, 3]
    norm = np.linalg.norm(ray, axis=1, keepdims=True)
    ray = np.divide(ray, norm, out=np.zeros_like(ray), where=norm > 0)  # a point under the camera stays put
    q = p.copy()
    q[:, :2] += depth_offset * ray
    cells = np.floor(q[:, :2] / resolution).astype(np.int64)
    uniq, inverse, counts = np.unique(cells, axis=0, return_inverse=True, return_counts=True)
    top = np.flatnonzero(counts == counts.max())  # tied cells, in lexicographic (x, y) order
    if top.size > 1:  # the tied cell nearest the mean of all points; then the lowest (x, y)
        d2 = (((uniq[top] + 0.5) * resolution - q[:, :2].mean(axis=0)) ** 2).sum(axis=1)
        top = top[np.isclose(d2, d2.min(), rtol=0.0, atol=1e-12)]
    return q[inverse.reshape(-1) == top[0]].mean(axis=0)


def snap_to_view(cell: Cell, view: np.ndarray, grid: GridMap) -> Cell | None:
    """``cell`` if it is in V (flat indices ``view``), else the nearest cell of V; None if V is empty."""
    if view.size == 0:
        return None
    x, y = cell
    if grid.in_bounds(x, y):
        i = grid.flat(x, y)
        j = np.searchsorted(view, i)
        if j < view.size and view[j] == i:
            return (x, y)
    vx, vy = view % grid.width, view // grid.width
    best = int(np.argmin((vx - x) ** 2 + (vy - y) ** 2))  # ties → lowest flat index, deterministic
    return (int(vx[best]), int(vy[best]))


def mask_to_cell(
    mask: np.ndarray,
    depth: np.ndarray,
    camera: Camera,
    grid: GridMap,
    view: np.ndarray,
    depth_offset: float = DEPTH_OFFSET,
) -> Cell | None:
    """The full h_L projection: mask → z ∈ V ∪ {NULL}."""
    p = mask_to_point(mask, depth, camera, grid.resolution, depth_offset)
    if p is None:
        return None
    return snap_to_view(grid.world_to_cell(p[0], p[1]), view, grid)
