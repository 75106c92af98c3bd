"""ViLD-style CLIP-scoring detector (``detector=vild``), after Gu et al. 2022 as used by Nguyen et al.

h_L for an expression L and an RGB-D frame ω (docs/design.md §6):

    regions R = proposals(ω)                      (OpenCV; ``proposals.py``)
    s(r, L)   = e_img(r) · e_txt(L)               (unit embeddings; ``backends.py``)
    r*        = argmax_r s(r, L),   c = s(r*, L)
    mask      = r*.mask  if threshold is None or c ≥ threshold  else ∅ (NULL)

The base class projects the mask to z with the shared h_L projection. ViLD
returns a region almost always (the paper's TNR 0.118): ``threshold: null``
keeps that behaviour; a number makes low-scoring looks NULL. A look with no
proposals at all is NULL with confidence −1 (the lowest possible score), so
every look reports a confidence.

Import this module freely: torch / open_clip / MiniLM load only when a
detector is built.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from lcom.api import MaskDetector, resolve_device

from .proposals import ProposalConfig, Region, propose
from .settings import VildConfig

#: Confidence of a look with no proposals: below every cosine score.
NO_REGION_CONFIDENCE = -1.0


class VildDetector(MaskDetector):
    """Highest-scoring proposal for L, or NULL when its score is below ``threshold``.

    Keyword options: the fields of :class:`~.settings.VildConfig` (``detector.<key>=value``; their types,
    defaults, meanings and checks live there): ``backend`` (``minilm`` | ``open_clip``), ``threshold``
    (None = always return a region), ``proposals`` (:class:`~.proposals.ProposalConfig` keys), ``weights``
    (minilm region encoder), ``model`` / ``pretrained`` / ``templates`` / ``crop_scales`` (open_clip),
    ``device``, ``num_threads`` (torch threads, 0 = torch's default). ``calibration`` is g_L's section;
    the core reads it, the detector ignores it.
    """

    def __init__(self, **options):
        from .backends import DEFAULT_TEMPLATES, make_backend

        options.pop("name", None)
        options.setdefault("calibration", None)
        cfg = VildConfig(**options)
        self.threshold = cfg.threshold
        self.proposal_config = ProposalConfig.from_dict(dataclasses.asdict(cfg.proposals))
        self.backend = make_backend(
            cfg.backend,
            weights=cfg.weights,
            model=cfg.model,
            pretrained=cfg.pretrained,
            templates=tuple(cfg.templates) if cfg.templates else DEFAULT_TEMPLATES,
            crop_scales=tuple(cfg.crop_scales),
            device=resolve_device(cfg.device),
            num_threads=cfg.num_threads,
        )
        self.calibration = cfg.calibration

    def score_regions(self, rgb: np.ndarray, depth: np.ndarray, language: str) -> tuple[list[Region], np.ndarray]:
        """All proposals of the frame and their scores s(r, L) (for statistics and debugging)."""
        regions = propose(rgb, depth, self.proposal_config)
        return regions, self.backend.score(rgb, depth, regions, language)

    def segment(self, rgb: np.ndarray, depth: np.ndarray, language: str) -> tuple[np.ndarray, float]:
        regions, scores = self.score_regions(rgb, depth, language)
        return self._pick(rgb, regions, scores)

    def segment_many(self, rgb: np.ndarray, depth: np.ndarray, expressions: list[str]) -> list[tuple[np.ndarray, float]]:
        """:meth:`segment` of every expression: one set of proposals, each region scored against all N
        expression embeddings in one matrix product (``backend.score_many``, docs/design.md §9)."""
        regions = propose(rgb, depth, self.proposal_config)
        scores = self.backend.score_many(rgb, depth, regions, expressions)
        return [self._pick(rgb, regions, scores[:, j]) for j in range(len(expressions))]

    def _pick(self, rgb: np.ndarray, regions: list[Region], scores: np.ndarray) -> tuple[np.ndarray, float]:
        """r* = argmax_r s(r, L) and its mask, or NULL (module docstring)."""
        empty = np.zeros(rgb.shape[:2], bool)
        if not regions:
            return empty, NO_REGION_CONFIDENCE
        best = int(np.argmax(scores))
        c = float(scores[best])
        if self.threshold is not None and c < self.threshold:
            return empty, c
        return regions[best].mask.copy(), c

    @staticmethod
    def train_from_config(cfg, out_dir: str) -> str:
        """``python -m lcom.train detector=vild``: train the offline region encoder; return the weights path."""
        import os

        from .train import run

        out = str(out_dir)
        if not out.endswith(".pt"):
            out = os.path.join(out, "region_encoder_minilm.pt")
        return run({k: v for k, v in dict(cfg).items() if k != "out"}, out)
