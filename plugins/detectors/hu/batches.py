"""The Hu-style segmenter's training batches: each image scored against several captions.

Every training image is encoded once and scored against several captions (:class:`Batches`; the
training module's docstring, :mod:`.train`, says which): its own expression, other visible objects'
expressions with their masks, captions borrowed from other images (empty masks), attribute swaps, and,
with ``phrasing: varied``, other wordings of the same attributes (:func:`reworded`). Mirrored images
say left for right (:func:`mirror`). The caption embeddings are MiniLM's (:func:`text_embeddings`),
cached next to the run. Batches are seeded and resumable: the order of epoch e is drawn from (seed, e),
a sample's captions from (seed, e, sample).
"""

from __future__ import annotations

import hashlib
import json
import re
from pathlib import Path

import numpy as np

# "left" ↔ "right" when an image is mirrored, so flipping stays truthful.
_MIRROR = {"left": "right", "right": "left", "leftmost": "rightmost", "rightmost": "leftmost"}
_MIRROR_RE = re.compile(r"\b(" + "|".join(_MIRROR) + r")\b")
#: aux class 0 of "category" is background, 1 furniture; objects from 2 on
BACKGROUND, FURNITURE = 0, 1
FURNITURE_ID = 1000  # segmentation ids ≥ this are furniture (the household dataset's convention)


def mirror(expression: str) -> str:
    """The expression of the mirrored image: left ↔ right."""
    return _MIRROR_RE.sub(lambda m: _MIRROR[m.group(1)], expression)


def text_embeddings(texts: list[str], cache: Path | None = None) -> np.ndarray:
    """Unit MiniLM sentence embeddings [N, 384] of ``texts`` (cached in ``cache`` by content hash)."""
    key = hashlib.sha256("\n".join(texts).encode()).hexdigest()[:16]
    if cache is not None and cache.is_file():
        with np.load(cache) as z:
            if str(z["key"]) == key:
                return z["emb"]
    from .text import encode

    emb = encode(texts)
    if cache is not None:
        np.savez(cache, key=key, emb=emb)
    return emb


def reworded(expression: str, k: int, seed: int = 0) -> list[str]:
    """Up to ``k`` other phrasings of a household expression (:func:`lcom.detect.phrasing.variants` of its
    attributes, its viewpoint relation kept), drawn by (``seed``, the text); [] when it names no category."""
    import zlib

    from lcom.api import variants
    from lcom_plugins.shared.vocabulary import SIDE_PHRASES, parse  # the household generator's words

    spec = parse(expression)
    if "category" not in spec:
        return []
    out = [v for v in variants((spec["category"], spec.get("colour"), spec.get("size"), spec.get("support"),
                                spec.get("name")), SIDE_PHRASES.get(spec.get("side"), "")) if v != expression]
    r = np.random.default_rng([seed, zlib.crc32(expression.encode())])
    return [out[i] for i in sorted(r.choice(len(out), size=min(k, len(out)), replace=False))] if out else []


class Batches:
    """In-memory samples → seeded, resumable mini-batches of (images, pairs, aux labels).

    A pair is (image index in the batch, caption embedding, mask); see the
    module docstring for which captions an image gets.
    """

    def __init__(self, data: dict, batch_size: int, seed: int, flip: bool, negatives: bool = True,
                 other_objects: int = 3, cross_negatives: int = 2, min_object_pixels: int = 4,
                 classes: dict | None = None, cache: Path | None = None, swap_captions: int = 0,
                 swap_from_step: int = 0, phrasing: str = "canonical", variants_per_caption: int = 6,
                 variant_share: float = 0.5):
        self.rgb, self.mask, self.seg = data["rgb"], data["mask"], data["segmentation"]
        self.positive = data["positive"].astype(bool)
        self.target_id = data["target_id"].astype(int)
        self.batch_size, self.seed, self.flip = int(batch_size), int(seed), bool(flip)
        self.other_objects, self.min_object_pixels = int(other_objects), int(min_object_pixels)
        self.cross_negatives = int(cross_negatives) if negatives else 0
        self.negatives_allowed = bool(negatives)
        self.swap_captions, self.swap_from_step = int(swap_captions), int(swap_from_step)
        objects = [json.loads(o) for o in data["objects"]]
        if classes is None:
            classes = {
                "category": sorted({o["category"] for ob in objects for o in ob}),
                "colour": sorted({o["colour"] for ob in objects for o in ob}),
                "size": sorted({o["size"] for ob in objects for o in ob}),
            }
        self.classes = classes
        cidx = {k: {v: i for i, v in enumerate(vs)} for k, vs in classes.items()}
        texts: dict[str, int] = {}

        def tid(s: str) -> int:
            return texts.setdefault(s, len(texts))

        self.own = np.array([tid(e) for e in data["expression"]])
        self.others: list[list[tuple[int, int]]] = []  # per sample: (caption id, object id)
        self.visible_cats: list[set] = []
        self.lut: list[dict] = []  # per sample: object id → (category+2, colour, size)
        pool: list[tuple[int, str]] = []
        for i, ob in enumerate(objects):
            tgt = int(self.target_id[i]) if self.positive[i] else -2
            self.others.append([(tid(o["expression"]), int(o["id"])) for o in ob
                                if o["expression"] and int(o["id"]) != tgt and o["pixels"] >= self.min_object_pixels])
            self.visible_cats.append({o["category"] for o in ob})
            self.lut.append({int(o["id"]): (cidx["category"][o["category"]] + 2, cidx["colour"].get(o["colour"], -1),
                                            cidx["size"].get(o["size"], -1)) for o in ob})
            pool += [(tid(o["expression"]), o["category"]) for o in ob if o["expression"]]
        self.pool = pool
        # attribute swaps: "the <colour> <category>" for every colour of a visible object's category
        self.visible = [[(int(o["id"]), o["category"], o["colour"], int(o["pixels"])) for o in ob] for ob in objects]
        self.swap_text = {(c, k): tid(f"the {c} {k.replace('_', ' ')}")
                          for c in classes["colour"] for k in classes["category"]}
        # varied phrasing: each object's expression may be said another way (lcom.detect.phrasing)
        self.variant_share = float(variant_share)
        self.alternatives: dict[int, np.ndarray] = {}
        if phrasing == "varied":
            said = list(texts)
            for t in sorted(set(self.own.tolist()) | {t for o in self.others for t, _ in o}):
                alts = reworded(said[t], int(variants_per_caption), self.seed)
                if alts:
                    self.alternatives[t] = np.array([tid(a) for a in alts])
        names = list(texts)
        self.mirrored = np.array([tid(mirror(s)) for s in names]) if flip else np.arange(len(names))
        self.texts = list(texts)
        self.emb = text_embeddings(self.texts, cache)

    def __len__(self) -> int:
        return len(self.rgb)

    def steps_per_epoch(self) -> int:
        return max(1, len(self) // self.batch_size)

    def aux_labels(self, i: int, seg: np.ndarray) -> dict:
        """Stride-4 label maps of sample ``i`` (seg already subsampled): category / colour / size, −1 ignored."""
        cat = np.full(seg.shape, BACKGROUND, np.int64)
        col = np.full(seg.shape, -1, np.int64)
        size = np.full(seg.shape, -1, np.int64)
        cat[seg >= FURNITURE_ID] = FURNITURE
        for oid, (c, co, sz) in self.lut[i].items():
            m = seg == oid
            cat[m], col[m], size[m] = c, co, sz
        return {"category": cat, "colour": col, "size": size}

    def _swap(self, i: int, r: np.random.Generator, seg: np.ndarray):
        """A caption naming a visible object's category with another colour, and its mask.

        The mask is the visible object of that colour and category if there is
        exactly one (a positive), empty if there is none (a hard negative: the
        same category in view, the wrong colour); None when ambiguous (two
        matches, or a match too small to supervise).
        """
        vis = [v for v in self.visible[i] if v[3] >= self.min_object_pixels]
        if not vis:
            return None
        _, cat, col, _ = vis[int(r.integers(len(vis)))]
        colours = [c for c in self.classes["colour"] if c != col]
        if not colours:
            return None
        new = colours[int(r.integers(len(colours)))]
        matches = [v for v in self.visible[i] if v[1] == cat and v[2] == new]
        if len(matches) > 1 or (matches and matches[0][3] < self.min_object_pixels):
            return None
        if not matches and not self.negatives_allowed:  # the ablation sees no negatives
            return None
        mask = (seg == matches[0][0]) if matches else np.zeros(seg.shape, bool)
        return self.swap_text[(new, cat)], mask

    def _reword(self, t: int, r: np.random.Generator) -> int:
        """Caption ``t`` or, with probability ``variant_share``, one of its other phrasings."""
        alts = self.alternatives.get(t)
        if alts is None or r.random() >= self.variant_share:
            return t
        return int(alts[int(r.integers(len(alts)))])

    def batch(self, epoch: int, step: int):
        import torch

        from .model import images_to_tensor

        rng = np.random.default_rng([self.seed, epoch])
        order = rng.permutation(len(self))
        flips = rng.random(len(self)) < 0.5
        idx = np.sort(order[step * self.batch_size: (step + 1) * self.batch_size])
        rgb = self.rgb[idx].copy()
        seg = self.seg[idx].copy()
        mask = self.mask[idx].copy()
        pair_img, pair_txt, pair_mask = [], [], []
        aux = {k: [] for k in ("category", "colour", "size")}
        for j, i in enumerate(idx):
            r = np.random.default_rng([self.seed, epoch, int(i)])
            flip = self.flip and flips[i]
            if flip:
                rgb[j], seg[j], mask[j] = rgb[j][:, ::-1], seg[j][:, ::-1], mask[j][:, ::-1]
            caps = [(int(self.own[i]), mask[j])]
            others = self.others[i]
            for k in r.permutation(len(others))[: self.other_objects]:
                t, oid = others[k]
                caps.append((t, seg[j] == oid))
            n_neg = 0
            for _ in range(8 * self.cross_negatives):
                if n_neg >= self.cross_negatives:
                    break
                t, cat = self.pool[int(r.integers(len(self.pool)))]
                if cat not in self.visible_cats[i]:
                    caps.append((t, np.zeros_like(mask[j])))
                    n_neg += 1
            for _ in range(self.swap_captions if epoch * self.steps_per_epoch() + step >= self.swap_from_step else 0):
                swap = self._swap(i, r, seg[j])
                if swap is not None:
                    caps.append(swap)
            if self.alternatives:  # its own RNG: a canonical run's captions stay those it always drew
                rv = np.random.default_rng([self.seed, epoch, int(i), 1])
                caps = [(self._reword(t, rv), m) for t, m in caps]
            for t, m in caps:
                pair_img.append(j)
                pair_txt.append(self.mirrored[t] if flip else t)
                pair_mask.append(m)
            for k, v in self.aux_labels(i, seg[j][2::4, 2::4]).items():
                aux[k].append(v)
        return (images_to_tensor(np.ascontiguousarray(rgb)), torch.tensor(pair_img),
                torch.from_numpy(self.emb[np.array(pair_txt)]), torch.from_numpy(np.stack(pair_mask)),
                {k: torch.from_numpy(np.stack(v)) for k, v in aux.items()})
