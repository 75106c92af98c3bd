"""Base class for detectors that segment the image: h_L = projection ∘ segmentation.

A subclass implements :meth:`MaskDetector.segment` (image + language → mask and
confidence); the base class turns the mask into z with :mod:`lcom.model.projection`,
so every mask-producing detector, simulated or on a real robot, shares one
projection.
"""

from __future__ import annotations

import abc
from typing import TYPE_CHECKING

import numpy as np

from lcom.model.projection import mask_to_cell
from lcom.model.registration import register_depth
from lcom.plugin.interfaces import Detection, Detector, Frame

if TYPE_CHECKING:  # pragma: no cover
    from lcom.model.problem import SearchProblem


class FrameError(ValueError):
    """A frame a detector cannot use (missing images, wrong size or dtype)."""


def check_frame(frame: Frame) -> None:
    """Raise FrameError unless ``frame`` carries matching rgb (uint8 H×W×3), depth (H×W) and camera."""
    if frame.rgb is None or frame.depth is None or frame.camera is None:
        raise FrameError(
            "this detector needs RGB-D frames with a camera; use an environment that renders images "
            "(env=household) or a detector that does not (detector=simulated)"
        )
    rgb, depth = np.asarray(frame.rgb), np.asarray(frame.depth)
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
        raise FrameError(f"rgb must be uint8 HxWx3, got {rgb.dtype} {rgb.shape}")
    if depth.ndim != 2 or not np.issubdtype(depth.dtype, np.floating):
        raise FrameError(f"depth must be an HxW float image in metres, got {depth.dtype} {depth.shape}")
    if frame.depth_camera is not None:
        kd = frame.depth_camera.intrinsics
        if depth.shape != (kd.height, kd.width):
            raise FrameError(f"depth is {depth.shape[1]}x{depth.shape[0]} but depth_camera's intrinsics are "
                             f"{kd.width}x{kd.height}")
    elif depth.shape != rgb.shape[:2]:
        raise FrameError(
            f"depth shape {depth.shape} does not match rgb {rgb.shape[:2]}; depth from a separate camera needs "
            "Frame.depth_camera (its intrinsics and extrinsics) to be registered into the RGB image"
        )
    k = frame.camera.intrinsics
    if (k.height, k.width) != rgb.shape[:2]:
        raise FrameError(f"camera intrinsics are {k.width}x{k.height} but the image is {rgb.shape[1]}x{rgb.shape[0]}")


#: :func:`keep_component`'s choices of the connected component to keep.
MASK_COMPONENTS = ("total", "peak", "all")


def keep_component(mask: np.ndarray, scores: np.ndarray, component: str = "total") -> np.ndarray:
    """One connected component (8-connected) of ``mask``, so that the cell the core projects is one object's
    and not the midpoint of two blobs.

    ``component``: ``total``, the component with the highest total of max(score, 0); ``peak``, the one
    holding the mask's highest score; ``all``, the mask as it is.
    """
    if component not in MASK_COMPONENTS:
        raise ValueError(f"component must be one of {', '.join(MASK_COMPONENTS)}, got {component!r}")
    mask = np.asarray(mask, dtype=bool)
    if component == "all" or not mask.any():
        return mask
    import cv2

    n, labels = cv2.connectedComponents(mask.astype(np.uint8), connectivity=8)
    if n <= 2:
        return mask
    if component == "peak":
        keep = int(labels.flat[int(np.argmax(np.where(mask, scores, -np.inf)))])
    else:
        totals = np.bincount(labels.ravel(), weights=np.maximum(scores, 0).ravel(), minlength=n)
        totals[0] = -np.inf
        keep = int(np.argmax(totals))
    return labels == keep


def aligned_depth(frame: Frame) -> np.ndarray:
    """The frame's depth in the RGB camera's pixels (registered from a separate depth camera if it has one)."""
    if frame.depth_camera is None:
        return frame.depth

    return register_depth(frame.depth, frame.depth_camera, frame.camera)


class MaskDetector(Detector):
    """A detector that returns a per-pixel mask for the expression."""

    needs_images = True

    @abc.abstractmethod
    def segment(self, rgb: np.ndarray, depth: np.ndarray, language: str) -> tuple[np.ndarray, float]:
        """Return (mask bool H×W, confidence). An all-False mask means "not seen".

        The confidence must be reported for empty masks too (e.g. the maximum
        raw score over the image).
        """

    def segment_many(self, rgb: np.ndarray, depth: np.ndarray, expressions: list[str]) -> list[tuple[np.ndarray, float]]:
        """:meth:`segment` of each expression in one image; a subclass that encodes the image once overrides it."""
        return [self.segment(rgb, depth, e) for e in expressions]

    def detect(self, frame: Frame, language: str, problem: SearchProblem) -> Detection:
        check_frame(frame)
        if not language or not language.strip():
            raise ValueError("the language expression is empty; say what to find, e.g. 'the red mug'")
        depth = aligned_depth(frame)
        mask, confidence = self.segment(frame.rgb, depth, language)
        return self._detection(frame, depth, mask, confidence, problem)

    def detect_many(self, frame: Frame, expressions, problem: SearchProblem) -> list[Detection]:
        """One frame's check, depth and :meth:`segment_many`, then each mask projected (docs/design.md §9)."""
        check_frame(frame)
        expressions = list(expressions)
        if any(not isinstance(e, str) or not e.strip() for e in expressions):
            raise ValueError("the language expression is empty; say what to find, e.g. 'the red mug'")
        depth = aligned_depth(frame)
        return [self._detection(frame, depth, m, c, problem)
                for m, c in self.segment_many(frame.rgb, depth, expressions)]

    def _detection(self, frame: Frame, depth: np.ndarray, mask, confidence, problem: SearchProblem) -> Detection:
        mask = np.asarray(mask, dtype=bool)
        cell = None
        if mask.any():
            cell = mask_to_cell(mask, depth, frame.camera, problem.grid, problem.view(frame.pose))
        return Detection(cell, float(confidence), mask=mask)
