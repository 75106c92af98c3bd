"""Base class for detectors that return boxes: h_L = projection ∘ (box ∩ its object's depth mode).

A box detector (OWL-ViT, GroundingDINO, YOLO) says *where in the image* the
expression's object is, as an axis-aligned box, but not which of the box's
pixels are the object: a mug's box also holds the table and the wall behind
it, and the mean depth of the box lands between them (docs/design.md §6). The
box becomes a mask with :func:`box_mask`, and the mask goes through the same
projection as every segmenter's (:mod:`lcom.model.projection`):

    D      = { d(u, v) : (u, v) ∈ box, d finite, d > 0 }
    h(k)   = #{ d ∈ D : ⌊d / Δ⌋ = k }                                   (Δ = ``bin``)
    M      = the bins k where h(k−1) + 2h(k) + h(k+1) is a local maximum and
             h(k−1) + h(k) + h(k+1) ≥ ``share`` · |D|: the box's depth modes
    W(m)   = [m·Δ − near, m·Δ + Δ + far]: the depths of a mode's object
    m*     = the mode of M whose W holds the most pixels of the box's centre
             (the middle half of its width and of its height)
    mask   = { (u, v) ∈ box : d(u, v) ∈ W(m*) }

Why the centre: a box frames its object, so the object fills the box's middle,
while what else the box holds — the wall and the table behind, an occluder
in front, the surface it stands on — comes in from the edges. The largest
mode of the whole box is often the background of a loose box, and the
nearest one an occluder. ``far`` reaches back over the object's visible depth
(its front surface to its sides), ``near`` allows for depth noise in front.
Measured with ground-truth boxes on rendered search looks
(``benchmarks/localisation_gt.py``, docs/results/detectors.md), with the
defaults chosen on looks of other rooms.
"""

from __future__ import annotations

import abc
from typing import TYPE_CHECKING

import numpy as np

from lcom.detect.mask_detector import MaskDetector

if TYPE_CHECKING:  # pragma: no cover
    from collections.abc import Sequence

Box = tuple[float, float, float, float]  # (x0, y0, x1, y1) in pixels, x1 > x0 and y1 > y0, right/bottom open

#: Depth histogram bin (metres) and the window kept around the chosen mode (metres in front, behind).
DEPTH_BIN = 0.02
NEAR = 0.04
FAR = 0.30
#: The least share of the box's valid depth pixels a mode must hold.
MODE_SHARE = 0.10


def box_pixels(box: Box, shape: tuple[int, int]) -> tuple[slice, slice]:
    """The (rows, columns) slices of ``box`` clipped to an image of ``shape`` (H, W); empty if it lies outside."""
    h, w = shape
    x0, y0, x1, y1 = (float(v) for v in box)
    if not all(np.isfinite([x0, y0, x1, y1])):
        raise ValueError(f"a box must be four finite pixel coordinates (x0, y0, x1, y1), got {box!r}")
    if x1 < x0 or y1 < y0:
        raise ValueError(f"a box needs x1 >= x0 and y1 >= y0 (x0, y0, x1, y1), got {box!r}")
    c0, c1 = int(np.clip(np.floor(x0), 0, w)), int(np.clip(np.ceil(x1), 0, w))
    r0, r1 = int(np.clip(np.floor(y0), 0, h)), int(np.clip(np.ceil(y1), 0, h))
    return slice(r0, r1), slice(c0, c1)


def depth_modes(depths: np.ndarray, bin: float = DEPTH_BIN, share: float = MODE_SHARE) -> np.ndarray:
    """The lower edges (metres, nearest first) of the depth bins that are modes of ``depths`` (module docstring).

    A mode is a bin whose count, smoothed with weights 1, 2, 1 over it and its neighbours, is a local maximum
    (the first bin of a plateau), and whose three bins hold ``share`` of the pixels; with none (a flat spread),
    the largest smoothed bin. Empty if no depths.
    """
    d = np.asarray(depths, dtype=np.float64).ravel()
    if d.size == 0:
        return np.zeros(0)
    if not bin > 0:
        raise ValueError(f"the depth bin must be > 0 metres, got {bin!r}")
    k = np.floor(d / bin).astype(np.int64)
    lo = int(k.min())
    padded = np.pad(np.bincount(k - lo).astype(np.float64), 1)
    mass = padded[:-2] + padded[1:-1] + padded[2:]  # pixels within a bin of each bin
    smooth = mass + padded[1:-1]  # weights 1, 2, 1: a lone bin is one peak, not three equal ones
    left = np.concatenate(([-1.0], smooth[:-1]))
    right = np.concatenate((smooth[1:], [-1.0]))
    modes = np.flatnonzero((smooth > left) & (smooth >= right) & (mass >= share * d.size))  # a plateau's first bin
    if not len(modes):
        modes = np.array([int(np.argmax(smooth))])
    return (lo + modes) * bin


def box_mask(box: Box | None, depth: np.ndarray, bin: float = DEPTH_BIN, near: float = NEAR, far: float = FAR,
             share: float = MODE_SHARE) -> np.ndarray:
    """The pixels of ``box`` at the depth of the object it frames (module docstring): bool H×W.

    ``box`` None, or a box with no valid depth inside the image, gives an all-False mask (z = NULL).
    """
    depth = np.asarray(depth)
    if depth.ndim != 2:
        raise ValueError(f"depth must be an HxW image in metres, got shape {depth.shape}")
    mask = np.zeros(depth.shape, dtype=bool)
    if box is None:
        return mask
    rows, cols = box_pixels(box, depth.shape)
    d = depth[rows, cols].astype(np.float64, copy=False)
    with np.errstate(invalid="ignore"):
        valid = np.isfinite(d) & (d > 0)
    modes = depth_modes(d[valid], bin, share)
    if not len(modes):
        return mask
    h, w = d.shape
    centre = (slice(h // 4, max(h - h // 4, h // 4 + 1)), slice(w // 4, max(w - w // 4, w // 4 + 1)))
    dc, vc = d[centre], valid[centre]
    with np.errstate(invalid="ignore"):
        held = [int((vc & (dc >= m - near) & (dc <= m + bin + far)).sum()) for m in modes]
        m = modes[int(np.argmax(held))]  # ties → the nearer mode
        mask[rows, cols] = valid & (d >= m - near) & (d <= m + bin + far)
    return mask


class BoxDetector(MaskDetector):
    """A detector that finds each expression's best box: subclasses implement :meth:`boxes`.

    The base turns each box into a mask with :func:`box_mask` and projects it as every mask is
    (:class:`MaskDetector`), so a box model shares the projection, the frame checks and the depth
    registration with the segmenters. ``detect_many`` calls :meth:`boxes` once with all expressions,
    so a model that scores several text queries against one image encoding does that work once.
    """

    #: :func:`box_mask`'s parameters (a subclass or an instance may set them from its options).
    depth_bin: float = DEPTH_BIN
    depth_near: float = NEAR
    depth_far: float = FAR
    mode_share: float = MODE_SHARE

    @abc.abstractmethod
    def boxes(self, rgb: np.ndarray, expressions: Sequence[str]) -> list[tuple[Box | None, float]]:
        """One (box or None, confidence) per expression, in order: the best box of each, None for "not seen".

        The confidence is reported for None too (for example the best box's score below the threshold).
        """

    def segment(self, rgb: np.ndarray, depth: np.ndarray, language: str) -> tuple[np.ndarray, float]:
        return self.segment_many(rgb, depth, [language])[0]

    def segment_many(self, rgb: np.ndarray, depth: np.ndarray, expressions: list[str]) -> list[tuple[np.ndarray, float]]:
        found = self.boxes(rgb, list(expressions))
        if len(found) != len(expressions):
            raise ValueError(f"{type(self).__name__}.boxes returned {len(found)} results for "
                             f"{len(expressions)} expressions; it must return one (box or None, confidence) each")
        return [(box_mask(box, depth, self.depth_bin, self.depth_near, self.depth_far, self.mode_share), float(c))
                for box, c in found]
