"""Inference time of detector=hu at the simulator's default resolution (320×240).

    python benchmarks/bench_hu.py [--checkpoint PATH] [--threads 2] [--frames 50]

Prints ms/frame, in one run, of:
  * ``segment``: HuDetector.segment (tokenise, network, mask, component, confidence)
  * ``network``: the network's forward pass alone
  * ``tiled``: the baseline — the same network with Hu et al.'s fusion written
    literally, the text vector tiled over the feature map and concatenated
    (identical output, checked), which our split fusion avoids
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
    import torch.nn.functional as F

    from lcom_plugins.detectors.hu import HuDetector
    from lcom_plugins.detectors.hu.model import coordinate_channels, images_to_tensor, pad_tokens

    torch.set_num_threads(a.threads)
    det = HuDetector(checkpoint=a.checkpoint)
    m = det.model
    rng = np.random.default_rng(0)
    rgb = rng.integers(0, 255, (a.height, a.width, 3), dtype=np.uint8)
    depth = np.full((a.height, a.width), 2.0, np.float32)
    expr = "find the red mug on the table on your left"
    x = images_to_tensor(rgb[None])
    tok, lengths = pad_tokens([det.tokens(expr)])

    def tiled():
        v = F.normalize(m.encode_image(x), dim=1)
        t = F.normalize(m.encode_text(tok, lengths), dim=1)
        b, _, fh, fw = v.shape
        parts = [v, coordinate_channels(fh, fw).expand(b, -1, -1, -1)]
        if m.cfg.fusion == "concat_mul":
            parts.append(v * m.text_to_visual(t)[:, :, None, None])
        cat = torch.cat([parts[0], t[:, :, None, None].expand(-1, -1, fh, fw), *parts[1:]], 1)
        wp = m.fuse_pixel.weight
        w = torch.cat([wp[:, : v.shape[1]], m.fuse_text.weight[:, :, None, None], wp[:, v.shape[1]:]], 1)
        hidden = F.conv2d(cat, w, m.fuse_pixel.bias)
        s = m.score(F.relu(hidden))
        return F.interpolate(s, size=(a.height, a.width), mode="bilinear", align_corners=False)[:, 0]

    with torch.inference_mode():
        torch.testing.assert_close(tiled(), m(x, tok, lengths), rtol=1e-4, atol=1e-4)
        A = torch.rand(512, 512)
        res = {
            "matmul": _time(lambda: A @ A, a.frames),
            "tiled": _time(tiled, a.frames),
            "network": _time(lambda: m(x, tok, lengths), a.frames),
            "segment": _time(lambda: det.segment(rgb, depth, expr), a.frames),
        }
    n_params = sum(p.numel() for p in m.parameters())
    print(f"detector=hu {a.width}x{a.height}, {a.threads} threads, {n_params} parameters, checkpoint {det.path.name}")
    for k, v in res.items():
        print(f"  {k:<8} {v:7.2f} ms/frame (median of {a.frames})")
    print(f"  tiled / network = {res['tiled'] / res['network']:.2f}x;  segment target 20 ms: "
          f"{'met' if res['segment'] <= 20 else 'NOT met'}")


if __name__ == "__main__":
    main()
