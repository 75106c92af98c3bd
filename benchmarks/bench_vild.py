"""detector=vild inference time per frame: the offline default vs an open_clip ViT-B-32 baseline.

    python benchmarks/bench_vild.py [--data data/household] [--split test] [--weights NAME] [--frames 40]
                                    [--threads 1 2] [--no-clip]

Frames are the dataset's ``--split`` files (320×240) when they exist, else rendered
test layouts. ``--weights`` names the region encoder (``region_encoder_mixed`` for detector=vild_mixed). Times, per frame (median and p90 over the frames, ms), in this run:

* proposals only (OpenCV);
* the offline default (proposals + region encoder + cached text embedding),
  per torch thread count;
* the baseline: open_clip ViT-B-32 (random init: the cost is the same as
  real weights) on the same proposals, 1× crops only.

Target: offline default ≤ 50 ms a frame on 2 cores.
"""

from __future__ import annotations

import argparse
import glob
import os
import time

import numpy as np


def frames(data: str, n: int, split: str = "test"):
    files = sorted(glob.glob(os.path.join(data, f"{split}-*.npz")))
    out = []
    for f in files:
        with np.load(f) as z:
            rgb, depth, expr = z["rgb"], z["depth"], z["expression"]
        for i in range(len(rgb)):
            out.append((rgb[i], depth[i].astype(np.float32), str(expr[i])))
            if len(out) >= n:
                return out
    if out:
        return out
    import sys

    sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests", "detectors"))
    from vild_scenes import render_layouts

    return [(rgb, depth, "the red ball") for rgb, depth, *_ in render_layouts()]


def timeit(fn, items, warmup: int = 2) -> np.ndarray:
    for it in items[:warmup]:
        fn(*it)
    t = []
    for it in items:
        t0 = time.perf_counter()
        fn(*it)
        t.append((time.perf_counter() - t0) * 1000)
    return np.array(t)


def row(name: str, t: np.ndarray) -> str:
    return f"{name:<44} {np.median(t):8.1f} {np.percentile(t, 90):8.1f}"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--data", default="data/household")
    ap.add_argument("--split", default="test")
    ap.add_argument("--weights", default=None)
    ap.add_argument("--frames", type=int, default=40)
    ap.add_argument("--threads", type=int, nargs="*", default=[1, 2])
    ap.add_argument("--no-clip", action="store_true")
    a = ap.parse_args()
    import torch

    from lcom_plugins.detectors.vild.detector import VildDetector
    from lcom_plugins.detectors.vild.proposals import propose

    items = frames(a.data, a.frames, a.split)
    det = VildDetector(weights=a.weights)
    for _, _, e in items:  # text embeddings are per episode, not per frame: cache them first
        det.backend.encode_text([e])
    n_props = np.mean([len(propose(r, d, det.proposal_config)) for r, d, _ in items])
    print(f"{len(items)} frames {items[0][0].shape[1]}x{items[0][0].shape[0]}, {n_props:.1f} proposals/frame, "
          f"{os.cpu_count()} CPUs")
    print(f"{'':<44} {'median':>8} {'p90':>8}   (ms/frame)")
    print(row("proposals only", timeit(lambda r, d, e: propose(r, d, det.proposal_config), items)))
    for th in a.threads:
        torch.set_num_threads(th)
        print(row(f"offline default (minilm), {th} thread(s)", timeit(det.segment, items)))
    if not a.no_clip:
        torch.set_num_threads(max(a.threads))
        clip = VildDetector(backend="open_clip", model="ViT-B-32", pretrained=None, crop_scales=[1.0],
                            templates=["{}"])
        for _, _, e in items:
            clip.backend.encode_text([e])
        sub = items[: max(5, len(items) // 4)]
        print(row(f"baseline open_clip ViT-B-32, {max(a.threads)} thread(s)", timeit(clip.segment, sub, 1)))


if __name__ == "__main__":
    main()
