"""``detector=owl``: OWL-ViT / OWLv2 (Minderer et al. 2022, 2023) open-vocabulary boxes as h_L.

The expression is the text query. OWL scores every one of its predicted boxes b against every query q:

    s(b, q)  = σ(logit(b, q))
    b*(q)    = argmax_b s(b, q),   c = s(b*, q)
    box      = b*(q) if c ≥ threshold, else NULL (with confidence c)

and the box becomes a mask with the core's :func:`lcom.api.box_mask` (its pixels at the depth of the object
that fills the box's centre, so the table behind a mug is not the answer), projected as every mask is. ``detect_many`` sends all
targets' expressions as queries of one pass, so the image is encoded once (:class:`lcom.api.BoxDetector`).

Boxes come out as (cx, cy, w, h) in [0, 1] of the model's input: OWLv2 pads the image to a square at the
bottom and right before resizing it, so both axes scale by max(H, W); OWL-ViT resizes each axis on its own.
"""

from __future__ import annotations

import numpy as np

from lcom.api import BoxDetector

from . import hub
from .settings import OWL_VARIANTS, OwlConfig

_CLASSES = {"owlv2": ("Owlv2ForObjectDetection", "Owlv2Processor"),
            "owlvit": ("OwlViTForObjectDetection", "OwlViTProcessor")}


def pixel_boxes(boxes: np.ndarray, shape: tuple[int, int], variant: str) -> np.ndarray:
    """OWL's normalised (cx, cy, w, h) boxes [P, 4] → pixel (x0, y0, x1, y1) of an H×W image (module docstring)."""
    h, w = shape
    sx, sy = (max(h, w), max(h, w)) if variant == "owlv2" else (w, h)
    b = np.asarray(boxes, dtype=np.float64)
    cx, cy, bw, bh = b[:, 0] * sx, b[:, 1] * sy, b[:, 2] * sx, b[:, 3] * sy
    out = np.stack([cx - bw / 2, cy - bh / 2, cx + bw / 2, cy + bh / 2], axis=1)
    return np.clip(out, 0, [w, h, w, h])


class OwlDetector(BoxDetector):
    """OWL's best box for the expression, cut to its object's depth mode, projected by the core.

    Keyword options: the fields of :class:`~.settings.OwlConfig` (``detector.<key>=value``).
    """

    def __init__(self, **options):
        cfg, self.device = hub.settings(OwlConfig, options)
        model_type, default = OWL_VARIANTS[cfg.variant]
        self.variant, self.name = cfg.variant, cfg.model or default
        other = next(v for v in OWL_VARIANTS if v != cfg.variant)
        self.model, self.processor = hub.load(self.name, *_CLASSES[cfg.variant], model_type,
                                              hint=f"; for a {OWL_VARIANTS[other][0]} model set detector.variant={other}",
                                              device=self.device)
        self.model.to(self.device)
        self.threshold = cfg.threshold
        self.depth_bin, self.depth_near, self.depth_far = cfg.depth_bin, cfg.depth_near, cfg.depth_far
        self.mode_share = cfg.mode_share

    def __repr__(self) -> str:
        return f"OwlDetector(variant={self.variant!r}, model={self.name!r}, threshold={self.threshold})"

    def scores(self, rgb: np.ndarray, expressions: list[str]) -> tuple[np.ndarray, np.ndarray]:
        """(pixel boxes [P, 4] as x0, y0, x1, y1; scores s(b, q) [P, N]) of one pass over the image."""
        import torch

        pixels, ids, mask = hub.inputs(self.processor, rgb, expressions, self.device)
        with torch.inference_mode():
            out = self.model(input_ids=ids, pixel_values=pixels, attention_mask=mask)
        s = torch.sigmoid(out.logits[0].float()).cpu().numpy().reshape(-1, len(expressions))
        return pixel_boxes(out.pred_boxes[0].float().cpu().numpy(), np.shape(rgb)[:2], self.variant), s

    def boxes(self, rgb: np.ndarray, expressions) -> list[tuple[tuple[float, float, float, float] | None, float]]:
        boxes, s = self.scores(rgb, list(expressions))
        out = []
        for j in range(s.shape[1]):
            best = int(np.argmax(s[:, j]))
            c = float(s[best, j])
            out.append((tuple(float(v) for v in boxes[best]) if c >= self.threshold else None, c))
        return out
