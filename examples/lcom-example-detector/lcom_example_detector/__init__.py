"""An example third-party detector plugin for lcom.

``detector=range_oracle`` sees the target with a probability that falls
linearly with distance (certain at the camera, ``p_far`` at max range), and
reports that probability as its confidence. Misses come out as NULL, so a
low confidence really does mean "could have missed it": g_L's bins matter.

It needs the privileged target cell, so it runs with ``env=grid``. A real
image detector subclasses :class:`lcom.detect.mask_detector.MaskDetector` and
implements ``segment(rgb, depth, language)``: ``detector=colour_blob``
(:mod:`.colour_blob`) is one, with its g_L calibration measured by
``python -m lcom.stats`` on household search looks.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from lcom.api import Detection, Detector, hookimpl, load_config

from .colour_blob import ColourBlobDetector

__all__ = ["ColourBlobDetector", "RangeOracle"]


class RangeOracle(Detector):
    needs_images = False
    independent_repeats = True  # each look draws afresh

    def __init__(self, p_far: float = 0.3):
        if not 0.0 <= p_far <= 1.0:
            raise ValueError(f"p_far must be a probability, got {p_far}")
        self.p_far = p_far
        self._rng = np.random.default_rng(0)

    def reset(self, task, seed: int) -> None:
        self._rng = np.random.default_rng(seed)  # per-instance RNG: same seed, same episode

    def detect(self, frame, language, problem):
        if not problem.fan.contains(frame.pose, frame.target_cell):
            return Detection(None, 0.0)
        dx, dy = frame.target_cell[0] - frame.pose.x, frame.target_cell[1] - frame.pose.y
        frac = math.hypot(dx, dy) * problem.grid.resolution / problem.fan.params.max_range
        p_see = 1.0 - (1.0 - self.p_far) * min(frac, 1.0)
        seen = self._rng.random() < p_see
        return Detection(tuple(frame.target_cell) if seen else None, float(p_see))


#: colour_blob's calibration file, as `python -m lcom.stats detector=colour_blob ... split=val` wrote it
CALIBRATION_FILE = Path(__file__).resolve().parent / "colour_blob_calibration.yaml"


@hookimpl
def lcom_register_detectors(register):
    register(
        "range_oracle",
        RangeOracle,
        description="example plugin: sees the target with probability falling with range",
        config={
            "p_far": 0.3,
            "calibration": {
                "static": {"sigma": 0.3, "tpr": 0.65, "tnr": 0.99},
                "threshold": 0.7,
                "high": {"tpr": 0.85},
                "low": {"tpr": 0.45},
            },
        },
    )
    register(
        "colour_blob",
        ColourBlobDetector,
        description="example plugin: the largest blob of the expression's colour (an image detector via MaskDetector)",
        config={"max_distance": 25.0, "lightness_weight": 0.35, "min_pixels": 6,
                **load_config(CALIBRATION_FILE)},
    )
