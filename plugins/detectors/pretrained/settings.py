"""The options of ``detector=clipseg`` and ``detector=owl``: one dataclass each holds every option's type,
default, meaning and check (Hydra rejects a wrong type at compose time, ``__post_init__`` a wrong value).

``calibration`` is g_L's section; it comes from the YAML beside this file and is a placeholder prior, not a fit
to any real model's looks (MODEL_CARD.md says how to fit your own).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from lcom.api import MASK_COMPONENTS, BoxDetector, yaml_default

from ...checks import choice, integer, number, optional_integer

HERE = Path(__file__).resolve().parent
#: detector.variant of detector=owl → (the transformers model type, its default hub id).
OWL_VARIANTS = {"owlv2": ("owlv2", "google/owlv2-base-patch16-ensemble"),
                "owlvit": ("owlvit", "google/owlvit-base-patch32")}
CLIPSEG_MODEL = "CIDAS/clipseg-rd64-refined"


def _common(device: str, num_threads: int | None, model: str | None) -> None:
    if not isinstance(device, str) or not (device in ("auto", "cpu") or device.startswith("cuda")):
        raise ValueError(f"detector.device must be auto, cpu, cuda or cuda:<n>, got {device!r}")
    optional_integer("detector.num_threads", num_threads, 0, " (0 or null: torch's setting)")
    if model is not None and (not isinstance(model, str) or not model.strip()):
        raise ValueError(f"detector.model must be a local model folder or a Hugging Face hub id, got {model!r}")


@dataclass
class ClipSegConfig:
    """Every option of ``detector=clipseg`` (``detector.<key>=value``)."""

    name: str = "clipseg"
    model: str = CLIPSEG_MODEL  # a local folder (save_pretrained) or a hub id (downloaded once into the HF cache)
    threshold: float = 0.4  # mask = {σ(logit) > threshold}, per pixel, at the image's size
    min_pixels: int = 20  # smaller masks are NULL (pixels of the image)
    component: str = "total"  # blob to project: total (highest total probability) | peak | all
    device: str = "auto"  # auto (cuda when torch sees one, else cpu) | cpu | cuda
    num_threads: int | None = None  # torch CPU threads; null leaves torch's setting
    calibration: Any = yaml_default(HERE / "clipseg.yaml")

    def __post_init__(self) -> None:
        _common(self.device, self.num_threads, self.model)
        number("detector.threshold", self.threshold, 0.0, 1.0, "a probability in [0, 1]")
        integer("detector.min_pixels", self.min_pixels, 1, " (pixels)")
        choice("detector.component", self.component, MASK_COMPONENTS)


@dataclass
class OwlConfig:
    """Every option of ``detector=owl`` (``detector.<key>=value``)."""

    name: str = "owl"
    variant: str = "owlv2"  # owlv2 (Owlv2ForObjectDetection) | owlvit (OwlViTForObjectDetection)
    model: str | None = None  # null → the variant's hub id; else a local folder or a hub id
    threshold: float = 0.1  # the best box's score σ(logit) must reach this, else NULL
    depth_bin: float = BoxDetector.depth_bin  # box → mask (lcom.api.box_mask): the depth histogram's bin, metres
    depth_near: float = BoxDetector.depth_near  # keep pixels this far in front of the object's depth mode (m)
    depth_far: float = BoxDetector.depth_far  # ... and this far behind it (the object's visible depth)
    mode_share: float = BoxDetector.mode_share  # the least share of the box's depth pixels a mode must hold
    device: str = "auto"  # auto (cuda when torch sees one, else cpu) | cpu | cuda
    num_threads: int | None = None  # torch CPU threads; null leaves torch's setting
    calibration: Any = yaml_default(HERE / "owl.yaml")

    def __post_init__(self) -> None:
        choice("detector.variant", self.variant, OWL_VARIANTS)
        _common(self.device, self.num_threads, self.model)
        number("detector.threshold", self.threshold, 0.0, 1.0, "a probability in [0, 1]")
        number("detector.depth_bin", self.depth_bin, 1e-4, 10.0, "a bin width in metres (> 0)")
        number("detector.depth_near", self.depth_near, 0.0, 10.0, "metres >= 0")
        number("detector.depth_far", self.depth_far, 0.0, 10.0, "metres >= 0")
        number("detector.mode_share", self.mode_share, 0.0, 1.0, "a share in [0, 1]")
