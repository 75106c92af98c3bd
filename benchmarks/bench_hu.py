"""Inference time of detector=hu at the simulator's default resolution (320×240).

    python benchmarks/bench_hu.py [--checkpoint PATH] [--threads 2] [--frames 50]

Prints ms/frame, in one run, of:
  * ``segment``: HuDetector.segment (cached sentence embedding, network, mask, component, confidence head)
  * ``network``: the network's forward pass alone
  * ``uncached``: the baseline — the same segment with the expression re-embedded by MiniLM at
    every frame, which the detector's per-expression cache avoids (a search repeats one expression)
  * ``matmul``: a fixed 512×512 float32 matmul, a yardstick of how busy the
    shared CPU was during this run
Target: segment ≤ 20 ms/frame on 2 CPU cores.
"""

from __future__ import annotations

import argparse
import statistics
import time


def _time(fn, frames: int, warmup: int = 5) -> float:
    for _ in range(warmup):
        fn()
    ts = []
    for _ in range(frames):
        t = time.perf_counter()
        fn()
        ts.append((time.perf_counter() - t) * 1000)
    return statistics.median(ts)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--checkpoint", default=None)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--frames", type=int, default=50)
    p.add_argument("--width", type=int, default=320)
    p.add_argument("--height", type=int, default=240)
    a = p.parse_args()

    import numpy as np
    import torch

    from lcom_plugins.detectors.hu import HuDetector
    from lcom_plugins.detectors.hu.model import images_to_tensor

    torch.set_num_threads(a.threads)
    det = HuDetector(checkpoint=a.checkpoint)
    m = det.model
    rng = np.random.default_rng(0)
    rgb = rng.integers(0, 255, (a.height, a.width, 3), dtype=np.uint8)
    depth = np.full((a.height, a.width), 2.0, np.float32)
    expr = "find the red mug on the table on your left"
    x = images_to_tensor(rgb[None])
    text = torch.from_numpy(det.text_embedding(expr))

    def uncached():
        det._text.clear()
        return det.segment(rgb, depth, expr)

    with torch.inference_mode():
        A = torch.rand(512, 512)
        res = {
            "matmul": _time(lambda: A @ A, a.frames),
            "uncached": _time(uncached, a.frames),
            "network": _time(lambda: m(x, text), a.frames),
            "segment": _time(lambda: det.segment(rgb, depth, expr), a.frames),
        }
    n_params = sum(p.numel() for p in m.parameters())
    print(f"detector=hu {a.width}x{a.height}, {a.threads} threads, {n_params} parameters, checkpoint {det.path.name}")
    for k, v in res.items():
        print(f"  {k:<8} {v:7.2f} ms/frame (median of {a.frames})")
    print(f"  uncached / segment = {res['uncached'] / res['segment']:.2f}x;  segment target 20 ms: "
          f"{'met' if res['segment'] <= 20 else 'NOT met'}")


if __name__ == "__main__":
    main()
