"""Pictures of household scenes: an overview, the robot's RGB / depth / segmentation, the top-down map.

    python -m lcom_plugins.environments.household.preview --out DIR [--suite paper --task 0]
    python -m lcom_plugins.environments.household.preview --out DIR --scene scene.json

Writes ``overview.png``, ``view.png`` (RGB | depth | instances of the start
view, the target outlined) and ``map.png`` (top-down, target ringed) per task.
"""

from __future__ import annotations

import argparse
import os
from typing import Sequence

import numpy as np


def colourise_depth(depth: np.ndarray, max_depth: float = 6.0) -> np.ndarray:
    """Depth (m) → RGB uint8, near bright, far dark; no-hit black."""
    import matplotlib

    d = np.clip(depth / max_depth, 0, 1)
    rgb = matplotlib.colormaps["viridis"](1.0 - d)[..., :3]
    rgb[depth <= 0] = 0
    return (rgb * 255).astype(np.uint8)


def colourise_segmentation(seg: np.ndarray, highlight: int | None = None) -> np.ndarray:
    """Instance ids → distinct colours (background grey); ``highlight`` drawn white."""
    rng = np.random.default_rng(7)
    lut = rng.integers(40, 255, size=(2048, 3)).astype(np.uint8)
    out = lut[np.mod(seg, 2048)]
    out[seg < 0] = (60, 60, 60)
    if highlight is not None:
        out[seg == highlight] = (255, 255, 255)
    return out


def best_view(task, env, min_dist: float = 1.5):
    """The free pose, at least ``min_dist`` m from the target, whose view shows most target pixels."""
    from lcom.api import FREE, Pose

    scene, tid = task.scene, task.info["target_index"]
    o = scene.objects[tid]
    best, best_n = task.start, -1
    res = scene.resolution
    for y, x in np.argwhere(scene.gridmap.cells == FREE):
        if np.hypot((x + 0.5) * res - o.pos[0], (y + 0.5) * res - o.pos[1]) < min_dist:
            continue
        for t in range(4):
            p = Pose(int(x), int(y), t)
            n = int((env.observe(p).segmentation == tid).sum())
            if n > best_n:
                best, best_n = p, n
    return best


def task_pictures(task, env, out_dir: str, stem: str, best: bool = False) -> list[str]:
    """Write the pictures of one task (from the start pose, or with ``best`` the best view); returns paths."""
    import matplotlib.pyplot as plt

    from .render import overview_camera
    from .topdown import topdown_image

    scene = task.scene
    env.reset(task)
    r = env.renderer
    rgb, _, _ = r.render(overview_camera(scene))
    paths = []
    p = os.path.join(out_dir, f"{stem}-overview.png")
    plt.imsave(p, rgb)
    paths.append(p)
    tid = task.info.get("target_index")
    pose = best_view(task, env) if best and tid is not None else task.start
    f = env.observe(pose)
    view = np.concatenate([f.rgb, colourise_depth(f.depth), colourise_segmentation(f.segmentation, tid)], 1)
    p = os.path.join(out_dir, f"{stem}-view.png")
    fig = plt.figure(figsize=(view.shape[1] / 100, view.shape[0] / 100 + 0.35), dpi=100)
    ax = fig.add_axes([0, 0, 1, view.shape[0] / (view.shape[0] + 35)])
    ax.imshow(view)
    ax.axis("off")
    fig.suptitle(f'"{task.language}"  (pose {tuple(pose)}, target cell {task.target_cell})', fontsize=9,
                 y=0.99)
    fig.savefig(p)
    plt.close(fig)
    paths.append(p)
    p = os.path.join(out_dir, f"{stem}-map.png")
    plt.imsave(p, topdown_image(scene, 16 if scene.width <= 32 else 6, highlight=[tid] if tid is not None else []))
    paths.append(p)
    return paths


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m lcom_plugins.environments.household.preview")
    ap.add_argument("--out", required=True)
    ap.add_argument("--suite", default="paper")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--task", type=int, nargs="*", default=[0])
    ap.add_argument("--scene", help="a scene JSON file instead of a suite")
    ap.add_argument("--width", type=int, default=320)
    ap.add_argument("--height", type=int, default=240)
    ap.add_argument("--best-view", action="store_true", help="render from the pose that sees the target best")
    a = ap.parse_args(argv)
    from .env import HouseholdEnv

    os.makedirs(a.out, exist_ok=True)
    env = HouseholdEnv(suite=a.suite, scene_files=[a.scene] if a.scene else None, width=a.width, height=a.height)
    tasks = env.tasks(None if a.scene else max(a.task) + 1, a.seed)
    for i in (range(len(tasks)) if a.scene else a.task):
        for p in task_pictures(tasks[i], env, a.out, f"{a.suite if not a.scene else 'scene'}-{i}", a.best_view):
            print(p)
    env.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
