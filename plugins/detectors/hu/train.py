"""Training of the Hu-style segmenter: ``python -m lcom.train detector=hu``.

Every training image is encoded once and scored against several captions
(:class:`.batches.Batches`): its own expression (the target's, or a negative's), the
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
``variants_per_caption`` other phrasings of the same attributes (:func:`.batches.reworded`,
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
import shutil
import sys
import time
from pathlib import Path

import numpy as np

from .batches import Batches, text_embeddings

log = logging.getLogger(__name__)


def _sha256(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _get(cfg, key, default=None):
    try:
        v = cfg.get(key, default)
    except AttributeError:
        v = getattr(cfg, key, default)
    return default if v is None else v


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

def _load_training_data(cfg, data_dir: str, negatives: bool) -> tuple[dict, dict]:
    """The train split (its negatives dropped for the ``negatives: false`` ablation) and the validation split."""
    from lcom.api import load_split

    keys = ("rgb", "mask", "positive", "expression", "segmentation", "objects", "target_id")
    train_data = load_split(data_dir, "train", keys, limit=_get(cfg, "limit_train"))
    if not negatives:
        keep = train_data["positive"].astype(bool)
        train_data = {k: v[keep] for k, v in train_data.items()}
    val_data = load_split(data_dir, _get(cfg, "val_split", "val"), ("rgb", "mask", "positive", "expression"),
                          limit=_get(cfg, "limit_val", 256))
    if len(train_data["rgb"]) == 0:
        raise ValueError(f"no training samples in {data_dir!r} (negatives={negatives})")
    return train_data, val_data


def _starting_point(cfg, last: Path, image_size, data_dir: str):
    """What the run starts from: (resumed state, ``init`` checkpoint, the record of ``init`` for the metadata).

    A run restarted in its folder resumes ``last.pt``; otherwise ``init`` fine-tunes a trained segmenter
    (its architecture, weights and aux classes) with a new optimizer and learning-rate schedule. A resumed
    run already holds those weights in last.pt, and keeps the record of where it started.
    """
    from . import checkpoint as ck

    resume = bool(_get(cfg, "resume", True)) and last.is_file()
    state = ck.load_raw(last) if resume else None
    init, init_record = None, state["meta"].get("init") if state else None
    if _get(cfg, "init") and not state:
        init_path = ck.resolve(_get(cfg, "init"))
        init = ck.load_raw(init_path)
        if tuple(init["image_size"]) != tuple(image_size):
            raise ValueError(f"train.init {str(init_path)!r} was trained on {tuple(init['image_size'])} images, "
                             f"the data {data_dir!r} holds {tuple(image_size)}; use data of the same size")
        init_record = {"path": str(init_path), "sha256": _sha256(init_path),
                       "meta": {k: v for k, v in init.get("meta", {}).items() if k in ("command", "data", "steps", "seed")}}
    return state, init, init_record


def _make_batches(cfg, train_data: dict, seed: int, negatives: bool, classes, out: Path) -> Batches:
    """The run's :class:`Batches` with the ``train.*`` options of the captions each image gets."""
    return Batches(train_data, int(_get(cfg, "batch_size", 12)), seed, bool(_get(cfg, "flip", True)),
                   negatives=negatives, other_objects=int(_get(cfg, "other_objects", 3)),
                   cross_negatives=int(_get(cfg, "cross_negatives", 2)),
                   min_object_pixels=int(_get(cfg, "min_object_pixels", 4)),
                   swap_captions=int(_get(cfg, "swap_captions", 0)),
                   swap_from_step=int(_get(cfg, "swap_from_step", 0)),
                   phrasing=str(_get(cfg, "phrasing", "canonical")),
                   variants_per_caption=int(_get(cfg, "variants_per_caption", 6)),
                   variant_share=float(_get(cfg, "variant_share", 0.5)),
                   classes=classes, cache=out / "text_cache.npz")


def _build_model(cfg, start: dict | None, grown: dict, batches: Batches):
    """The segmenter to train: ``start``'s (resumed or ``init``; aux heads grown by ``grown``), else a new one
    of ``train.model``'s architecture with an aux head per class table (none when ``aux_weight`` is 0)."""
    from .model import HuConfig, HuSegmenter

    if start:
        model = HuSegmenter(HuConfig.from_dict(start["config"]))
        model.load_state_dict(start["state_dict"])
        if grown:
            model = grow_aux_heads(model, grown)
            log.info("classes grown for the new data: %s", {k: v for k, v in grown.items() if v})
        return model
    mcfg = dict(_get(cfg, "model", {}))
    if "widths" in mcfg:
        mcfg["widths"] = tuple(mcfg["widths"])
    aux = {"category": len(batches.classes["category"]) + 2, "colour": len(batches.classes["colour"]),
           "size": len(batches.classes["size"])} if float(_get(cfg, "aux_weight", 1.0)) > 0 else {}
    return HuSegmenter(HuConfig(aux_classes=aux, **mcfg))


def _loss_options(cfg) -> dict:
    """The ``train.*`` weights and shapes of the loss (:func:`loss_fn`, :func:`aux_loss`)."""
    return {"fg_weight": float(_get(cfg, "fg_weight", 1.0)), "image_weight": float(_get(cfg, "image_loss_weight", 1.0)),
            "topk": int(_get(cfg, "topk", 8)), "margin_px": int(_get(cfg, "margin_px", 4)),
            "pixel_loss": str(_get(cfg, "pixel_loss", "balanced")), "aux_weight": float(_get(cfg, "aux_weight", 1.0))}


def _train_step(model, opt, batch, device, lr: float, loss_opts: dict):
    """One optimizer step on ``batch`` (built on the CPU, moved to ``device``) at learning rate ``lr``;
    returns (loss, its parts)."""
    from .model import upsample

    rgb, pimg, ptxt, pmask, aux = batch
    rgb, pimg, ptxt, pmask = (t.to(device) for t in (rgb, pimg, ptxt, pmask))
    aux = {k: v.to(device) for k, v in aux.items()}
    for g in opt.param_groups:
        g["lr"] = lr
    feats = model.features(rgb)
    scores = upsample(model.head(model.pre_head(feats)[pimg], ptxt), rgb.shape[-2:])
    o = loss_opts
    loss, parts = loss_fn(scores, pmask, pmask.flatten(1).any(1), o["fg_weight"], o["image_weight"], o["topk"],
                          o["margin_px"], o["pixel_loss"])
    if o["aux_weight"] > 0:
        la, aparts = aux_loss(model, feats, aux)
        loss = loss + o["aux_weight"] * la
        parts.update(aparts)
    opt.zero_grad(set_to_none=True)
    loss.backward()
    opt.step()
    return loss, parts


def _fit(model, opt, batches: Batches, val_data: dict, val_emb, progress: dict, *, device, epochs: int,
         base_lr: float, max_seconds: float, every: int, loss_opts: dict, save_last, bar) -> None:
    """The epochs from ``progress``'s position: steps (checkpointing every ``every``), validation and a
    checkpoint after each epoch; stops at ``max_seconds`` of training (0: no limit). Updates ``progress``."""
    spe = batches.steps_per_epoch()
    total = epochs * spe
    model.train()
    t0 = time.perf_counter() - float(progress["seconds"])
    stopped = False
    while progress["epoch"] < epochs and not stopped:
        e = progress["epoch"]
        while progress["step"] < spe:
            batch = batches.batch(e, progress["step"])
            lr = _lr(progress["global_step"], total, base_lr, warmup=min(100, total // 10 + 1),
                     time_fraction=progress["seconds"] / max_seconds if max_seconds else 0.0)
            loss, parts = _train_step(model, opt, batch, device, lr, loss_opts)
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


def _write_model(cfg, out: Path, model, image_size, meta: dict, progress: dict) -> Path:
    """``model.pt`` (the weights and how they were made), ``history.json``, and the ``export`` copy if asked."""
    from . import checkpoint as ck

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
    return final


def train(cfg, out_dir: str) -> str:
    """Train on ``cfg.data`` (a dataset folder), writing checkpoints to ``out_dir``; return the model path.

    The steps are functions of their own (data, starting point, batches, model, the epochs, the outputs);
    this one runs them in the order that fixes what a seed gives: the torch seed before the model is built,
    the optimizer after the model is on its device (on resume its state follows the parameters' device).
    """
    import torch
    from tqdm import tqdm

    from lcom.api import manifest

    from . import checkpoint as ck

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

    t_load = time.perf_counter()
    train_data, val_data = _load_training_data(cfg, data_dir, negatives)
    n = len(train_data["rgb"])
    image_size = train_data["rgb"].shape[1:3]
    last = out / "last.pt"
    state, init, init_record = _starting_point(cfg, last, image_size, data_dir)
    start = state or init
    classes = start["meta"].get("classes") if start else None
    grown = {}
    if init is not None and classes:
        # fine-tuning on data with words the starting weights never saw (new categories of mesh
        # objects, a new colour): the classes grow, and the aux heads with them (grow_aux_heads)
        classes, grown = grow_classes(classes, train_data["objects"])
    batches = _make_batches(cfg, train_data, seed, negatives, classes, out)
    val_emb = text_embeddings(list(val_data["expression"]), out / "val_text_cache.npz")
    log.info("loaded %d train / %d val samples %s, %d captions, in %.1fs", n, len(val_data["rgb"]), image_size,
             len(batches.texts), time.perf_counter() - t_load)
    model = _build_model(cfg, start, grown, batches)
    model.to(device)  # before the optimizer, whose state (on resume) follows its parameters' device
    epochs = int(_get(cfg, "epochs", 6))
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

    def save_last():
        ck.save(last, model, image_size, meta, optimizer=opt.state_dict(), progress=progress)

    bar = tqdm(total=epochs * batches.steps_per_epoch(), initial=progress["global_step"],
               desc=f"hu train (negatives={negatives})", mininterval=float(_get(cfg, "progress_interval", 5)),
               dynamic_ncols=True, file=sys.stderr)
    try:
        _fit(model, opt, batches, val_data, val_emb, progress, device=device, epochs=epochs, base_lr=base_lr,
             max_seconds=float(_get(cfg, "max_minutes", 0) or 0) * 60, every=int(_get(cfg, "checkpoint_every", 100)),
             loss_opts=_loss_options(cfg), save_last=save_last, bar=bar)
    finally:
        bar.close()
    return str(_write_model(cfg, out, model, image_size, meta, progress))
