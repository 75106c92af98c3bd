"""Detector datasets: shards of (RGB, depth, expression, mask) samples with cameras.

The format written by the household simulator's dataset builder
(``python -m lcom_plugins.environments.household.dataset``) and read by every
detector's training and by ``python -m lcom.stats``: a folder of
``{train,val,test}-NNNN.npz`` shards (split by scene) plus ``manifest.json``.
Each shard holds, for its N samples:

====================  ===================  =====================================
rgb                   uint8 [N, H, W, 3]   the robot camera's image
depth                 float16 [N, H, W]    metric z-depth (metres)
mask                  bool [N, H, W]       the target's pixels; all False for a negative
positive              bool [N]             is the target visible
expression            str [N]              the referring expression L
K                     float [N, 3, 3]      intrinsics
T_world_cam           float [N, 4, 4]      extrinsics (camera → world)
target_xyz            float [N, 3]         the target's world position
====================  ===================  =====================================

(other arrays — category, colour, segmentation, objects — are optional here).
A real robot's data in this format works with the same tools.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

import numpy as np

from lcom.model.camera import Camera, Intrinsics

REQUIRED = ("rgb", "depth", "mask", "positive", "expression", "K", "T_world_cam", "target_xyz")


class DatasetError(ValueError):
    """A dataset folder or shard that cannot be read."""


@dataclass
class Sample:
    """One (image, expression, ground truth) sample."""

    rgb: np.ndarray
    depth: np.ndarray
    mask: np.ndarray
    positive: bool
    expression: str
    camera: Camera
    target_xyz: np.ndarray
    index: int = -1


def shard_paths(root: str | os.PathLike, split: str) -> list[Path]:
    """The shards of ``split`` under ``root``, sorted; DatasetError if there are none."""
    root = Path(root)
    if not root.is_dir():
        raise DatasetError(
            f"dataset folder {str(root)!r} does not exist; build one with "
            "`python -m lcom_plugins.environments.household.dataset --out DIR`"
        )
    paths = sorted(root.glob(f"{split}-*.npz"))
    if not paths:
        raise DatasetError(f"no {split}-*.npz shards in {str(root)!r}")
    return paths


def manifest(root: str | os.PathLike) -> dict:
    """The dataset's manifest.json ({} if absent)."""
    p = Path(root) / "manifest.json"
    return json.loads(p.read_text()) if p.is_file() else {}


def load_split(root: str | os.PathLike, split: str, keys=REQUIRED, limit: int | None = None) -> dict:
    """All shards of ``split`` concatenated into one dict of arrays (only ``keys``)."""
    parts: dict[str, list] = {k: [] for k in keys}
    n = 0
    for path in shard_paths(root, split):
        try:
            with np.load(path, allow_pickle=False) as z:
                missing = [k for k in keys if k not in z.files]
                if missing:
                    raise DatasetError(f"shard {str(path)!r} lacks arrays {missing}")
                for k in keys:
                    parts[k].append(z[k])
                n += len(z[keys[0]])
        except DatasetError:
            raise
        except Exception as e:
            raise DatasetError(f"cannot read shard {str(path)!r}: {e}") from None
        if limit is not None and n >= limit:
            break
    out = {k: np.concatenate(v) for k, v in parts.items()}
    if limit is not None:
        out = {k: v[:limit] for k, v in out.items()}
    return out


def camera_of(K: np.ndarray, T_world_cam: np.ndarray, height: int, width: int) -> Camera:
    """A :class:`Camera` from a sample's K and extrinsics."""
    K = np.asarray(K, dtype=np.float64)
    return Camera(Intrinsics(K[0, 0], K[1, 1], K[0, 2], K[1, 2], int(width), int(height)),
                  np.asarray(T_world_cam, dtype=np.float64))


def iter_samples(root: str | os.PathLike, split: str, limit: int | None = None) -> Iterator[Sample]:
    """Samples of ``split`` one at a time (one shard in memory at a time)."""
    i = 0
    for path in shard_paths(root, split):
        with np.load(path, allow_pickle=False) as z:
            missing = [k for k in REQUIRED if k not in z.files]
            if missing:
                raise DatasetError(f"shard {str(path)!r} lacks arrays {missing}")
            arrays = {k: z[k] for k in REQUIRED}
        for j in range(len(arrays["rgb"])):
            if limit is not None and i >= limit:
                return
            h, w = arrays["rgb"].shape[1:3]
            yield Sample(
                rgb=arrays["rgb"][j],
                depth=arrays["depth"][j].astype(np.float32),
                mask=arrays["mask"][j].astype(bool),
                positive=bool(arrays["positive"][j]),
                expression=str(arrays["expression"][j]),
                camera=camera_of(arrays["K"][j], arrays["T_world_cam"][j], h, w),
                target_xyz=np.asarray(arrays["target_xyz"][j], dtype=np.float64),
                index=i,
            )
            i += 1


def iter_pooled(roots, split: str, limit: int | None = None) -> Iterator[Sample]:
    """The ``split`` samples of several dataset folders, one folder after the other (``limit`` per folder).

    Pooling validation folders makes an operating point's chosen TNR less inflated by being the best of
    many on one small sample; each sample keeps its ``index`` within its own folder.
    """
    for root in roots:
        yield from iter_samples(root, split, limit)
