"""h_L's geometric half: a detector's mask → the observation z (docs/design.md §6).

Shared by every mask-producing detector and by a real robot (which supplies
its own intrinsics and extrinsics in :class:`lcom.camera.Camera`):

    mask → centroid pixel (ū, v̄) and mean depth d̄ over the mask's valid pixels
         → camera point ((ū − cx)·d̄/fx, (v̄ − cy)·d̄/fy, d̄)
         → world point T_world_cam · p_cam
         → grid cell → snapped into V (the nearest cell of V if it fell outside)

An empty mask, a mask with no valid depth, or an empty V give z = NULL (None).
"""

from __future__ import annotations

import numpy as np

from lcom.camera import Camera
from lcom.grid import GridMap

Cell = tuple[int, int]


def mask_to_point(mask: np.ndarray, depth: np.ndarray, camera: Camera) -> np.ndarray | None:
    """World point (3,) of the mask's centroid at its mean depth; None if none can be formed."""
    mask = np.asarray(mask, dtype=bool)
    depth = np.asarray(depth)
    if mask.shape != depth.shape:
        raise ValueError(f"mask shape {mask.shape} does not match depth shape {depth.shape}")
    k = camera.intrinsics
    if mask.shape != (k.height, k.width):
        raise ValueError(f"mask shape {mask.shape} does not match the camera's {k.height}x{k.width} image")
    valid = mask & np.isfinite(depth) & (depth > 0)
    if not valid.any():
        return None
    vs, us = np.nonzero(valid)
    return camera.backproject(float(us.mean()), float(vs.mean()), float(depth[valid].mean()))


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
    mask: np.ndarray, depth: np.ndarray, camera: Camera, grid: GridMap, view: np.ndarray
) -> Cell | None:
    """The full h_L projection: mask → z ∈ V ∪ {NULL}."""
    p = mask_to_point(mask, depth, camera)
    if p is None:
        return None
    return snap_to_view(grid.world_to_cell(p[0], p[1]), view, grid)
