"""Training of the Hu-style segmenter: ``python -m lcom.train detector=hu``.

Loss (per image, averaged over the batch):

    L = pixel + image_loss_weight · [ BCE(top-k of s outside the target, 0)   hard negatives
                              + BCE(top-k/2 of s inside the target, 1) ] (if the target is visible)

    pixel = mean_{p ∉ target} BCE(s_p, 0) + fg_weight · mean_{p ∈ target} BCE(s_p, 1)   ("balanced")
          | mean_p BCE(s_p, m_p; pos_weight = fg_weight)                              ("weighted")

Hu et al.'s pixelwise logistic loss, class-balanced by default.

The pixelwise term alone, with the target a 0.01–1 % of a frame, either
ignores small targets (no weighting) or bloats every mask (class-balanced
weighting: a first run gave masks ~20× the target and a projected centroid
off by several cells). The two top-k terms decide what matters for h_L: the
strongest pixels away from the target (outside a ``margin_px`` band) must
stay below 0 — on a negative (target absent) that is every pixel, i.e. the
empty-mask NULL — and the strongest target pixels must rise above 0.
``negatives: false`` drops the negative samples — the paper's ablation.

Seeded and resumable: the sample order of epoch e is a permutation drawn from
(seed, e), the checkpoint ``last.pt`` stores model, optimizer and position,
and a run restarted in the same folder continues where it stopped. With
``max_minutes`` > 0 the learning-rate schedule also follows wall time (so
that a time-capped run ends annealed); that run is then reproducible only up
to the machine's speed — set ``max_minutes: 0`` for bit-exact reruns.
"""

from __future__ import annotations

import json
import logging
import math
import os
import shutil
import sys
import time
from pathlib import Path

import numpy as np

log = logging.getLogger(__name__)

# "left" ↔ "right" when an image is mirrored, so flipping stays truthful.
_MIRROR = {"left": "right", "right": "left", "leftmost": "rightmost", "rightmost": "leftmost"}


def _get(cfg, key, default=None):
    try:
        v = cfg.get(key, default)
    except AttributeError:
        v = getattr(cfg, key, default)
    return default if v is None else v


def extra_vocabulary(data_manifest: dict) -> list[str]:
    """Words the model should know beyond the training expressions' own.

    The dataset manifest's ``vocabulary`` (the household simulator lists every
    word its expression generator can say) and, when installed, the simulator's
    ``language.VOCABULARY``: a word seen only at test time then still has its
    own (if untrained) embedding rather than <unk>.
    """
    words = list(data_manifest.get("vocabulary") or [])
    try:
        from lcom_plugins.environments.household import language as hl  # type: ignore

        words += list(getattr(hl, "VOCABULARY", ()))
    except Exception:  # the simulator is optional for training on other data
        pass
    return words


def mirror_ids(ids: list[int], vocab) -> list[int]:
    out = []
    for i in ids:
        w = vocab.tokens[i]
        out.append(vocab.index.get(_MIRROR.get(w, w), i))
    return out


class Batches:
    """In-memory samples → seeded, resumable mini-batches of tensors."""

    def __init__(self, data: dict, vocab, batch_size: int, seed: int, flip: bool):
        self.rgb, self.mask, self.positive = data["rgb"], data["mask"], data["positive"].astype(bool)
        self.ids = [vocab.encode(e) for e in data["expression"]]
        self.mirrored = [mirror_ids(i, vocab) for i in self.ids]
        self.batch_size, self.seed, self.flip = int(batch_size), int(seed), bool(flip)

    def __len__(self) -> int:
        return len(self.rgb)

    def steps_per_epoch(self) -> int:
        return max(1, len(self) // self.batch_size)

    def batch(self, epoch: int, step: int):
        import torch

        from .model import images_to_tensor, pad_tokens

        rng = np.random.default_rng([self.seed, epoch])
        order = rng.permutation(len(self))
        flips = rng.random(len(self)) < 0.5
        idx = np.sort(order[step * self.batch_size : (step + 1) * self.batch_size])
        rgb = self.rgb[idx]
        mask = self.mask[idx]
        ids = []
        for j, i in enumerate(idx):
            if self.flip and flips[i]:
                rgb[j] = rgb[j][:, ::-1]
                mask[j] = mask[j][:, ::-1]
                ids.append(self.mirrored[i])
            else:
                ids.append(self.ids[i])
        tok, lengths = pad_tokens(ids)
        return images_to_tensor(rgb), tok, lengths, torch.from_numpy(mask), torch.from_numpy(self.positive[idx])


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
        pw = torch.tensor(float(fg_weight))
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


def evaluate(model, data: dict, vocab, batch_size: int = 16, min_pixels: int = 2) -> dict:
    """Validation: mean mask IoU on positives; image-level TPR (mask non-empty) and TNR (mask empty)."""
    import torch

    from .model import images_to_tensor, pad_tokens

    model.eval()
    ious, hits, nulls = [], [], []
    pos = data["positive"].astype(bool)
    with torch.inference_mode():
        for a in range(0, len(pos), batch_size):
            sl = slice(a, a + batch_size)
            tok, lengths = pad_tokens([vocab.encode(e) for e in data["expression"][sl]])
            s = model(images_to_tensor(data["rgb"][sl]), tok, lengths).numpy()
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


def train(cfg, out_dir: str) -> str:
    """Train on ``cfg.data`` (a dataset folder), writing checkpoints to ``out_dir``; return the model path."""
    import torch
    from tqdm import tqdm

    from lcom.detection_data import load_split, manifest

    from . import checkpoint as ck
    from .model import HuConfig, HuSegmenter
    from .vocab import Vocabulary

    seed = int(_get(cfg, "seed", 0))
    threads = _get(cfg, "num_threads", 0)
    if threads:
        torch.set_num_threads(int(threads))
    torch.manual_seed(seed)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    data_dir = os.path.abspath(os.path.expanduser(str(_get(cfg, "data"))))
    negatives = bool(_get(cfg, "negatives", True))
    keys = ("rgb", "mask", "positive", "expression")

    t_load = time.perf_counter()
    train_data = load_split(data_dir, "train", keys, limit=_get(cfg, "limit_train"))
    if not negatives:
        keep = train_data["positive"].astype(bool)
        train_data = {k: v[keep] for k, v in train_data.items()}
    val_data = load_split(data_dir, _get(cfg, "val_split", "val"), keys, limit=_get(cfg, "limit_val", 256))
    n = len(train_data["rgb"])
    if n == 0:
        raise ValueError(f"no training samples in {data_dir!r} (negatives={negatives})")
    image_size = train_data["rgb"].shape[1:3]
    log.info("loaded %d train / %d val samples %s in %.1fs", n, len(val_data["rgb"]), image_size,
             time.perf_counter() - t_load)

    last = out / "last.pt"
    resume = bool(_get(cfg, "resume", True)) and last.is_file()
    if resume:
        state = ck.load_raw(last)
        vocab = Vocabulary(state["vocab"])
        model = HuSegmenter(HuConfig.from_dict(state["config"]))
        model.load_state_dict(state["state_dict"])
    else:
        vocab = Vocabulary.build(train_data["expression"], extra_vocabulary(manifest(data_dir)))
        mcfg = dict(_get(cfg, "model", {}))
        model = HuSegmenter(HuConfig(vocab_size=len(vocab), **mcfg))
    batches = Batches(train_data, vocab, int(_get(cfg, "batch_size", 16)), seed, bool(_get(cfg, "flip", True)))
    epochs = int(_get(cfg, "epochs", 6))
    spe = batches.steps_per_epoch()
    total = epochs * spe
    base_lr = float(_get(cfg, "lr", 2e-3))
    opt = torch.optim.AdamW(model.parameters(), lr=base_lr, weight_decay=float(_get(cfg, "weight_decay", 1e-4)))
    progress = {"epoch": 0, "step": 0, "global_step": 0, "seconds": 0.0, "history": []}
    if resume:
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
        "epochs": epochs,
        "batch_size": batches.batch_size,
        "lr": base_lr,
        "command": " ".join(sys.argv),
        "torch": torch.__version__,
    }
    max_seconds = float(_get(cfg, "max_minutes", 0) or 0) * 60
    every = int(_get(cfg, "checkpoint_every", 100))
    fg_w, img_w, topk = float(_get(cfg, "fg_weight", 1.0)), float(_get(cfg, "image_loss_weight", 1.0)), int(_get(cfg, "topk", 8))
    pixel_loss, margin = str(_get(cfg, "pixel_loss", "balanced")), int(_get(cfg, "margin_px", 4))

    def save_last():
        ck.save(last, model, vocab, image_size, meta, optimizer=opt.state_dict(), progress=progress)

    model.train()
    t0 = time.perf_counter() - float(progress["seconds"])
    stopped = False
    bar = tqdm(total=total, initial=progress["global_step"], desc=f"hu train (negatives={negatives})",
               mininterval=float(_get(cfg, "progress_interval", 5)), dynamic_ncols=True, file=sys.stderr)
    try:
        while progress["epoch"] < epochs and not stopped:
            e = progress["epoch"]
            while progress["step"] < spe:
                rgb, tok, lengths, mask, pos = batches.batch(e, progress["step"])
                for g in opt.param_groups:
                    g["lr"] = _lr(progress["global_step"], total, base_lr, warmup=min(100, total // 10 + 1),
                                  time_fraction=progress["seconds"] / max_seconds if max_seconds else 0.0)
                loss, parts = loss_fn(model(rgb, tok, lengths), mask, pos, fg_w, img_w, topk, margin, pixel_loss)
                opt.zero_grad(set_to_none=True)
                loss.backward()
                opt.step()
                progress["step"] += 1
                progress["global_step"] += 1
                progress["seconds"] = time.perf_counter() - t0
                bar.update(1)
                bar.set_postfix(loss=f"{float(loss.detach()):.3f}", px=f"{parts['pixel']:.3f}", img=f"{parts['image']:.3f}")
                if progress["global_step"] % every == 0:
                    save_last()
                if max_seconds and progress["seconds"] > max_seconds:
                    log.warning("stopping at the time limit (%.1f min)", max_seconds / 60)
                    stopped = True
                    break
            if not stopped:
                progress["epoch"] += 1
                progress["step"] = 0
            metrics = evaluate(model, val_data, vocab)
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
    ck.save(final, model, vocab, image_size, meta)
    (out / "history.json").write_text(json.dumps(progress["history"], indent=1))
    export = _get(cfg, "export")
    if export:
        shutil.copyfile(final, os.path.abspath(os.path.expanduser(str(export))))
        log.info("exported %s → %s", final, export)
    return str(final)
