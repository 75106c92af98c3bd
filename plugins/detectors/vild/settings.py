"""``detector=vild``'s options: one dataclass holds each option's type, default, meaning and check.

It is the detector's structured config: the plugin registers it (Hydra then
rejects a wrong type at compose time, naming the key), and
:class:`~lcom_plugins.detectors.vild.detector.VildDetector` builds one from its
keyword arguments, so the value checks of ``__post_init__`` run for every
way of building a detector. ``proposals`` is typed by :class:`ProposalOptions`,
whose defaults are :class:`~.proposals.ProposalConfig`'s (defined there
once). ``calibration`` — g_L's values and the evidence densities fitted to
the shipped weights by ``python -m lcom.stats`` — is data, not an option: it
stays in ``config.yaml`` beside this file and is typed loosely here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lcom.api import PHRASINGS, yaml_default

from ...checks import choice, integer, number, number_list, optional_integer
from .proposals import ProposalConfig

BACKENDS = ("minilm", "open_clip")
_PROPOSALS = ProposalConfig()


def _default(value):
    return field(default_factory=lambda: list(value))


@dataclass
class ProposalOptions:
    """``detector.proposals.<key>``: the region-proposal knobs of :class:`~.proposals.ProposalConfig`."""

    color_edges: list[float] = _default(_PROPOSALS.color_edges)  # Lab gradient threshold per level
    depth_edges: list[float] = _default(_PROPOSALS.depth_edges)  # relative depth gradient threshold per level
    min_area: int = _PROPOSALS.min_area  # pixels
    max_area: float = _PROPOSALS.max_area  # fraction of the image (walls and floor are not objects)
    nms_iou: float = _PROPOSALS.nms_iou  # two proposals overlapping more than this are one
    max_proposals: int = _PROPOSALS.max_proposals

    def __post_init__(self) -> None:
        self.color_edges = number_list("detector.proposals.color_edges", self.color_edges, lo=0.0,
                                       what="thresholds >= 0")
        self.depth_edges = number_list("detector.proposals.depth_edges", self.depth_edges, lo=0.0,
                                       what="thresholds >= 0")
        if len(self.color_edges) != len(self.depth_edges) or not self.color_edges:
            raise ValueError("detector.proposals.color_edges and depth_edges need one threshold per level "
                             f"(the same length, at least 1), got {self.color_edges} and {self.depth_edges}")
        integer("detector.proposals.min_area", self.min_area, 1, " (pixels)")
        number("detector.proposals.max_area", self.max_area, 0.0, 1.0, "a fraction of the image in (0, 1]")
        if self.max_area == 0:
            raise ValueError("detector.proposals.max_area must be a fraction of the image in (0, 1], got 0")
        number("detector.proposals.nms_iou", self.nms_iou, 0.0, 1.0, "an IoU in [0, 1]")
        integer("detector.proposals.max_proposals", self.max_proposals, 1)


@dataclass
class VildConfig:
    """Every option of ``detector=vild`` (``detector.<key>=value``)."""

    name: str = "vild"
    backend: str = "minilm"  # minilm (offline default: frozen MiniLM text + trained region encoder) | open_clip
    threshold: float | None = None  # null → always return the best region (the paper's ViLD); a score → NULL below
    weights: str | None = None  # minilm: null → shipped weights/region_encoder_minilm.pt; a shipped name, or a path
    model: str = "ViT-B-32"  # open_clip: model name, or a model-config .json
    pretrained: str | None = None  # open_clip: local checkpoint path, a pretrained tag (needs network), null = random
    templates: list[str] | None = None  # open_clip: prompt templates with {} (null → ViLD-style ensemble)
    crop_scales: list[float] = field(default_factory=lambda: [1.0, 1.5])  # open_clip: crops per region, averaged
    device: str = "cpu"  # cpu | cuda | auto (cuda when torch sees one)
    num_threads: int = 1  # torch threads (1: fastest on a shared 2-core box, measured; 0 → torch default)
    proposals: ProposalOptions = field(default_factory=ProposalOptions)  # proposals.py ProposalConfig
    calibration: Any = yaml_default(Path(__file__).resolve().parent / "config.yaml")

    def __post_init__(self) -> None:
        if self.backend not in BACKENDS:
            raise ValueError(f"unknown ViLD embedding backend detector.backend={self.backend!r}; "
                             "choose minilm (offline default) or open_clip")
        self.threshold = threshold_option(self.threshold)
        if self.templates is not None and (isinstance(self.templates, str) or not all(
                isinstance(t, str) and "{}" in t for t in self.templates)):
            raise ValueError(f"detector.templates must be a list of prompt templates with {{}} (e.g. ['a photo of "
                             f"{{}}.']) or null, got {self.templates!r}")
        self.crop_scales = number_list("detector.crop_scales", self.crop_scales, lo=1e-9,
                                       what="crop scales > 0")
        if not self.crop_scales:
            raise ValueError("detector.crop_scales needs at least one crop scale, e.g. [1.0, 1.5]")
        integer("detector.num_threads", self.num_threads, 0, " (0: torch's default)")
        if self.proposals is None:
            self.proposals = ProposalOptions()
        elif not isinstance(self.proposals, ProposalOptions):
            p = dict(self.proposals)
            unknown = set(p) - set(ProposalOptions.__dataclass_fields__)
            if unknown:
                raise ValueError(f"unknown detector.proposals keys {sorted(unknown)}; known: "
                                 f"{', '.join(ProposalOptions.__dataclass_fields__)}")
            self.proposals = ProposalOptions(**p)


def threshold_option(value: Any) -> float | None:
    """``detector.threshold`` as a float, or None (always return the best region): null, -inf, "none"."""
    if value is None or (isinstance(value, str) and value.strip().lower() in ("none", "null", "-inf", "")):
        return None
    try:
        t = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"detector.threshold must be a number or null (always return the best region), "
                         f"got {value!r}") from None
    if math.isnan(t):
        raise ValueError("detector.threshold must be a number or null (always return the best region), got nan")
    return None if t == -math.inf else t


@dataclass
class VildTrainConfig:
    """Every option of ``python -m lcom.train detector=vild`` (``train.<key>=value``; the offline region encoder,
    plugins/detectors/vild/train.py)."""

    data: str = "data/household"  # dataset folder (train-* shards with segmentation + objects)
    synthetic: int = 0  # > 0: train on N synthetic frames instead of data
    out: str | None = None  # null → <Hydra run dir>/region_encoder_minilm.pt; a .pt path here
    limit: int | None = None  # at most this many training frames
    epochs: int = 8
    batch: int = 256
    lr: float = 0.003
    width: int = 32  # CNN width (channels of the first block)
    crop: int = 32  # crop side in pixels
    max_bg: int = 6  # background proposals per frame
    threads: int = 2
    seed: int = 0
    max_minutes: float = 0  # > 0: stop training after this many minutes
    extra_text: list[str] = field(default_factory=list)  # expressions whose embeddings are cached in the weights
    phrasing: str = "canonical"  # canonical | varied: also lcom.detect.phrasing's wordings of each caption
    variant_share: float = 0.5  # with varied: the chance that a caption is a varied wording at a step
    init: str | None = None  # start from these region-encoder weights (fine-tune)
    resume: bool = True  # continue from <out>.ckpt when it exists (written with the same options)
    cache: bool = True  # read / write the extracted regions next to the data (vild_regions-*.npz)
    checkpoint_minutes: float = 5.0  # write <out>.ckpt this often, and after every epoch

    def __post_init__(self) -> None:
        choice("train.phrasing", self.phrasing, PHRASINGS)
        number("train.variant_share", self.variant_share, 0.0, 1.0, what="a share in [0, 1]")
        number("train.checkpoint_minutes", self.checkpoint_minutes, 0.0, what="a finite number >= 0")
        for key, lo in (("synthetic", 0), ("epochs", 1), ("batch", 1), ("width", 1), ("crop", 4), ("max_bg", 0),
                        ("threads", 0), ("seed", 0)):
            integer(f"train.{key}", getattr(self, key), lo)
        optional_integer("train.limit", self.limit, 1)
        if not (isinstance(self.lr, (int, float)) and not isinstance(self.lr, bool) and self.lr > 0):
            raise ValueError(f"train.lr must be a learning rate > 0, got {self.lr!r}")
        number("train.max_minutes", self.max_minutes, 0.0, what="a finite number >= 0")
