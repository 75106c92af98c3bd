"""Training of the Hu-style segmenter: ``python -m lcom.train detector=hu``.

Every training image is encoded once and scored against several captions
(``Batches``): its own expression (the target's, or a negative's), the
unique expression of every other visible object (≥ ``min_object_pixels``
pixels; the dataset stores one per object and pose) with that object's
mask, ``cross_negatives`` captions borrowed from other images whose
category no visible object has (mask: empty), and ``swap_captions``
attribute swaps: "the <colour> <category>" for a visible object's category
in another colour — mostly hard negatives (the right category in view, the
wrong colour: empty mask), sometimes another visible object (its mask),
from global step ``swap_from_step`` on (a curriculum: categories first). A 9.5k-image dataset so
gives ~50k (image, caption) pairs an epoch for the price of 9.5k encodings. With ``phrasing:
varied`` an object's expression is, with probability ``variant_share``, said in one of
``variants_per_caption`` other phrasings of the same attributes (:func:`reworded`,
lcom.detect.phrasing); the pair's mask stays the same.

Loss per (image, caption) pair, averaged over pairs:

    L_pair = pixel + image_loss_weight · [ BCE(top-k of s outside the target, 0)   hard negatives
                                   + BCE(top-k/2 of s inside the target, 1) ] (if the target is visible)
    pixel  = mean_{p ∉ target} BCE(s_p, 0) + fg_weight · mean_{p ∈ target} BCE(s_p, 1)   ("balanced")

plus ``aux_weight`` × the auxiliary dense heads' cross-entropy (the category
of every pixel — background, furniture or an object category — and, on
object pixels, its colour and size). Hu et al.'s pixelwise logistic loss is
the pixel term; the two top-k terms decide what matters for h_L: the
strongest pixels away from the target (outside a ``margin_px`` band) must
stay below 0 — on a negative that is every pixel, the empty-mask NULL — and
the strongest target pixels must rise above 0. ``negatives: false`` drops
the negative samples and the borrowed captions — the paper's ablation.

Seeded and resumable: the sample order of epoch e is a permutation drawn from
(seed, e), the captions of a sample from (seed, e, sample); the checkpoint
``last.pt`` stores model, optimizer and position, and a run restarted in the
same folder continues where it stopped. With ``max_minutes`` > 0 the
learning-rate schedule also follows wall time (so that a time-capped run
ends annealed); that run is then reproducible only up to the machine's
speed — set ``max_minutes: 0`` for bit-exact reruns.

``device`` (``train.device``, default ``auto``): the GPU when torch sees one, else the CPU. Batches are
built on the CPU and moved; checkpoints hold CPU tensors, so a run started on a GPU resumes on a CPU and the
other way round. On the CPU the weights are bit for bit those of a run before the option existed (tested),
so the MODEL_CARD's CPU commands reproduce the shipped files; a GPU trains the same model faster but not bit
for bit (its kernels sum in another order).
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
import os
import re
import shutil
import sys
import time
from pathlib import Path

import numpy as np

log = logging.getLogger(__name__)

# "left" ↔ "right" when an image is mirrored, so flipping stays truthful.
_MIRROR = {"left": "right", "right": "left", "leftmost": "rightmost", "rightmost": "leftmost"}
_MIRROR_RE = re.compile(r"\b(" + "|".join(_MIRROR) + r")\b")
#: aux class 0 of "category" is background, 1 furniture; objects from 2 on
BACKGROUND, FURNITURE = 0, 1
FURNITURE_ID = 1000  # segmentation ids ≥ this are furniture (the household dataset's convention)


def _sha256(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _get(cfg, key, default=None):
    try:
        v = cfg.get(key, default)
    except AttributeError:
        v = getattr(cfg, key, default)
    return default if v is None else v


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


def loss_fn(scores, mask, positive, fg_weight: float, image_weight: float, topk: int, margin_px: int = 4,
            pixel_loss: str = "balanced"):
    """The loss of the module docstring; returns (total, dict of parts).

    ``scores`` [B, H, W] raw scores, ``mask`` [B, H, W] bool, ``positive`` [B] bool.
    """
    import torch
    import torch.nn.functional as F

    m = mask.float()
    if pixel_loss == "balanced":
        bce = F.binary_cross_entropy_with_logits(scores, m, reduction="none").flatten(1)
        mf = m.flatten(1)
        n_fg = mf.sum(1)
        bg = (bce * (1 - mf)).sum(1) / (1 - mf).sum(1).clamp(min=1)
        fg = (bce * mf).sum(1) / n_fg.clamp(min=1)
        pixel = bg + fg_weight * fg * (n_fg > 0).float()
    elif pixel_loss == "weighted":
        pw = torch.tensor(float(fg_weight), device=scores.device)
        pixel = F.binary_cross_entropy_with_logits(scores, m, pos_weight=pw, reduction="none").flatten(1).mean(1)
    else:
        raise ValueError(f"pixel_loss must be 'balanced' or 'weighted', got {pixel_loss!r}")
    # pixels farther than margin_px from the target: the bilinear upsampling of a
    # stride-4 map cannot be sharper than that, so the band is not punished
    near = F.max_pool2d(m[:, None], 2 * margin_px + 1, stride=1, padding=margin_px)[:, 0] > 0
    neg_inf = torch.finfo(scores.dtype).min
    flat = scores.flatten(1)
    k_out = min(topk, flat.shape[1])
    outside = flat.masked_fill(near.flatten(1), neg_inf).topk(k_out, dim=1).values.mean(1)
    image = F.binary_cross_entropy_with_logits(outside, torch.zeros_like(outside), reduction="none")
    has = m.flatten(1).sum(1) > 0
    if bool(has.any()):
        k_in = max(1, min(topk // 2, int(m.flatten(1).sum(1)[has].min())))
        inside = flat[has].masked_fill(~mask.flatten(1)[has], neg_inf).topk(k_in, dim=1).values.mean(1)
        image = image.clone()
        image[has] = image[has] + F.binary_cross_entropy_with_logits(inside, torch.ones_like(inside), reduction="none")
    total = (pixel + image_weight * image).mean()
    return total, {"pixel": float(pixel.detach().mean()), "image": float(image.detach().mean())}




def aux_loss(model, e, aux: dict):
    """Cross-entropy of the auxiliary dense heads (−1 labels ignored); category also on object pixels alone."""
    import torch.nn.functional as F

    total, parts = 0.0, {}
    for k, head in model.aux.items():
        y = aux[k]
        if not bool((y >= 0).any()):
            continue
        logits = head(e)[..., : y.shape[-2], : y.shape[-1]]
        ce = F.cross_entropy(logits, y, ignore_index=-1)
        if k == "category":  # objects are ~2 % of the pixels: weigh them as much as the rest
            obj = y >= 2
            if bool(obj.any()):
                ce = ce + F.cross_entropy(logits, y.masked_fill(~obj, -1), ignore_index=-1)
        total = total + ce
        parts[k] = float(ce.detach())
    return total, parts


def evaluate(model, data: dict, emb: np.ndarray, batch_size: int = 16, min_pixels: int = 2) -> dict:
    """Validation: mean mask IoU on positives; image-level TPR (mask overlaps the target) and TNR (mask empty)."""
    import torch

    from .model import images_to_tensor

    model.eval()
    device = next(model.parameters()).device
    ious, hits, nulls = [], [], []
    pos = data["positive"].astype(bool)
    with torch.inference_mode():
        for a in range(0, len(pos), batch_size):
            sl = slice(a, a + batch_size)
            s = model(images_to_tensor(data["rgb"][sl]).to(device), torch.from_numpy(emb[sl]).to(device)).cpu().numpy()
            for j, k in enumerate(range(a, min(a + batch_size, len(pos)))):
                pred = s[j] > 0
                if pred.sum() < min_pixels:
                    pred[:] = False
                if pos[k]:
                    gt = data["mask"][k]
                    inter, union = (pred & gt).sum(), (pred | gt).sum()
                    ious.append(inter / union if union else 0.0)
                    hits.append(bool((pred & gt).any()))
                else:
                    nulls.append(not pred.any())
    model.train()
    return {
        "iou": float(np.mean(ious)) if ious else math.nan,
        "tpr_overlap": float(np.mean(hits)) if hits else math.nan,
        "tnr": float(np.mean(nulls)) if nulls else math.nan,
        "n_pos": len(ious),
        "n_neg": len(nulls),
    }


def _lr(step: int, total: int, base: float, warmup: int, time_fraction: float = 0.0) -> float:
    """Linear warm-up, then cosine decay to 5 % of ``base``.

    The decay follows the larger of the step fraction and ``time_fraction``
    (elapsed / max_minutes), so a run cut by its time limit still ends with
    an annealed learning rate instead of stopping at full speed.
    """
    if step < warmup:
        return base * (step + 1) / warmup
    t = min(1.0, max((step - warmup) / max(1, total - warmup), time_fraction))
    return base * (0.05 + 0.95 * 0.5 * (1 + math.cos(math.pi * t)))




def training_device(name: str = "auto"):
    """The torch device ``train.device`` names: ``auto`` is the GPU when torch sees one, else the CPU.

    The shipped weights were trained on the CPU (MODEL_CARD.md); the same command on a CPU reproduces
    them, and on a GPU trains the same model faster (not bit for bit: its kernels sum in another order).
    """
    import torch

    from .settings import check_device

    name = check_device(name or "auto")
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name.startswith("cuda"):
        if not torch.cuda.is_available():
            raise ValueError(f"train.device={name} but torch sees no CUDA GPU; use train.device=cpu (or auto)")
        d = torch.device(name)
        if d.index is not None and d.index >= torch.cuda.device_count():
            raise ValueError(f"train.device={name} but torch sees {torch.cuda.device_count()} GPU(s)")
        return d
    return torch.device("cpu")


def grow_classes(classes: dict, objects_json) -> tuple[dict, dict]:
    """``classes`` with the words of ``objects_json`` (the dataset's per-sample visible objects) it lacks appended.

    Returns the grown classes and, per head, how many classes were added. The old
    classes keep their indices, so a fine-tuned checkpoint reads its start's labels.
    """
    seen: dict[str, set] = {"category": set(), "colour": set(), "size": set()}
    for ob in objects_json:
        for o in json.loads(str(ob)):
            for k in seen:
                seen[k].add(o[k])
    out, added = {}, {}
    for k, old in classes.items():
        new = sorted(seen.get(k, set()) - set(old))
        out[k], added[k] = list(old) + new, len(new)
    return out, added


def grow_aux_heads(model, added: dict):
    """Widen ``model``'s 1×1 aux heads by ``added[k]`` output classes each; the old rows are kept.

    The new rows start at zero weight and at the mean bias of the old ones, so a
    new class starts as likely as an average old one and the old predictions
    do not move.
    """
    import torch
    from torch import nn

    for k, n in added.items():
        if not n or k not in model.aux:
            continue
        old = model.aux[k]
        new = nn.Conv2d(old.in_channels, old.out_channels + n, 1)
        with torch.no_grad():
            new.weight.zero_()
            new.weight[:old.out_channels] = old.weight
            new.bias[:old.out_channels] = old.bias
            new.bias[old.out_channels:] = old.bias.mean()
        model.aux[k] = new
        model.cfg.aux_classes[k] = old.out_channels + n
    return model


def train(cfg, out_dir: str) -> str:
    """Train on ``cfg.data`` (a dataset folder), writing checkpoints to ``out_dir``; return the model path."""
    import torch
    from tqdm import tqdm

    from lcom.api import load_split, manifest

    from . import checkpoint as ck
    from .model import HuConfig, HuSegmenter, upsample

    seed = int(_get(cfg, "seed", 0))
    device = training_device(_get(cfg, "device", "auto"))
    threads = _get(cfg, "num_threads", 0)
    if threads:
        torch.set_num_threads(int(threads))
    torch.manual_seed(seed)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    data_dir = os.path.abspath(os.path.expanduser(str(_get(cfg, "data"))))
    negatives = bool(_get(cfg, "negatives", True))
    keys = ("rgb", "mask", "positive", "expression", "segmentation", "objects", "target_id")

    t_load = time.perf_counter()
    train_data = load_split(data_dir, "train", keys, limit=_get(cfg, "limit_train"))
    if not negatives:
        keep = train_data["positive"].astype(bool)
        train_data = {k: v[keep] for k, v in train_data.items()}
    val_data = load_split(data_dir, _get(cfg, "val_split", "val"), ("rgb", "mask", "positive", "expression"),
                          limit=_get(cfg, "limit_val", 256))
    n = len(train_data["rgb"])
    if n == 0:
        raise ValueError(f"no training samples in {data_dir!r} (negatives={negatives})")
    image_size = train_data["rgb"].shape[1:3]

    last = out / "last.pt"
    resume = bool(_get(cfg, "resume", True)) and last.is_file()
    state = ck.load_raw(last) if resume else None
    # ``init``: fine-tune a trained segmenter (its architecture, weights and aux classes) with a new
    # optimizer and learning-rate schedule; a resumed run already holds those weights in last.pt.
    init, init_record = None, state["meta"].get("init") if state else None
    if _get(cfg, "init") and not state:
        init_path = ck.resolve(_get(cfg, "init"))
        init = ck.load_raw(init_path)
        if tuple(init["image_size"]) != tuple(image_size):
            raise ValueError(f"train.init {str(init_path)!r} was trained on {tuple(init['image_size'])} images, "
                             f"the data {data_dir!r} holds {tuple(image_size)}; use data of the same size")
        init_record = {"path": str(init_path), "sha256": _sha256(init_path),
                       "meta": {k: v for k, v in init.get("meta", {}).items() if k in ("command", "data", "steps", "seed")}}
    start = state or init
    classes = start["meta"].get("classes") if start else None
    grown = {}
    if init is not None and classes:
        # fine-tuning on data with words the starting weights never saw (new categories of mesh
        # objects, a new colour): the classes grow, and the aux heads with them (grow_aux_heads)
        classes, grown = grow_classes(classes, train_data["objects"])
    batches = Batches(train_data, int(_get(cfg, "batch_size", 12)), seed, bool(_get(cfg, "flip", True)),
                      negatives=negatives, other_objects=int(_get(cfg, "other_objects", 3)),
                      cross_negatives=int(_get(cfg, "cross_negatives", 2)),
                      min_object_pixels=int(_get(cfg, "min_object_pixels", 4)),
                      swap_captions=int(_get(cfg, "swap_captions", 0)),
                      swap_from_step=int(_get(cfg, "swap_from_step", 0)),
                      phrasing=str(_get(cfg, "phrasing", "canonical")),
                      variants_per_caption=int(_get(cfg, "variants_per_caption", 6)),
                      variant_share=float(_get(cfg, "variant_share", 0.5)),
                      classes=classes, cache=out / "text_cache.npz")
    val_emb = text_embeddings(list(val_data["expression"]), out / "val_text_cache.npz")
    log.info("loaded %d train / %d val samples %s, %d captions, in %.1fs", n, len(val_data["rgb"]), image_size,
             len(batches.texts), time.perf_counter() - t_load)
    if start:
        model = HuSegmenter(HuConfig.from_dict(start["config"]))
        model.load_state_dict(start["state_dict"])
        if grown:
            model = grow_aux_heads(model, grown)
            log.info("classes grown for the new data: %s", {k: v for k, v in grown.items() if v})
    else:
        mcfg = dict(_get(cfg, "model", {}))
        if "widths" in mcfg:
            mcfg["widths"] = tuple(mcfg["widths"])
        aux = {"category": len(batches.classes["category"]) + 2, "colour": len(batches.classes["colour"]),
               "size": len(batches.classes["size"])} if float(_get(cfg, "aux_weight", 1.0)) > 0 else {}
        model = HuSegmenter(HuConfig(aux_classes=aux, **mcfg))
    model.to(device)  # before the optimizer, whose state (on resume) follows its parameters' device
    epochs = int(_get(cfg, "epochs", 6))
    spe = batches.steps_per_epoch()
    total = epochs * spe
    base_lr = float(_get(cfg, "lr", 2e-3))
    opt = torch.optim.AdamW(model.parameters(), lr=base_lr, weight_decay=float(_get(cfg, "weight_decay", 1e-4)))
    progress = {"epoch": 0, "step": 0, "global_step": 0, "seconds": 0.0, "history": []}
    if state:
        opt.load_state_dict(state["optimizer"])
        progress = dict(state["progress"])
        progress["history"] = list(progress.get("history", []))
        log.info("resumed from %s at epoch %d step %d", last, progress["epoch"], progress["step"])
    meta = {
        "data": data_dir,
        "data_manifest": {k: v for k, v in manifest(data_dir).items() if isinstance(v, (str, int, float, bool))},
        "negatives": negatives,
        "seed": seed,
        "n_train": n,
        "n_captions": len(batches.texts),
        "classes": batches.classes,
        "epochs": epochs,
        "batch_size": batches.batch_size,
        "lr": base_lr,
        "command": " ".join(sys.argv),
        "init": init_record,
        "torch": torch.__version__,
        "device": str(device),
    }
    max_seconds = float(_get(cfg, "max_minutes", 0) or 0) * 60
    every = int(_get(cfg, "checkpoint_every", 100))
    fg_w, img_w, topk = float(_get(cfg, "fg_weight", 1.0)), float(_get(cfg, "image_loss_weight", 1.0)), int(_get(cfg, "topk", 8))
    pixel_loss, margin = str(_get(cfg, "pixel_loss", "balanced")), int(_get(cfg, "margin_px", 4))
    aux_w = float(_get(cfg, "aux_weight", 1.0))

    def save_last():
        ck.save(last, model, image_size, meta, optimizer=opt.state_dict(), progress=progress)

    model.train()
    t0 = time.perf_counter() - float(progress["seconds"])
    stopped = False
    bar = tqdm(total=total, initial=progress["global_step"], desc=f"hu train (negatives={negatives})",
               mininterval=float(_get(cfg, "progress_interval", 5)), dynamic_ncols=True, file=sys.stderr)
    try:
        while progress["epoch"] < epochs and not stopped:
            e = progress["epoch"]
            while progress["step"] < spe:
                rgb, pimg, ptxt, pmask, aux = batches.batch(e, progress["step"])  # built on the CPU
                rgb, pimg, ptxt, pmask = (t.to(device) for t in (rgb, pimg, ptxt, pmask))
                aux = {k: v.to(device) for k, v in aux.items()}
                for g in opt.param_groups:
                    g["lr"] = _lr(progress["global_step"], total, base_lr, warmup=min(100, total // 10 + 1),
                                  time_fraction=progress["seconds"] / max_seconds if max_seconds else 0.0)
                feats = model.features(rgb)
                scores = upsample(model.head(model.pre_head(feats)[pimg], ptxt), rgb.shape[-2:])
                loss, parts = loss_fn(scores, pmask, pmask.flatten(1).any(1), fg_w, img_w, topk, margin, pixel_loss)
                if aux_w > 0:
                    la, aparts = aux_loss(model, feats, aux)
                    loss = loss + aux_w * la
                    parts.update(aparts)
                opt.zero_grad(set_to_none=True)
                loss.backward()
                opt.step()
                progress["step"] += 1
                progress["global_step"] += 1
                progress["seconds"] = time.perf_counter() - t0
                bar.update(1)
                bar.set_postfix(loss=f"{float(loss.detach()):.3f}", px=f"{parts['pixel']:.3f}",
                                img=f"{parts['image']:.3f}", cat=f"{parts.get('category', 0):.2f}")
                if progress["global_step"] % every == 0:
                    save_last()
                if max_seconds and progress["seconds"] > max_seconds:
                    log.warning("stopping at the time limit (%.1f min)", max_seconds / 60)
                    stopped = True
                    break
            if not stopped:
                progress["epoch"] += 1
                progress["step"] = 0
            metrics = evaluate(model, val_data, val_emb)
            metrics.update(epoch=e, global_step=progress["global_step"], minutes=progress["seconds"] / 60)
            progress["history"].append(metrics)
            log.info("val after epoch %d: %s", e, json.dumps(metrics))
            bar.write(f"val epoch {e}: " + json.dumps(metrics))
            save_last()
    finally:
        bar.close()
    meta["train_minutes"] = round(progress["seconds"] / 60, 2)
    meta["steps"] = progress["global_step"]
    meta["val"] = progress["history"][-1] if progress["history"] else {}
    final = out / "model.pt"
    ck.save(final, model, image_size, meta)
    (out / "history.json").write_text(json.dumps(progress["history"], indent=1))
    export = _get(cfg, "export")
    if export:
        shutil.copyfile(final, os.path.abspath(os.path.expanduser(str(export))))
        log.info("exported %s → %s", final, export)
    return str(final)
