"""The Hu segmenter's text side: the frozen MiniLM sentence embedding of an expression (lcom.detect.text)."""

from __future__ import annotations

from typing import Sequence

import numpy as np


def encode(texts: Sequence[str]) -> np.ndarray:
    """Unit sentence embeddings [N, 384] float32."""
    from lcom.api import minilm_encode

    return np.ascontiguousarray(minilm_encode(list(texts)), dtype=np.float32)
