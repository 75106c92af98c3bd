"""Depth from one camera registered into another camera's image, per pixel.

A robot such as the paper's Spot has separate RGB and depth cameras (their
own resolution, field of view and mounting). h_L segments the RGB image and
projects the mask with depth, so the depth must first be expressed in the
RGB camera's pixels:

    p_d   = z_d(u, v) · K_d⁻¹ [u, v, 1]ᵀ                 (back-project every valid depth pixel)
    p_rgb = T_rgb_world · T_world_depth · p_d             (change of frame: the two extrinsics)
    (u', v') = round(K_rgb p_rgb / z_rgb),  z_rgb = p_rgb,z (project; keep the nearest per pixel: a z-buffer)

Pixels of the RGB image that no depth pixel lands on are 0 (no depth), and
are then ignored by the projection like any hole; invalid depth (0, NaN,
inf: real sensors have holes) is dropped before back-projection. Numpy over
all pixels; no per-pixel Python loop.
"""

from __future__ import annotations

import numpy as np

from lcom.model.camera import Camera


def valid_depth(depth: np.ndarray) -> np.ndarray:
    """Where a depth image has a measurement: finite and > 0."""
    d = np.asarray(depth, dtype=np.float32)
    return np.isfinite(d) & (d > 0)


def register_depth(depth: np.ndarray, depth_camera: Camera, rgb_camera: Camera, fill_holes: bool = True) -> np.ndarray:
    """``depth`` (H_d×W_d metres, from ``depth_camera``) as z-depth in ``rgb_camera``'s H×W image.

    ``fill_holes``: a depth camera coarser than the RGB one leaves a pattern
    of empty pixels between the projected points; each empty pixel whose
    3×3 neighbourhood holds measurements takes the nearest of them (the
    foreground, as the z-buffer would).
    """
    d = np.asarray(depth, dtype=np.float32)
    kd, kr = depth_camera.intrinsics, rgb_camera.intrinsics
    if d.shape != (kd.height, kd.width):
        raise ValueError(f"depth image is {d.shape[1]}x{d.shape[0]} but its camera's intrinsics say "
                         f"{kd.width}x{kd.height}")
    ok = valid_depth(d)
    v, u = np.nonzero(ok)
    z = d[v, u].astype(np.float64)
    pts = np.stack([(u - kd.cx) * z / kd.fx, (v - kd.cy) * z / kd.fy, z, np.ones_like(z)])
    T = np.linalg.inv(rgb_camera.T_world_cam) @ depth_camera.T_world_cam  # depth camera → RGB camera
    p = T @ pts
    zr = p[2]
    front = zr > 1e-6
    ur = np.rint(kr.fx * p[0, front] / zr[front] + kr.cx).astype(np.int64)
    vr = np.rint(kr.fy * p[1, front] / zr[front] + kr.cy).astype(np.int64)
    zr = zr[front]
    inside = (ur >= 0) & (ur < kr.width) & (vr >= 0) & (vr < kr.height)
    ur, vr, zr = ur[inside], vr[inside], zr[inside]
    out = np.full(kr.height * kr.width, np.inf)
    np.minimum.at(out, vr * kr.width + ur, zr)  # z-buffer: the nearest surface wins
    out = out.reshape(kr.height, kr.width)
    if fill_holes:
        out = _fill_holes(out)
    out[~np.isfinite(out)] = 0.0
    return out.astype(np.float32)


def _fill_holes(z: np.ndarray) -> np.ndarray:
    """Empty (inf) pixels take the minimum of their 3×3 neighbourhood (one pass)."""
    pad = np.pad(z, 1, constant_values=np.inf)
    h, w = z.shape
    nb = np.min(np.stack([pad[dy: dy + h, dx: dx + w] for dy in range(3) for dx in range(3)]), axis=0)
    return np.where(np.isfinite(z), z, nb)
