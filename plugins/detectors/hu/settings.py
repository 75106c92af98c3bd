"""``detector=hu``'s options and its training's: one dataclass each holds every option's type, default,
meaning and check (:class:`HuConfig` for ``detector.*``, :class:`HuTrainConfig` for ``python -m lcom.train``'s
``train.*``).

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
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lcom.api import MASK_COMPONENTS, PHRASINGS, yaml_default

from ...checks import choice, integer, number, optional_integer

COMPONENTS = MASK_COMPONENTS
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


PIXEL_LOSSES = ("balanced", "weighted")


@dataclass
class HuModelOptions:
    """The network's size (``train.model.<key>``); the model itself is :class:`.model.HuConfig`."""

    widths: list[int] = field(default_factory=lambda: [16, 40, 80, 128])  # encoder channels at stride 2, 4, 8, 16
    dim: int = 64  # pixel features at stride 4
    hidden: int = 64  # FiLM head width
    text_hidden: int = 256

    def __post_init__(self) -> None:
        if len(self.widths) != 4:
            raise ValueError(f"train.model.widths must be 4 channel counts (stride 2, 4, 8, 16), got {list(self.widths)}")
        for i, w in enumerate(self.widths):
            integer(f"train.model.widths[{i}]", w, 1)
        for key in ("dim", "hidden", "text_hidden"):
            integer(f"train.model.{key}", getattr(self, key), 1)


#: the values of ``train.device``: auto (the GPU when torch sees one, else the CPU), cpu, cuda, cuda:N
TRAIN_DEVICES = re.compile(r"auto|cpu|cuda(:\d+)?")


def check_device(name) -> str:
    """``name`` if it is a ``train.device`` value (TRAIN_DEVICES), else ValueError naming the choices."""
    if not TRAIN_DEVICES.fullmatch(str(name)):
        raise ValueError(f"train.device must be auto, cpu, cuda or cuda:N, got {name!r}")
    return str(name)


@dataclass
class HuTrainConfig:
    """Every option of ``python -m lcom.train detector=hu`` (``train.<key>=value``; plugins/detectors/hu/train.py)."""

    data: str = "data/household"  # dataset folder (train-*/val-* shards), relative to where you run
    out: str | None = None  # null → the Hydra run directory; a folder here makes runs resumable
    negatives: bool = True  # false: the paper's ablation, trained without negative examples
    seed: int = 0
    epochs: int = 6
    max_minutes: float = 0  # > 0: stop (and save) after this much training time
    batch_size: int = 12  # images per step; each is scored against several captions (train.py)
    lr: float = 0.002
    weight_decay: float = 0.0001
    pixel_loss: str = "balanced"  # balanced (target mean vs background mean) | weighted (pos_weight)
    fg_weight: float = 1.0  # weight of the target pixels (balanced: vs the background mean; weighted: pos_weight)
    image_loss_weight: float = 1.0  # weight of the top-k hard-negative / target terms
    topk: int = 8  # pixels in the top-k terms
    margin_px: int = 4  # band around the target the hard-negative term ignores
    other_objects: int = 3  # captions of other visible objects per image (their masks as targets)
    cross_negatives: int = 2  # captions borrowed from other images whose category no visible object has
    min_object_pixels: int = 4  # other objects smaller than this give no caption
    swap_captions: int = 2  # attribute swaps per image: a visible category in another colour (hard negatives)
    swap_from_step: int = 0  # ... from this global step on (a curriculum: categories first)
    aux_weight: float = 1.0  # weight of the auxiliary dense heads (category / colour / size per pixel); 0: none
    flip: bool = True  # mirror images (and swap left/right in the expression)
    phrasing: str = "canonical"  # canonical | varied: objects' expressions also said as lcom.detect.phrasing words them
    variants_per_caption: int = 6  # with varied: other phrasings drawn for each expression
    variant_share: float = 0.5  # with varied: the chance that a caption is said another way
    num_threads: int = 2
    device: str = "auto"  # auto: the GPU when torch sees one (cuda), else cpu | cpu | cuda | cuda:N
    resume: bool = True  # continue from <out>/last.pt when it exists
    init: str | None = None  # start from this checkpoint's weights (a path or a shipped name); new optimizer and schedule
    checkpoint_every: int = 100
    limit_train: int | None = None
    limit_val: int | None = 256
    val_split: str = "val"
    progress_interval: float = 5
    export: str | None = None  # also copy the final model.pt to this path
    model: HuModelOptions = field(default_factory=HuModelOptions)

    def __post_init__(self) -> None:
        for key, lo in (("epochs", 1), ("batch_size", 1), ("topk", 1), ("margin_px", 0), ("other_objects", 0),
                        ("cross_negatives", 0), ("min_object_pixels", 0), ("swap_captions", 0),
                        ("swap_from_step", 0), ("num_threads", 0), ("checkpoint_every", 1), ("seed", 0),
                        ("variants_per_caption", 1)):
            integer(f"train.{key}", getattr(self, key), lo)
        optional_integer("train.limit_train", self.limit_train, 1)
        optional_integer("train.limit_val", self.limit_val, 1)
        number("train.lr", self.lr, 0.0, what="a learning rate > 0")
        if not self.lr > 0:
            raise ValueError(f"train.lr must be a learning rate > 0, got {self.lr!r}")
        for key in ("weight_decay", "fg_weight", "image_loss_weight", "aux_weight", "max_minutes", "progress_interval"):
            number(f"train.{key}", getattr(self, key), 0.0, what="a finite number >= 0")
        choice("train.pixel_loss", self.pixel_loss, PIXEL_LOSSES)
        choice("train.phrasing", self.phrasing, PHRASINGS)
        number("train.variant_share", self.variant_share, 0.0, 1.0, what="a share in [0, 1]")
        check_device(self.device)
