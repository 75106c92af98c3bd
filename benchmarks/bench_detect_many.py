"""One Look of several targets: ``detect_many`` (one image, N expressions) vs N ``detect`` calls, for hu and vild.

    python benchmarks/bench_detect_many.py [--expressions 3] [--repeats 5] [--threads 1] [--detectors hu vild]

Frames: the four rendered test layouts of ``tests/detectors/vild_scenes.py``
(320×240, four objects each, seen from one pose), with the shipped weights
of each detector. Per Look, in this run, interleaved (median and p90 over
frames × repeats, ms): N ``detect`` calls (the baseline), one
``detect_many`` of the same N expressions, and their ratio. Every
``detect_many`` answer is checked to equal the N calls' (masks, cells,
confidences) before it is timed. Text embeddings are warmed first: a search
repeats its expressions at every look.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

EXPRESSIONS = ("the red ball", "the blue shoe", "the brown box", "the pink teddy bear")


def frames():
    sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests", "detectors"))
    from vild_scenes import POSE, render_layouts

    from lcom.model.fan import FanParams, FanTable
    from lcom.model.grid import GridMap
    from lcom.model.noise import NoiseParams
    from lcom.model.problem import SearchProblem
    from lcom.plugin.interfaces import Frame

    grid = GridMap(np.zeros((16, 16), np.int8), 0.25)
    problem = SearchProblem(grid, FanTable(grid, FanParams(90.0, 0.5, 4.0)), NoiseParams(0.5, 0.6, 0.9))
    return [Frame(pose=POSE, rgb=rgb, depth=depth.astype(np.float32), camera=cam)
            for rgb, depth, _, cam, _ in render_layouts()], problem


def build(name: str, threads: int):
    if name == "hu":
        from lcom_plugins.detectors.hu import HuDetector

        return HuDetector(num_threads=threads)
    from lcom_plugins.detectors.vild.detector import VildDetector

    return VildDetector(num_threads=threads)


def same(a, b) -> bool:
    return all(x.cell == y.cell and x.confidence == y.confidence and np.array_equal(x.mask, y.mask)
               for x, y in zip(a, b)) and len(a) == len(b)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--expressions", type=int, default=3, help="expressions per Look (1-4)")
    p.add_argument("--repeats", type=int, default=5, help="timed Looks per frame")
    p.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    p.add_argument("--detectors", nargs="+", default=["hu", "vild"], choices=["hu", "vild"])
    a = p.parse_args(argv)
    if not 1 <= a.expressions <= len(EXPRESSIONS):
        p.error(f"--expressions {a.expressions}: give 1-{len(EXPRESSIONS)}")
    exprs = list(EXPRESSIONS[:a.expressions])
    fs, problem = frames()
    print(f"{len(fs)} frames 320x240, {a.expressions} expressions a Look, {a.repeats} repeats, "
          f"{a.threads} torch thread(s)")
    print(f"{'detector':<8} {'N detect calls ms':>18} {'p90':>7} {'detect_many ms':>15} {'p90':>7} {'ratio':>7}")
    for name in a.detectors:
        det = build(name, a.threads)
        for f in fs:  # warm: text embeddings cached, first-call allocations done; and the answers agree
            if not same(det.detect_many(f, exprs, problem), [det.detect(f, e, problem) for e in exprs]):
                print(f"{name}: detect_many differs from {a.expressions} detect calls", file=sys.stderr)
                return 1
        loop, many = [], []
        for _ in range(a.repeats):
            for f in fs:
                t0 = time.perf_counter()
                for e in exprs:
                    det.detect(f, e, problem)
                t1 = time.perf_counter()
                det.detect_many(f, exprs, problem)
                t2 = time.perf_counter()
                loop.append((t1 - t0) * 1000)
                many.append((t2 - t1) * 1000)
        loop, many = np.array(loop), np.array(many)
        print(f"{name:<8} {np.median(loop):18.1f} {np.percentile(loop, 90):7.1f} {np.median(many):15.1f} "
              f"{np.percentile(many, 90):7.1f} {np.median(many) / np.median(loop):7.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
