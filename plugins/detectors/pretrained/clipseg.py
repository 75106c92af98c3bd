"""``detector=clipseg``: CLIPSeg (Lüddecke & Ecker 2022) as a Hu-style referring-expression segmenter (h_L).

CLIPSeg takes an image and a sentence and returns per-pixel logits at its input size (352×352 for
``CIDAS/clipseg-rd64-refined``). As for ``detector=hu`` (docs/design.md §6):

    p(u, v)  = σ(logit), resized bilinearly to the image's H×W
    mask     = one connected component of {p > threshold}            (lcom.api.keep_component)
               NULL if it has fewer than ``min_pixels`` pixels
    c        = mean p over the mask; for NULL, max p over the image (a near miss reads differently)

and the mask goes through the core's projection (mask + depth → cell), as hu's does. ``detect_many``
encodes the image once and runs CLIPSeg's light decoder once per expression, batched.
"""

from __future__ import annotations

import numpy as np

from lcom.api import FrameError, MaskDetector, keep_component

from . import hub
from .settings import ClipSegConfig


class ClipSegDetector(MaskDetector):
    """CLIPSeg's mask of the expression, thresholded, projected by the core (module docstring).

    Keyword options: the fields of :class:`~.settings.ClipSegConfig` (``detector.<key>=value``).
    """

    def __init__(self, **options):
        cfg, self.device = hub.settings(ClipSegConfig, options)
        self.model, self.processor = hub.load(cfg.model, "CLIPSegForImageSegmentation", "CLIPSegProcessor",
                                              "clipseg", device=self.device)
        self.model.to(self.device)
        self.name = cfg.model
        self.threshold, self.min_pixels, self.component = cfg.threshold, cfg.min_pixels, cfg.component

    def __repr__(self) -> str:
        return f"ClipSegDetector(model={self.name!r}, threshold={self.threshold})"

    def probabilities(self, rgb: np.ndarray, expressions: list[str]) -> np.ndarray:
        """σ(logits) [N, H, W] of each expression in ``rgb``, at the image's size: one image encoding."""
        import torch
        import torch.nn.functional as F

        pixels, ids, mask = hub.inputs(self.processor, rgb, expressions, self.device)
        with torch.inference_mode():
            p = torch.sigmoid(self._logits(pixels, ids, mask).float())[:, None]
            p = F.interpolate(p, size=np.shape(rgb)[:2], mode="bilinear", align_corners=False)[:, 0]
        return p.cpu().numpy()

    def _logits(self, pixels, input_ids, attention_mask):
        """CLIPSeg's forward with the vision transformer run once for all N expressions: its activations at
        ``extract_layers`` are shared by the N decoder passes (the same numbers as N full forwards)."""
        m = self.model
        n = input_ids.shape[0]
        vision = m.clip.vision_model(pixel_values=pixels, output_hidden_states=True)
        activations = [vision.hidden_states[i + 1].expand(n, -1, -1) for i in m.extract_layers]
        conditional = m.get_conditional_embeddings(batch_size=n, input_ids=input_ids, attention_mask=attention_mask)
        logits = m.decoder(activations, conditional).logits
        return logits.reshape(n, *logits.shape[-2:])

    def segment(self, rgb: np.ndarray, depth: np.ndarray, language: str) -> tuple[np.ndarray, float]:
        return self.segment_many(rgb, depth, [language])[0]

    def segment_many(self, rgb: np.ndarray, depth: np.ndarray, expressions: list[str]) -> list[tuple[np.ndarray, float]]:
        probs = self.probabilities(rgb, list(expressions))
        if depth is not None and np.asarray(depth).shape != probs.shape[1:]:
            raise FrameError(f"depth shape {np.asarray(depth).shape} does not match rgb {probs.shape[1:]}")
        return [self.mask_from_probabilities(p) for p in probs]

    def mask_from_probabilities(self, p: np.ndarray) -> tuple[np.ndarray, float]:
        """(mask, confidence) from per-pixel probabilities (module docstring)."""
        mask = keep_component(p > self.threshold, p, self.component)
        if mask.sum() < self.min_pixels:
            return np.zeros_like(mask), float(p.max())
        return mask, float(p[mask].mean())
