"""The region encoder's training data: frames, their regions, and the cache of extracted regions.

A training frame (:class:`Sample`) is an RGB-D image with its instance masks and their attributes,
read from the household dataset's shards (:func:`dataset_samples`) or drawn by :mod:`.synthetic`.
Its training regions (:func:`extract`) are the ground-truth instance masks and the OpenCV proposals
matched to an instance (:func:`match_regions`: mask IoU ≥ 0.5, or mostly inside one instance);
proposals that overlap no object are background. :func:`cached_extract` keeps a dataset split's
regions next to the data (``vild_regions-<split>-<key>.npz``: the key covers the shards and every
extraction option), so a second run with the same data and options skips the extraction.
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Iterator

import numpy as np

from lcom.api import shard_paths
from lcom_plugins.shared.vocabulary import parse  # the household scenes' words: a declared dependency

from .proposals import ProposalConfig, Region, propose
from .region_encoder import region_inputs

MEDIUM = "medium"  # never spoken: a medium object's size attribute is None
#: a caption spec's and a region label's fields; None in a spec means "any"
LABEL_FIELDS = ("category", "colour", "size", "support", "name")


@dataclass
class Sample:
    """One training frame: images, instance masks and their attributes."""

    rgb: np.ndarray
    depth: np.ndarray
    instances: dict  # id -> bool mask
    attrs: dict  # id -> (category, colour, size | None, support | None, name | None)


# ----------------------------------------------------------------- sources
def dataset_samples(data: str | os.PathLike, split: str = "train", limit: int | None = None) -> Iterator[Sample]:
    """Frames of the household dataset's ``{split}-NNNN.npz`` shards (every frame, positives and negatives)."""
    files = shard_paths(data, split)
    n = 0
    for f in files:
        with np.load(f, allow_pickle=False) as zf:  # an npz member is decompressed at every access: once
            z = {k: zf[k] for k in ("rgb", "depth", "segmentation", "objects")}
        seg = z["segmentation"]
        for i in range(len(seg)):
            objs = json.loads(str(z["objects"][i]))
            if isinstance(objs, dict):  # {id: attrs} as well as [{id, ...}]
                objs = [{"id": k, **v} for k, v in objs.items()]
            s = seg[i].astype(np.int32)
            inst, attrs = {}, {}
            for o in objs:
                m = s == int(o["id"])
                if m.any():
                    size = o.get("size")
                    inst[int(o["id"])] = m
                    attrs[int(o["id"])] = (o["category"], o["colour"], None if size in (None, MEDIUM) else size,
                                           o.get("support"), own_name(o))
            yield Sample(z["rgb"][i], z["depth"][i].astype(np.float32), inst, attrs)
            n += 1
            if limit is not None and n >= limit:
                return


def own_name(obj: dict) -> str | None:
    """A scene object's own name as its expression says it ("the ramekin" → "ramekin"), None for a category noun."""
    spec = parse(str(obj.get("expression") or ""))
    return spec.get("name") if spec.get("category") == obj.get("category") else None


def synthetic_samples(n: int, seed: int = 0) -> Iterator[Sample]:
    """Frames from :mod:`.synthetic` (for development without the simulator)."""
    from .synthetic import render

    rng = np.random.default_rng(seed)
    for _ in range(n):
        f = render(rng)
        yield Sample(f.rgb, f.depth, dict(enumerate(f.masks)),
                     {i: (s, c, None, None, None) for i, (c, s) in enumerate(f.labels)})


# ------------------------------------------------------------- extraction
def match_regions(regions: list[Region], instances: dict) -> list[int | None]:
    """Instance id per proposal, ``-1`` for background, None for ambiguous (not trained on)."""
    if not regions:
        return []
    ids = list(instances)
    P = np.stack([r.mask for r in regions]).reshape(len(regions), -1).astype(np.float32)
    if not ids:
        return [-1] * len(regions)
    M = np.stack([instances[i] for i in ids]).reshape(len(ids), -1).astype(np.float32)
    inter = P @ M.T
    pa, ma = P.sum(1, keepdims=True), M.sum(1)[None]
    iou = inter / np.maximum(pa + ma - inter, 1)
    inside, cover = inter / np.maximum(pa, 1), inter / np.maximum(ma, 1)
    out: list[int | None] = []
    for j in range(len(regions)):
        k = int(np.argmax(iou[j]))
        kk = int(np.argmax(inside[j]))
        if iou[j, k] >= 0.5:
            out.append(ids[k])
        elif inside[j, kk] >= 0.8 and cover[j, kk] >= 0.3:
            out.append(ids[kk])  # a part of one object (a plant's pot) still names that object
        elif inside[j].sum() <= 0.1:
            out.append(-1)
        else:
            out.append(None)
    return out


def extract(samples: Iterable[Sample], proposal_config: ProposalConfig, crop: int = 32, max_bg: int = 6,
            min_area: int = 6, seed: int = 0, log_every: int = 500):
    """Crops, features and (category, colour, size) labels of training regions; bg label = None."""
    rng = np.random.default_rng(seed)
    crops, geos, labels = [], [], []
    t0 = time.time()
    for n, s in enumerate(samples):
        regions = propose(s.rgb, s.depth, proposal_config)
        match = match_regions(regions, s.instances)
        chosen: list[Region] = []
        lab: list = []
        for iid, m in s.instances.items():
            a = int(m.sum())
            if a >= min_area:
                ys, xs = np.nonzero(m)
                chosen.append(Region(m, (int(xs.min()), int(ys.min()), int(xs.max()) + 1, int(ys.max()) + 1), a))
                lab.append(s.attrs[iid])
        bg = [r for r, k in zip(regions, match) if k == -1]
        for r, k in zip(regions, match):
            if k is not None and k >= 0:
                chosen.append(r)
                lab.append(s.attrs[k])
        for i in rng.permutation(len(bg))[:max_bg]:
            chosen.append(bg[i])
            lab.append(None)
        c, g = region_inputs(s.rgb, s.depth, chosen, crop=crop)
        crops.append(c.astype(np.float16))
        geos.append(g)
        labels += lab
        if log_every and (n + 1) % log_every == 0:
            print(f"  extracted {n + 1} frames, {len(labels)} regions, {time.time() - t0:.0f}s", flush=True)
    return np.concatenate(crops), np.concatenate(geos), labels


def cached_extract(data: str, split: str, limit: int | None, proposal_config: ProposalConfig, crop: int,
                   max_bg: int, seed: int, use_cache: bool = True, log=print):
    """:func:`extract` over a dataset split, read from / written to ``<data>/vild_regions-<split>-<key>.npz``.

    The key hashes the shards' names and sizes and every extraction option, so a changed dataset or
    option extracts again rather than reusing another run's regions.
    """
    import dataclasses

    from .region_encoder import FEATURE_VERSION

    shards = shard_paths(data, split)
    key = hashlib.sha256(json.dumps({
        "shards": [(f.name, f.stat().st_size) for f in shards], "limit": limit,
        "proposals": dataclasses.asdict(proposal_config), "crop": crop, "max_bg": max_bg, "seed": seed,
        "features": FEATURE_VERSION, "labels": LABEL_FIELDS}, sort_keys=True).encode()).hexdigest()[:12]
    path = Path(data) / f"vild_regions-{split}-{key}.npz"
    if use_cache and path.is_file():
        with np.load(path, allow_pickle=False) as z:
            crops, geos = z["crops"], z["geos"]
            labels = [None if x is None else tuple(x) for x in json.loads(str(z["labels"]))]
        log(f"{len(labels)} regions read from {path}", flush=True)
        return crops, geos, labels
    crops, geos, labels = extract(dataset_samples(data, split, limit), proposal_config, crop=crop, max_bg=max_bg,
                                  seed=seed)
    if use_cache:
        tmp = path.with_name(path.name + ".part.npz")  # written whole, then renamed: a killed run leaves no half file
        np.savez(tmp, crops=crops, geos=geos, labels=np.array(json.dumps(labels)))
        os.replace(tmp, path)
    return crops, geos, labels
