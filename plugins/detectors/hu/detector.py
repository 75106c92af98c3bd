"""``detector=hu``: the Hu-style segmenter as an lcom detector (h_L).

segment(rgb, language) → per-pixel raw scores s (logits) → mask = {s > threshold},
kept to one connected component (so that the centroid the core projects is
one object's, not the midpoint of two blobs) and dropped if it
has fewer than ``min_pixels`` pixels or its mean raw score is below
``min_confidence``. The confidence (``confidence: head``, default when the
checkpoint has one) is the trained head of ``confidence.py``: P(hit) for a
mask, P(target in view) for a NULL. ``confidence: raw`` is the paper's: the
mean raw score over the mask; for an empty mask, the maximum raw score over
the image (docs/design.md §6), so a near miss reads differently from a clear null.
With the head, a mask whose P(hit) is below ``min_hit_probability`` (tuned on
validation scenes for the target TNR) is NULL.
"""

from __future__ import annotations

import logging
import math
import os

import numpy as np

from lcom.api import FrameError, MaskDetector, keep_component

from .settings import HuConfig

log = logging.getLogger(__name__)


class HuDetector(MaskDetector):
    """Referring-expression segmentation (Hu et al. 2016, scaled down) + the core's projection.

    Keyword options: the fields of :class:`~.settings.HuConfig` (``detector.<key>=value``; their types,
    defaults, meanings and checks live there). ``checkpoint``: a path, a shipped name (``hu_negatives``,
    ``hu_no_negatives``) or None for the shipped default. ``threshold`` (raw-score mask threshold, 0 =
    probability ½), ``min_pixels``, ``min_confidence`` (a lower mean raw score is NULL) and
    ``min_hit_probability`` (with the head, a lower P(hit) is NULL): None → the checkpoint's tuned values
    (``meta``; else 0, 2, none, none). ``component``: the connected component of the mask to keep, ``total``
    (the highest total score), ``peak`` (the one holding the image's highest score) or ``all``.
    ``confidence``: ``head`` (the checkpoint's trained confidence head, ``raw`` if it has none) or ``raw``
    (mean raw score over the mask). ``num_threads``: torch CPU threads (None leaves torch's setting);
    ``device``: torch device for inference.
    """

    def __init__(self, **options):
        import torch

        from . import checkpoint as ckpt_mod

        options.pop("name", None)
        options.setdefault("calibration", None)  # g_L's section: the core reads it, the detector does not
        cfg = HuConfig(**options)
        threshold, min_pixels, min_confidence = cfg.threshold, cfg.min_pixels, cfg.min_confidence
        component, confidence, min_hit_probability = cfg.component, cfg.confidence, cfg.min_hit_probability
        if cfg.num_threads:
            torch.set_num_threads(int(cfg.num_threads))
        device = cfg.device
        self.path = ckpt_mod.resolve(cfg.checkpoint)
        self.model, self.image_size, self.meta = ckpt_mod.load(self.path)
        self.device = torch.device(device)
        self.model.to(self.device)
        if threshold is None:
            threshold = self.meta.get("threshold", 0.0)
        self.threshold = float(threshold)
        if min_pixels is None:
            min_pixels = self.meta.get("min_pixels", 2)
        self.min_pixels = max(1, int(min_pixels))
        if min_confidence is None:
            min_confidence = self.meta.get("min_confidence", -math.inf)
        self.min_confidence = float(min_confidence)
        self.component = component
        self.confidence_head = None
        if confidence == "head" and self.meta.get("confidence_head"):
            from .head import ConfidenceHead

            self.confidence_head = ConfidenceHead.from_dict(self.meta["confidence_head"])
            if self.confidence_head.verify and not len(self.model.aux):
                raise ckpt_mod.CheckpointError(
                    f"{self.path}'s confidence head verifies masks with auxiliary heads the network lacks; "
                    "refit it (python -m lcom_plugins.detectors.hu.confidence ... --write --verify no)")
        if min_hit_probability is None:
            min_hit_probability = self.meta.get("min_hit_probability", 0.0) if self.confidence_head else 0.0
        self.min_hit_probability = float(min_hit_probability)
        self._text: dict[str, np.ndarray] = {}
        self._named: dict[str, dict] = {}

    def __repr__(self) -> str:
        return f"HuDetector(checkpoint={os.fspath(self.path)!r}, threshold={self.threshold})"

    # ---------------------------------------------------------------- scoring
    def _check_rgb(self, rgb: np.ndarray) -> np.ndarray:
        rgb = np.asarray(rgb)
        if rgb.ndim != 3 or rgb.shape[2] != 3:
            raise FrameError(f"rgb must be an HxWx3 image, got shape {rgb.shape}")
        if rgb.dtype != np.uint8:
            raise FrameError(f"rgb must be uint8 (0..255), got {rgb.dtype}; convert with (img*255).astype(np.uint8)")
        h, w = rgb.shape[:2]
        th, tw = self.image_size
        if (h, w) != (th, tw) and abs(w / h - tw / th) > 0.02:
            raise FrameError(
                f"the Hu checkpoint was trained on {tw}x{th} images; a {w}x{h} image has a different aspect "
                "ratio (resize or crop it to the training camera's, or train on your camera's images)"
            )
        return rgb

    def text_embedding(self, language: str) -> np.ndarray:
        """The expression's MiniLM sentence embedding [1, 384] (cached: a search repeats one expression)."""
        if not isinstance(language, str) or not language.strip():
            raise ValueError("the language expression is empty; say what to find, e.g. 'the red mug'")
        e = self._text.get(language)
        if e is None:
            from .text import encode

            e = self._text[language] = encode([language])
        return e

    def scores(self, rgb: np.ndarray, language: str) -> np.ndarray:
        """Raw per-pixel scores (float32 H×W, logits) of ``language`` in ``rgb``."""
        return self.score_maps(rgb, language)[0]

    def score_maps(self, rgb: np.ndarray, language: str, aux: bool = False):
        """(raw scores H×W, the auxiliary heads' softmax maps {attribute: [C, h, w]} or None).

        The auxiliary maps (stride 4 of the network's input, which is the training image size) come
        from the same pixel features; ``aux=True`` asks for them (a confidence head that verifies masks).
        """
        s, e = self._forward(rgb, language)
        return s, (self.aux_maps(e) if aux else None)

    def _forward(self, rgb: np.ndarray, language: str):
        """(raw scores H×W as numpy, the pixel features e as a tensor): one pass of the network."""
        rgb = self._check_rgb(rgb)
        self.text_embedding(language)  # an empty expression is refused before the image is encoded
        e, a = self._encode(rgb)
        return self._head_scores(a, rgb.shape[:2], language), e

    def _encode(self, rgb: np.ndarray):
        """(pixel features e, the head's text-independent first layer W₁ê) of a checked image: the
        encoder's pass, which every expression scored in this image shares."""
        import torch

        from .model import images_to_tensor

        th, tw = self.image_size
        img = rgb
        if rgb.shape[:2] != (th, tw):  # same aspect ratio: run at the training scale
            import cv2

            img = cv2.resize(rgb, (tw, th), interpolation=cv2.INTER_AREA)
        with torch.inference_mode():
            e = self.model.features(images_to_tensor(img[None]).to(self.device))
            return e, self.model.pre_head(e)

    def _head_scores(self, a, size, language: str) -> np.ndarray:
        """Raw scores H×W (``size``) of ``language`` from W₁ê: the FiLM head, upsampled to the image."""
        import torch
        import torch.nn.functional as F

        from .model import upsample

        text = torch.from_numpy(self.text_embedding(language)).to(self.device)
        h, w = size
        th, tw = self.image_size
        with torch.inference_mode():
            s = upsample(self.model.head(a, text), (th, tw))  # = self.model(image, text)
            if (h, w) != (th, tw):
                s = F.interpolate(s[:, None], size=(h, w), mode="bilinear", align_corners=False)[:, 0]
        return s[0].float().cpu().numpy()

    def aux_maps(self, e) -> dict:
        """The auxiliary heads' per-cell class probabilities {attribute: [C, h, w]} from pixel features ``e``."""
        import torch

        if not len(self.model.aux):
            raise ValueError(f"{self.path} has no auxiliary heads to verify masks with; "
                             "use detector.confidence=raw or refit its confidence head")
        with torch.inference_mode():
            return {k: torch.softmax(head(e), 1)[0].float().cpu().numpy() for k, head in self.model.aux.items()}

    def named_classes(self, language: str) -> dict:
        """The classes of the auxiliary heads that ``language`` names (``head.named_classes``), cached."""
        n = self._named.get(language)
        if n is None:
            from .head import named_classes

            n = self._named[language] = named_classes(language, self.meta.get("classes") or {})
        return n

    def mask_from_scores(self, s: np.ndarray) -> tuple[np.ndarray, float]:
        """(mask, raw confidence) from raw scores: threshold, strongest component, min size, min mean score."""
        mask = keep_component(s > self.threshold, s, self.component)
        if mask.sum() < self.min_pixels:
            mask = np.zeros_like(mask)
        if mask.any():
            confidence = float(s[mask].mean())
            if confidence >= self.min_confidence:
                return mask, confidence
            mask = np.zeros_like(mask)
        return mask, float(s.max())

    def segment(self, rgb: np.ndarray, depth: np.ndarray, language: str) -> tuple[np.ndarray, float]:
        """Mask of ``language``'s object in ``rgb`` and the confidence (module docstring)."""
        s, e = self._forward(rgb, language)
        return self._segment_scores(s, e, depth, language, {})

    def segment_many(self, rgb: np.ndarray, depth: np.ndarray, expressions: list[str]) -> list[tuple[np.ndarray, float]]:
        """:meth:`segment` of every expression: the image encoded once (e and W₁ê), the FiLM head run
        once per expression on it (docs/design.md §9); each result equals :meth:`segment`'s."""
        rgb = self._check_rgb(rgb)
        for language in expressions:
            self.text_embedding(language)
        e, a = self._encode(rgb)
        shared: dict = {}  # the auxiliary maps of e, computed once if a mask needs them
        return [self._segment_scores(self._head_scores(a, rgb.shape[:2], x), e, depth, x, shared)
                for x in expressions]

    def _segment_scores(self, s: np.ndarray, e, depth, language: str, shared: dict) -> tuple[np.ndarray, float]:
        """(mask, confidence) of ``language`` from its raw scores ``s`` and the image's features ``e``."""
        head = self.confidence_head
        if depth is not None and np.asarray(depth).shape != s.shape:
            raise FrameError(f"depth shape {np.asarray(depth).shape} does not match rgb {s.shape}")
        mask, raw = self.mask_from_scores(s)
        if head is None:
            return mask, raw
        aux = None
        if head.verify and mask.any():  # only a mask is verified
            if "aux" not in shared:
                shared["aux"] = self.aux_maps(e)
            aux = shared["aux"]
        c = self.confidence(s, mask, depth, aux, language)
        if mask.any() and c < self.min_hit_probability:  # an unlikely hit: NULL, with a NULL's confidence
            mask = np.zeros_like(mask)
            c = self.confidence(s, mask, depth, aux, language)
        return mask, c

    def confidence(self, s, mask, depth, aux, language: str) -> float:
        """The trained head's c for (scores, mask): P(hit) of a mask, P(target in view) of a NULL."""
        named = self.named_classes(language) if self.confidence_head.verify else None
        return self.confidence_head(s, mask, depth, aux, named, language)

    # ---------------------------------------------------------------- training
    @staticmethod
    def train_from_config(cfg, out_dir: str) -> str:
        """``python -m lcom.train detector=hu``: train and return the checkpoint path."""
        from .train import train

        return train(cfg, out_dir)
