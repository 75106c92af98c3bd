"""The offline default's image side: a small encoder from region crops into a text space.

ViLD distils CLIP's image encoder into per-region embeddings; we cannot ship
CLIP weights, so we train a small encoder (~0.2 M parameters) to map a region
into the *frozen* all-MiniLM-L6-v2 sentence space (384-d), contrastively
(``train.py``). Because the text side is a general sentence encoder, words the
training captions never used ("crimson", "teacup") still land near their
synonyms, which is what makes the detector open-vocabulary.

Input per region (computed in numpy, :func:`region_inputs`):

* a crop of the region's box with ``context`` padding, resized to
  ``crop``×``crop``: RGB (centred, /255) plus the region mask as a 4th channel;
* 14 geometric and colour features: box centre / size relative to the image,
  log area, median depth, apparent metric size (box size × depth, for a fixed
  field of view), mean and std CIE Lab colour over the mask.

Torch is imported inside the functions that need it, never at plugin import.
"""

from __future__ import annotations

from typing import Sequence

import cv2
import numpy as np

from .proposals import Region

GEO_DIM = 14
FEATURE_VERSION = 1


def region_inputs(
    rgb: np.ndarray, depth: np.ndarray, regions: Sequence[Region], crop: int = 32, context: float = 0.25
) -> tuple[np.ndarray, np.ndarray]:
    """Crops ``[R, 4, crop, crop]`` float32 and features ``[R, GEO_DIM]`` float32 for ``regions``."""
    h, w = rgb.shape[:2]
    n = len(regions)
    crops = np.zeros((n, 4, crop, crop), np.float32)
    geo = np.zeros((n, GEO_DIM), np.float32)
    if n == 0:
        return crops, geo
    lab = cv2.cvtColor(rgb, cv2.COLOR_RGB2LAB).astype(np.float32)
    lab[..., 0] *= 100.0 / 255.0
    lab[..., 1:] -= 128.0
    d = np.asarray(depth, np.float32)
    dvalid = np.isfinite(d) & (d > 0)
    for i, r in enumerate(regions):
        x0, y0, x1, y1 = r.box
        bw, bh = x1 - x0, y1 - y0
        side = max(bw, bh) * (1.0 + 2 * context) + 2  # square crop keeps the aspect ratio
        cx, cy = (x0 + x1) / 2.0, (y0 + y1) / 2.0
        X0, Y0 = int(round(cx - side / 2)), int(round(cy - side / 2))
        X1, Y1 = X0 + int(round(side)), Y0 + int(round(side))
        top, bottom, left, right = max(0, -Y0), max(0, Y1 - h), max(0, -X0), max(0, X1 - w)
        sx0, sy0, sx1, sy1 = max(X0, 0), max(Y0, 0), min(X1, w), min(Y1, h)
        # = np.pad(mode="edge" / "constant"), ~10× faster
        sub_rgb = cv2.copyMakeBorder(rgb[sy0:sy1, sx0:sx1], top, bottom, left, right, cv2.BORDER_REPLICATE)
        sub_m = cv2.copyMakeBorder(r.mask[sy0:sy1, sx0:sx1].astype(np.uint8), top, bottom, left, right,
                                   cv2.BORDER_CONSTANT, value=0)
        interp = cv2.INTER_AREA if sub_rgb.shape[0] > crop else cv2.INTER_LINEAR
        c_rgb = cv2.resize(sub_rgb, (crop, crop), interpolation=interp).astype(np.float32) / 255.0 - 0.5
        c_m = cv2.resize(sub_m.astype(np.float32), (crop, crop), interpolation=cv2.INTER_LINEAR)
        crops[i, :3] = c_rgb.transpose(2, 0, 1)
        crops[i, 3] = c_m
        # per-region statistics inside the box only: full-image masks cost ~0.3 ms each
        m = r.mask[y0:y1, x0:x1]
        dz = d[y0:y1, x0:x1][m & dvalid[y0:y1, x0:x1]]
        zd = float(np.median(dz)) if dz.size else 0.0
        # mean and (population) std of Lab over the mask in OpenCV's C loop: numpy's mean/std per region cost
        # as much as the resizes
        mean, std = cv2.meanStdDev(lab[y0:y1, x0:x1], mask=m.view(np.uint8))
        geo[i] = (
            cx / w - 0.5,
            cy / h - 0.5,
            bw / w,
            bh / h,
            np.log(max(r.area, 1) / (h * w)) / 5.0,
            zd / 4.0,
            bw / w * zd,
            bh / h * zd,
            *(mean[:, 0] / 50.0),
            *(std[:, 0] / 25.0),
        )
    return crops, geo


def build_model(dim: int = 384, width: int = 32, crop: int = 32):
    """The region encoder: a 4-level CNN over the crop + an MLP over the features → unit vector in R^dim."""
    import torch
    from torch import nn

    class RegionEncoder(nn.Module):
        def __init__(self) -> None:
            super().__init__()
            self.config = {"dim": dim, "width": width, "crop": crop, "geo_dim": GEO_DIM,
                           "feature_version": FEATURE_VERSION}
            c = width

            def block(i, o, s):
                return nn.Sequential(nn.Conv2d(i, o, 3, s, 1, bias=False), nn.BatchNorm2d(o), nn.ReLU(inplace=True))

            self.cnn = nn.Sequential(block(4, c, 1), block(c, 2 * c, 2), block(2 * c, 4 * c, 2),
                                     block(4 * c, 4 * c, 2), nn.AdaptiveAvgPool2d(1), nn.Flatten())
            self.geo = nn.Sequential(nn.Linear(GEO_DIM, 64), nn.ReLU(inplace=True))
            self.head = nn.Sequential(nn.Linear(4 * c + 64, 256), nn.ReLU(inplace=True), nn.Linear(256, dim))
            # ViLD's learned background embedding: proposals that are no object score against it.
            self.background = nn.Parameter(torch.randn(dim) * 0.05)
            self.logit_scale = nn.Parameter(torch.tensor(np.log(1 / 0.07), dtype=torch.float32))

        def forward(self, crops, geo):
            f = torch.cat([self.cnn(crops), self.geo(geo)], dim=1)
            return nn.functional.normalize(self.head(f), dim=-1)

    return RegionEncoder()


def for_inference(model):
    """A copy of ``model`` for CPU inference: each Conv-BatchNorm-ReLU block fused into one convolution (exact up to
    float rounding; BatchNorm in eval mode is an affine map per channel) and the weights in channels-last layout,
    which oneDNN's CPU convolutions prefer. Together about 1.2× faster on 2 cores
    (``benchmarks/bench_vild.py``); the result is for forward passes only: train the unfused model."""
    import copy

    import torch

    fused = copy.deepcopy(model).eval()
    blocks = [[f"{i}.0", f"{i}.1", f"{i}.2"] for i, m in enumerate(fused.cnn) if isinstance(m, torch.nn.Sequential)]
    torch.ao.quantization.fuse_modules(fused.cnn, blocks, inplace=True)
    return fused.to(memory_format=torch.channels_last)


def save(model, path, text_cache: dict | None = None, metadata: dict | None = None) -> None:
    """Write the weights, architecture config, text-embedding cache and metadata to ``path``."""
    import torch

    torch.save(
        {
            "config": dict(model.config),
            "state_dict": {k: v.detach().cpu() for k, v in model.state_dict().items()},
            "text_cache": {k: torch.as_tensor(np.asarray(v, np.float32)) for k, v in (text_cache or {}).items()},
            "metadata": dict(metadata or {}),
        },
        path,
    )


def load(path, device: str = "cpu"):
    """(model in eval mode, text cache {expression: np.ndarray}, metadata) from a file written by :func:`save`."""
    import torch

    try:
        blob = torch.load(path, map_location=device, weights_only=True)
    except FileNotFoundError:
        raise ValueError(f"ViLD region-encoder weights {str(path)!r} do not exist; detector.weights=null uses the "
                         "shipped ones") from None
    except Exception as e:  # torch raises many types for truncated or foreign files
        raise ValueError(
            f"cannot read ViLD region-encoder weights {str(path)!r} ({type(e).__name__}: "
            f"{str(e).splitlines()[0][:200] if str(e) else ''}); the file is corrupt or not a torch checkpoint: "
            "retrain it (`python -m lcom_plugins.detectors.vild.train`) or use the shipped weights (detector.weights=null)"
        ) from None
    if not isinstance(blob, dict) or "config" not in blob or "state_dict" not in blob:
        raise ValueError(f"{str(path)!r} is not an lcom ViLD region-encoder file (no config / state_dict)")
    cfg = blob["config"]
    if cfg.get("feature_version") != FEATURE_VERSION:
        raise ValueError(
            f"{path}: region-encoder features v{cfg.get('feature_version')} do not match this code's "
            f"v{FEATURE_VERSION}; retrain with `python -m lcom_plugins.detectors.vild.train`"
        )
    model = build_model(cfg["dim"], cfg["width"], cfg["crop"])
    model.load_state_dict(blob["state_dict"])
    model.eval().to(device)
    cache = {k: v.numpy() for k, v in blob.get("text_cache", {}).items()}
    return model, cache, blob.get("metadata", {})
