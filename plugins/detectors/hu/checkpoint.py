"""Checkpoints of the Hu-style segmenter: save, load, and clear errors.

A checkpoint is a plain dict that ``torch.load(weights_only=True)`` reads:
``format``, ``config`` (architecture, primitives),
``image_size`` ([H, W] it was trained at), ``state_dict`` (tensors) and
``meta`` (how it was made: data, seed, command; primitives). Training
checkpoints add ``optimizer`` and ``progress``.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Union

FORMAT = "lcom-hu/2"  # /2: MiniLM-conditioned FiLM head, no vocabulary (/1: LSTM)
SHIPPED_DIR = Path(__file__).resolve().parent
DEFAULT = "hu_negatives"


class CheckpointError(ValueError):
    """A checkpoint file that is missing, unreadable or not an lcom Hu checkpoint."""


def resolve(checkpoint: Union[str, os.PathLike] | None) -> Path:
    """``None`` → the shipped default; a bare shipped name (``hu_no_negatives``) → that file; else a path."""
    if checkpoint is None or str(checkpoint).strip() in ("", "null", "None"):
        checkpoint = DEFAULT
    name = str(checkpoint)
    shipped = SHIPPED_DIR / (name if name.endswith(".pt") else name + ".pt")
    if os.sep not in name and shipped.is_file():
        return shipped
    path = Path(os.path.expanduser(name))
    if not path.is_file():
        avail = sorted(p.stem for p in SHIPPED_DIR.glob("*.pt"))
        raise CheckpointError(
            f"Hu checkpoint {name!r} not found (looked for the file {path.resolve()} and the shipped "
            f"weights {avail}); set detector.checkpoint=null for the shipped default, or train one with "
            "`python -m lcom.train detector=hu`"
        )
    return path


def _primitive(obj):
    """Plain dicts/lists/str/numbers only, so that ``weights_only=True`` can read it back."""
    return json.loads(json.dumps(obj, default=str))


def save(path: Union[str, os.PathLike], model, image_size, meta: dict, **extra) -> None:
    """Write ``model``'s weights with everything needed to rebuild it (atomic rename)."""
    import torch

    ckpt = {
        "format": FORMAT,
        "config": model.cfg.to_dict(),
        "image_size": [int(image_size[0]), int(image_size[1])],
        "state_dict": {k: v.detach().cpu().clone() for k, v in model.state_dict().items()},
        "meta": _primitive(meta),
        **{k: (v if k == "optimizer" else _primitive(v)) for k, v in extra.items()},
    }
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    torch.save(ckpt, tmp)
    os.replace(tmp, path)


def load_raw(path: Union[str, os.PathLike]) -> dict:
    """The checkpoint dict, validated; CheckpointError if it is not one."""
    import torch

    path = Path(path)
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except FileNotFoundError:
        raise CheckpointError(f"Hu checkpoint {str(path)!r} does not exist") from None
    except Exception as e:  # torch raises many types for truncated / foreign files
        raise CheckpointError(
            f"cannot read Hu checkpoint {str(path)!r} ({type(e).__name__}: {str(e).splitlines()[0][:200]}); "
            "the file is corrupt or not a torch checkpoint — re-train it or use the shipped weights "
            "(detector.checkpoint=null)"
        ) from None
    if not isinstance(ckpt, dict) or ckpt.get("format") != FORMAT:
        found = ckpt.get("format") if isinstance(ckpt, dict) else type(ckpt).__name__
        raise CheckpointError(
            f"{str(path)!r} is not an lcom Hu checkpoint (format {found!r}, expected {FORMAT!r}); "
            "retrain it with `python -m lcom.train detector=hu` or use the shipped weights (detector.checkpoint=null)"
        )
    for key in ("config", "image_size", "state_dict"):
        if key not in ckpt:
            raise CheckpointError(f"Hu checkpoint {str(path)!r} lacks {key!r}")
    return ckpt


def load(path: Union[str, os.PathLike]):
    """(model in eval mode, (H, W), meta) from a checkpoint file."""
    from .model import HuConfig, HuSegmenter

    ckpt = load_raw(path)
    try:
        model = HuSegmenter(HuConfig.from_dict(ckpt["config"]))
        model.load_state_dict(ckpt["state_dict"])
    except (TypeError, ValueError, RuntimeError, KeyError) as e:
        raise CheckpointError(f"Hu checkpoint {str(path)!r} does not match the model: {str(e)[:300]}") from None
    model.eval()
    return model, tuple(ckpt["image_size"]), dict(ckpt.get("meta", {}))
