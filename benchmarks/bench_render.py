"""Household simulator speed: frame time (RGB + depth + segmentation) and scene build time.

    MUJOCO_GL=egl python benchmarks/bench_render.py [--frames 200] [--scenes 8]

Frame time is measured over poses of several ``paper``-style rooms (all four
headings), at 160×120 and at the default 320×240, with and without the
segmentation pass. Scene build = generate the scene from its seed + build the
MJCF + compile it + upload it to the GL context (``SceneRenderer.load``).
Targets: ≤ 7 ms a frame at 160×120, scene build ≤ 200 ms.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

os.environ.setdefault("MUJOCO_GL", "egl")

from lcom.model.camera import robot_camera_pose  # noqa: E402
from lcom.model.grid import FREE, Pose  # noqa: E402
from lcom_plugins.environments.household.generate import generate_scene  # noqa: E402
from lcom_plugins.environments.household.render import SceneRenderer  # noqa: E402


def _poses(scene, k):
    cells = scene.gridmap.cells
    free = [(x, y) for y in range(scene.height) for x in range(scene.width) if cells[y, x] == FREE]
    step = max(1, len(free) // max(1, k // 4))
    return [Pose(x, y, t) for (x, y) in free[::step] for t in range(4)][:k]


def bench_frames(width: int, height: int, scenes, frames: int, segmentation: bool) -> list[float]:
    r = SceneRenderer(width, height, 90.0)
    times = []
    per = max(4, frames // len(scenes))
    for s in scenes:
        r.load(s)
        poses = _poses(s, per)
        r.render(robot_camera_pose(poses[0], s.gridmap, 1.1, 20.0), segmentation)  # warm-up
        for p in poses:
            T = robot_camera_pose(p, s.gridmap, 1.1, 20.0)
            t = time.perf_counter()
            r.render(T, segmentation)
            times.append((time.perf_counter() - t) * 1e3)
    r.close()
    return times


def bench_build(n: int, size: int) -> tuple[list[float], list[float]]:
    r = SceneRenderer(320, 240, 90.0)
    r.load(generate_scene(10_000, size, size))  # warm-up (first GL upload)
    gen, total = [], []
    for i in range(n):
        t0 = time.perf_counter()
        s = generate_scene(20_000 + i, size, size)
        t1 = time.perf_counter()
        r.load(s)
        t2 = time.perf_counter()
        gen.append((t1 - t0) * 1e3)
        total.append((t2 - t0) * 1e3)
    r.close()
    return gen, total


def _fmt(ts: list[float]) -> str:
    ts = sorted(ts)
    p90 = ts[min(len(ts) - 1, max(0, -(-9 * len(ts) // 10) - 1))]
    return f"median {statistics.median(ts):6.2f} ms  mean {statistics.fmean(ts):6.2f}  p90 {p90:6.2f}  (n={len(ts)})"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=200)
    ap.add_argument("--scenes", type=int, default=8)
    a = ap.parse_args()
    scenes = [generate_scene(30_000 + i) for i in range(a.scenes)]
    print(f"household render benchmark (MUJOCO_GL={os.environ['MUJOCO_GL']}, {os.cpu_count()} CPUs, "
          f"load {os.getloadavg()[0]:.2f})")
    for w, h in ((160, 120), (320, 240)):
        print(f"  {w}x{h} RGB+depth+seg : {_fmt(bench_frames(w, h, scenes, a.frames, True))}")
        print(f"  {w}x{h} RGB+depth     : {_fmt(bench_frames(w, h, scenes, a.frames, False))}")
    gen, total = bench_build(a.scenes, 16)
    print(f"  scene build 16x16 (generate+MJCF+compile+upload): {_fmt(total)}; generate only {statistics.median(gen):.2f} ms")
    gen, total = bench_build(max(2, a.scenes // 4), 64)
    print(f"  scene build 64x64 (generate+MJCF+compile+upload): {_fmt(total)}; generate only {statistics.median(gen):.2f} ms")
    big = [generate_scene(40_000 + i, 64, 64) for i in range(2)]
    print(f"  64x64 house 320x240 RGB+depth+seg: {_fmt(bench_frames(320, 240, big, a.frames // 2, True))}")


if __name__ == "__main__":
    main()
