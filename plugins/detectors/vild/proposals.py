"""Class-agnostic region proposals from an RGB-D frame with OpenCV.

ViLD scores *regions*; it takes them from a proposal network. We have no
trained proposal network, so proposals come from the image's discontinuities,
which in a rendered (or real) room separate objects well:

    boundary = colour edges (Sobel magnitude in CIE Lab) ∪ depth edges (|∇d| / d)
    segments = connected components of the pixels that are not boundary
    regions  = segments (grown back over the boundary) whose area is plausible,
               at several edge thresholds (coarse to fine), then
               non-maximum suppression by mask IoU.

Everything is vectorised OpenCV / numpy: ~1–3 ms a 160×120 frame on one core.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import cv2
import numpy as np


@dataclass(frozen=True)
class Region:
    """One proposal: a boolean mask and its bounding box ``(x0, y0, x1, y1)`` (x1, y1 exclusive)."""

    mask: np.ndarray
    box: tuple[int, int, int, int]
    area: int


@dataclass(frozen=True)
class ProposalConfig:
    """Knobs of :func:`propose`.

    ``color_edges`` / ``depth_edges``: one threshold per level (paired), Lab
    gradient magnitude and relative depth gradient; a level with a larger
    threshold gives coarser segments. ``min_area`` in pixels, ``max_area``
    as a fraction of the image (walls and floor are not objects).
    ``nms_iou``: two proposals whose masks overlap more than this are one.
    """

    color_edges: Sequence[float] = (10.0, 22.0)
    depth_edges: Sequence[float] = (0.03, 0.08)
    use_color: bool = True
    use_depth: bool = True
    min_area: int = 6
    max_area: float = 0.25
    nms_iou: float = 0.8
    max_proposals: int = 64
    grow: int = 1
    extra: dict = field(default_factory=dict)

    @classmethod
    def from_dict(cls, cfg: dict | None) -> ProposalConfig:
        cfg = dict(cfg or {})
        known = set(cls.__dataclass_fields__) - {"extra"}
        unknown = set(cfg) - known
        if unknown:
            raise ValueError(f"unknown proposal options {sorted(unknown)}; known: {sorted(known)}")
        for k in ("color_edges", "depth_edges"):
            if k in cfg:
                cfg[k] = tuple(float(v) for v in cfg[k])
        c = cls(**cfg)
        if len(c.color_edges) != len(c.depth_edges):
            raise ValueError("color_edges and depth_edges need one threshold per level (same length)")
        if not (c.use_color or c.use_depth):
            raise ValueError("proposals need colour edges, depth edges or both (use_color / use_depth)")
        return c


def _color_gradient(rgb: np.ndarray) -> np.ndarray:
    lab = cv2.cvtColor(rgb, cv2.COLOR_RGB2LAB).astype(np.float32)
    # OpenCV's 8-bit Lab stretches L to 0..255; bring it back to 0..100 so a unit is one ΔE.
    lab[..., 0] *= 100.0 / 255.0
    gx = cv2.Sobel(lab, cv2.CV_32F, 1, 0, ksize=3) / 4.0  # /4 undoes the Sobel kernel's gain
    gy = cv2.Sobel(lab, cv2.CV_32F, 0, 1, ksize=3) / 4.0
    return np.sqrt((gx * gx + gy * gy).sum(axis=2))


def _depth_gradient(depth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    d = np.asarray(depth, dtype=np.float32)
    valid = np.isfinite(d) & (d > 0)
    d = np.where(valid, d, 0.0).astype(np.float32)
    gx = cv2.Sobel(d, cv2.CV_32F, 1, 0, ksize=3) / 4.0
    gy = cv2.Sobel(d, cv2.CV_32F, 0, 1, ksize=3) / 4.0
    rel = np.sqrt(gx * gx + gy * gy) / np.maximum(d, 1e-3)
    return rel, valid


def propose(rgb: np.ndarray, depth: np.ndarray, config: ProposalConfig | None = None) -> list[Region]:
    """Class-agnostic regions of ``rgb`` (uint8 H×W×3) and ``depth`` (H×W metres), largest first.

    Returns an empty list when nothing in the image looks like an object
    (e.g. a blank wall); callers treat that as a null observation.
    """
    cfg = config or ProposalConfig()
    rgb = np.ascontiguousarray(rgb)
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
        raise ValueError(f"rgb must be uint8 HxWx3, got {rgb.dtype} {rgb.shape}")
    h, w = rgb.shape[:2]
    if np.shape(depth) != (h, w):
        raise ValueError(f"depth shape {np.shape(depth)} does not match rgb {(h, w)}")
    cg = _color_gradient(rgb) if cfg.use_color else None
    dg, valid = _depth_gradient(depth)
    max_area = cfg.max_area * h * w
    kernel = np.ones((2 * cfg.grow + 1, 2 * cfg.grow + 1), np.uint8) if cfg.grow > 0 else None

    # Candidates as box-local masks: full-image masks for hundreds of segments would cost more
    # than everything else together.
    cands: list[tuple[int, tuple[int, int, int, int], np.ndarray]] = []
    for ct, dt in zip(cfg.color_edges, cfg.depth_edges):
        boundary = ~valid
        if cg is not None:
            boundary = boundary | (cg > ct)
        if cfg.use_depth:
            boundary = boundary | (dg > dt)
        n, labels, stats, _ = cv2.connectedComponentsWithStats((~boundary).astype(np.uint8), connectivity=4)
        areas = stats[1:, cv2.CC_STAT_AREA]
        # A segment shrinks by the edge band on each side; judge its area after growing back.
        keep = np.nonzero((areas >= max(1, cfg.min_area // 3)) & (areas <= max_area))[0] + 1
        for lab in keep:
            x, y, bw, bh = stats[lab, :4]
            x0, y0 = max(x - cfg.grow, 0), max(y - cfg.grow, 0)
            x1, y1 = min(x + bw + cfg.grow, w), min(y + bh + cfg.grow, h)
            sub = labels[y0:y1, x0:x1] == lab
            if kernel is not None:
                sub = cv2.dilate(sub.astype(np.uint8), kernel).astype(bool) & valid[y0:y1, x0:x1]
            a = int(sub.sum())
            if cfg.min_area <= a <= max_area:
                cands.append((a, (int(x0), int(y0), int(x1), int(y1)), sub))
    if not cands:
        return []
    cands.sort(key=lambda c: -c[0])
    kept: list[tuple[int, tuple[int, int, int, int], np.ndarray]] = []
    for a, (x0, y0, x1, y1), sub in cands:  # greedy NMS by mask IoU, box-overlap pre-filter
        dup = False
        for b, (u0, v0, u1, v1), other in kept:
            if a < cfg.nms_iou * b:  # IoU ≤ a / b: cannot be a duplicate (kept are larger)
                continue
            ix0, iy0, ix1, iy1 = max(x0, u0), max(y0, v0), min(x1, u1), min(y1, v1)
            if ix0 >= ix1 or iy0 >= iy1:
                continue
            inter = int((sub[iy0 - y0 : iy1 - y0, ix0 - x0 : ix1 - x0] & other[iy0 - v0 : iy1 - v0, ix0 - u0 : ix1 - u0]).sum())
            if inter / (a + b - inter) > cfg.nms_iou:
                dup = True
                break
        if not dup:
            kept.append((a, (x0, y0, x1, y1), sub))
    # Keep the smallest if too many: small objects are the targets, large segments are furniture.
    kept = kept[-cfg.max_proposals :]
    out = []
    for a, (x0, y0, x1, y1), sub in kept:
        m = np.zeros((h, w), bool)
        m[y0:y1, x0:x1] = sub
        ys, xs = np.nonzero(sub)
        out.append(Region(m, (x0 + int(xs.min()), y0 + int(ys.min()), x0 + int(xs.max()) + 1,
                              y0 + int(ys.max()) + 1), a))
    return out


def best_iou(regions: Sequence[Region], target: np.ndarray) -> float:
    """The best mask IoU between any proposal and ``target`` (0 if there is none)."""
    target = np.asarray(target, bool)
    if not regions or not target.any():
        return 0.0
    stack = np.stack([r.mask for r in regions]).reshape(len(regions), -1)
    t = target.reshape(-1)
    inter = (stack & t).sum(1)
    union = (stack | t).sum(1)
    return float((inter / np.maximum(union, 1)).max())
