"""The captions the region encoder is trained against: attribute specs, their words and their embeddings.

A caption spec is an attribute set (category, colour, size, support, name; :data:`.regions.LABEL_FIELDS`):
``name`` is a catalogued object's own name ("the moka pot", read back from the scene object's
expression). :func:`caption_specs` lists every spec true of some training region, :func:`phrase` says a
spec in words, :func:`variant_table` words it the other ways of :mod:`lcom.detect.phrasing`, and
:func:`text_table` embeds captions with the frozen MiniLM (cached next to the data).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .regions import LABEL_FIELDS


def text_table(captions: list[str], cache_file: Path | None = None) -> np.ndarray:
    """MiniLM embeddings of ``captions`` ``[K, 384]``, cached in ``cache_file`` (npz) when given."""
    from .backends import minilm_encode

    cached: dict = {}
    if cache_file is not None and cache_file.is_file():
        z = np.load(cache_file, allow_pickle=False)
        cached = dict(zip(z["texts"].tolist(), z["emb"]))
    missing = [c for c in captions if c not in cached]
    if missing:
        cached.update(zip(missing, minilm_encode(missing)))
        if cache_file is not None:
            keys = sorted(cached)
            np.savez(cache_file, texts=np.array(keys), emb=np.stack([cached[k] for k in keys]))
    return np.stack([cached[c] for c in captions]).astype(np.float32)


def full_label(label) -> tuple:
    """A label or spec with every field of :data:`LABEL_FIELDS` (older 4-field ones have no name)."""
    return tuple(label) + (None,) * (len(LABEL_FIELDS) - len(label))


def phrase(spec: tuple) -> str:
    """Words of an attribute spec: 'the small red mug on the table'; a name replaces the category's noun
    ('the white moka pot')."""
    cat, col, size, sup, name = full_label(spec)
    words = [w for w in (size, col) if w] + [name or cat.replace("_", " ")]
    return "the " + " ".join(words) + (f" on the {sup.replace('_', ' ')}" if sup else "")


def caption_specs(labels: list, categories: dict | None = None) -> list[tuple]:
    """Every attribute subset (category always kept) of every training instance, plus the library's
    (category) and (category, colour) specs when ``categories`` is given. A spec is true for a region
    when each of its non-None attributes equals the region's."""
    from itertools import product

    specs = set()
    for a in {full_label(x) for x in labels if x is not None}:
        cat = a[0]
        for keep in product((0, 1), repeat=len(LABEL_FIELDS) - 1):
            sp = (cat,) + tuple(v if k else None for v, k in zip(a[1:], keep))
            specs.add(sp)
    for name, cat in (categories or {}).items():
        specs.add(full_label((name,)))
        specs.update(full_label((name, c)) for c in cat.colours)
    return sorted(specs, key=lambda s: tuple("" if v is None else v for v in s))


def variant_table(specs: list[tuple], embed) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The varied phrasings of ``specs`` (:func:`lcom.detect.phrasing.variants`, the canonical phrase left
    out): (embeddings [M, D], first row of each spec [K], number of rows of each spec [K])."""
    from lcom.api import variants

    rows, first, count = [], [], []
    for sp in specs:
        v = [t for t in dict.fromkeys(variants(sp)) if t != phrase(sp)]
        first.append(len(rows))
        count.append(len(v))
        rows += v
    return embed(rows) if rows else np.zeros((0, 1), np.float32), np.array(first), np.array(count)
