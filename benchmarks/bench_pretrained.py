"""Per-frame latency of the pretrained presets at full size, with random weights (the same computation as the
real checkpoints), on a rendered 320×240 household look: one expression, and three expressions in one
``detect_many`` against three single ``detect`` calls.

Presets: ``clipseg`` (CIDAS/clipseg-rd64-refined's shape, 352×352 input), ``owlv2`` (owlv2-base-patch16,
960×960), ``owlvit`` (owlvit-base-patch32, 768×768) and ``vild_clip`` (open_clip ViT-B-32, one crop per
region at two scales). The models are written once under ``--models`` by
``lcom_plugins.detectors.pretrained.random_model``. Runs on CUDA too when a GPU is present (``--device``).

Usage: python benchmarks/bench_pretrained.py [--presets clipseg,owlv2,owlvit,vild_clip] [--reps 5]
       [--device auto|cpu|cuda] [--threads 2] [--models /tmp/lcom-bench-models]
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

EXPRESSIONS = ["the red mug on the table", "the green book", "a blue bowl near the sofa"]


def look():
    """(frame, problem, expression) of a household look whose view holds the target."""
    from lcom.api import FanTable, NoiseParams, SearchProblem, bfs, poses_seeing
    from lcom_plugins.environments.household import HouseholdEnv

    env = HouseholdEnv(suite="smoke", width=320, height=240)
    task = env.tasks(1, 0)[0]
    env.reset(task)
    problem = SearchProblem(task.grid, FanTable(task.grid), NoiseParams(0.5, 0.6, 0.9))
    dist, _ = bfs(task.grid, task.start)
    seeing = [int(i) for i in poses_seeing(problem.fan, task.target_cell) if dist[int(i)] >= 0]
    frame = env.observe(problem.fan.pose_of(min(seeing, key=lambda i: dist[i])))
    env.close()
    return frame, problem, task.language


def detector(preset: str, models: Path, device: str):
    if preset == "vild_clip":
        from lcom_plugins.detectors.vild.detector import VildDetector

        return VildDetector(backend="open_clip", model="ViT-B-32", pretrained=None, device=device, num_threads=0)
    from lcom_plugins.detectors.pretrained import ClipSegDetector, OwlDetector, random_model

    folder = models / f"{preset}-full"
    if not (folder / "config.json").is_file():
        random_model.write(preset, folder, size="full")
    if preset == "clipseg":
        return ClipSegDetector(model=str(folder), device=device)
    return OwlDetector(model=str(folder), variant=preset, device=device)


def timed(fn, device: str) -> float:
    """Seconds of one call of ``fn`` (CUDA synchronised)."""
    import torch

    if device.startswith("cuda"):
        torch.cuda.synchronize()
    t = time.perf_counter()
    fn()
    if device.startswith("cuda"):
        torch.cuda.synchronize()
    return time.perf_counter() - t


def measure(det, frame, problem, language, reps: int, device: str) -> tuple[float, float, float, float]:
    """Medians of (one detect, three single detects, one detect_many of three) and of the ratio many / singles,
    each rep timing the three one after another, so that a ratio compares calls under the same load."""
    one, singles, many, ratio = [], [], [], []
    det.detect_many(frame, EXPRESSIONS, problem)  # warm-up
    for _ in range(reps):
        one.append(timed(lambda: det.detect(frame, language, problem), device))
        singles.append(timed(lambda: [det.detect(frame, e, problem) for e in EXPRESSIONS], device))
        many.append(timed(lambda: det.detect_many(frame, EXPRESSIONS, problem), device))
        ratio.append(many[-1] / singles[-1])
    return tuple(statistics.median(x) for x in (one, singles, many, ratio))


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--presets", default="clipseg,owlv2,owlvit,vild_clip")
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--device", default="auto")
    ap.add_argument("--threads", type=int, default=2, help="torch CPU threads")
    ap.add_argument("--models", default="/tmp/lcom-bench-models")
    a = ap.parse_args(argv)
    frame, problem, language = look()  # render before torch / transformers load (lcom.api.hide_triton)
    import torch

    from lcom.api import resolve_device

    torch.set_num_threads(a.threads)
    device = resolve_device(a.device)
    where = torch.cuda.get_device_name() if device.startswith("cuda") else f"CPU, {a.threads} threads"
    print(f"device: {where}; frame 320x240; medians of {a.reps} reps after a warm-up (ratio: per rep)")
    print(f"{'preset':10s} {'params':>8s} {'1 expr ms':>10s} {'3 singles ms':>13s} {'detect_many(3) ms':>18s} "
          f"{'ratio':>6s}")
    for preset in a.presets.split(","):
        det = detector(preset, Path(a.models), device)
        net = det.model if hasattr(det, "model") else det.backend.model
        params = sum(p.numel() for p in net.parameters()) / 1e6
        one, singles, many, ratio = measure(det, frame, problem, language, a.reps, device)
        got = det.detect_many(frame, EXPRESSIONS, problem)
        assert all(np.isfinite(d.confidence) for d in got)
        print(f"{preset:10s} {params:7.1f}M {one * 1e3:10.1f} {singles * 1e3:13.1f} {many * 1e3:18.1f} "
              f"{ratio:6.2f}", flush=True)


if __name__ == "__main__":
    main()
