"""``detector=hu``'s options: one dataclass holds each option's type, default, meaning and check.

It is the detector's structured config: the plugin registers it (Hydra then
rejects a wrong type at compose time, naming the key), and
:class:`~.detector.HuDetector` builds one from its keyword arguments, so the
value checks of ``__post_init__`` run for every way of building a detector.
The options' null defaults defer to the checkpoint's tuned values (its
``meta``). ``calibration`` — g_L's values and the evidence densities fitted
to the shipped weights by ``python -m lcom.stats`` — is data, not an option:
it stays in ``config.yaml`` beside this file (the command that fits it is
there too) and is typed loosely here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from lcom.plugins import yaml_default

from ...checks import number, optional_integer

COMPONENTS = ("total", "peak", "all")
CONFIDENCES = ("head", "raw")


def _raw_score(key: str, v) -> None:
    if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float)) or math.isnan(v)):
        raise ValueError(f"{key} must be a raw score (a number) or null (the checkpoint's tuned value), got {v!r}")


@dataclass
class HuConfig:
    """Every option of ``detector=hu`` (``detector.<key>=value``)."""

    name: str = "hu"
    checkpoint: str | None = None  # null → shipped hu_negatives.pt; also hu_no_negatives, or a path
    threshold: float | None = None  # raw-score (logit) mask threshold; null → the checkpoint's tuned one
    min_pixels: int | None = None  # smaller masks are NULL; null → the checkpoint's (meta.min_pixels, else 2)
    min_confidence: float | None = None  # masks with a lower mean raw score are NULL; null → the checkpoint's
    component: str = "total"  # blob to project: total (highest total score) | peak | all
    confidence: str = "head"  # head: the checkpoint's trained P(hit) (confidence.py) | raw: mean raw score
    min_hit_probability: float | None = None  # with the head: masks with a lower P(hit) are NULL; null → tuned
    num_threads: int | None = None  # torch CPU threads; null leaves torch's setting
    device: str = "cpu"  # torch device for inference
    calibration: Any = yaml_default(Path(__file__).resolve().parent / "config.yaml")

    def __post_init__(self) -> None:
        _raw_score("detector.threshold", self.threshold)
        optional_integer("detector.min_pixels", self.min_pixels, 0)
        _raw_score("detector.min_confidence", self.min_confidence)
        if self.component not in COMPONENTS:
            raise ValueError(f"detector.component must be 'total', 'peak' or 'all', got {self.component!r}")
        if self.confidence not in CONFIDENCES:
            raise ValueError(f"detector.confidence must be 'head' or 'raw', got {self.confidence!r}")
        number("detector.min_hit_probability", self.min_hit_probability, 0.0, 1.0, "a probability in [0, 1]",
               optional=True)
        optional_integer("detector.num_threads", self.num_threads, 0, " (0 or null: torch's setting)")
        if not isinstance(self.device, str) or not self.device:
            raise ValueError(f"detector.device must be a torch device such as cpu or cuda, got {self.device!r}")
