"""Tiny synthetic referring-expression data: coloured blocks and balls on grey.

For tests and smoke runs of the training and statistics commands without a
renderer. Like the household dataset, a sample also carries its instance
segmentation and the list of visible objects with their expressions. Samples are geometrically consistent: a pinhole camera at a known
pose, objects at known world points, metric depth, so that the core's
projection recovers each target's cell. Written in the
:mod:`lcom.detect.detection_data` shard format.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from lcom.api import Camera, GridMap, Intrinsics, Pose, robot_camera_pose

COLOURS = {"red": (200, 30, 30), "green": (30, 170, 40), "blue": (40, 60, 210), "yellow": (220, 200, 30)}
SHAPES = ("block", "ball")
RESOLUTION = 0.25


def camera(width: int = 64, height: int = 48, hfov: float = 90.0) -> Camera:
    """The camera of every synthetic sample: at cell (8, 0) of a 16×16 grid, facing north, level."""
    grid = GridMap(np.zeros((16, 16), dtype=np.int8), RESOLUTION)
    return Camera(Intrinsics.from_fov(width, height, hfov),
                  robot_camera_pose(Pose(8, 0, 0), grid, height=0.5, pitch_deg=0.0))


def render(cam: Camera, objects: list[dict], rng: np.random.Generator):
    """RGB, depth and one mask per object; objects: {xyz, colour, shape, radius_px}."""
    k = cam.intrinsics
    rgb = np.full((k.height, k.width, 3), 128, np.uint8)
    rgb = np.clip(rgb.astype(int) + rng.integers(-12, 13, rgb.shape), 0, 255).astype(np.uint8)
    depth = np.full((k.height, k.width), 6.0, np.float32)
    masks = []
    vv, uu = np.mgrid[0 : k.height, 0 : k.width]
    for o in sorted(objects, key=lambda o: -cam.project(o["xyz"])[2]):  # far first: near ones occlude
        u, v, z = cam.project(o["xyz"])
        r = o["radius_px"]
        if o["shape"] == "ball":
            m = (uu - u) ** 2 + (vv - v) ** 2 <= r * r
        else:
            m = (np.abs(uu - u) <= r) & (np.abs(vv - v) <= r)
        rgb[m] = COLOURS[o["colour"]]
        depth[m] = z
        for prev in masks:
            prev &= ~m
        masks.append(m)
    return rgb, depth, masks


def make_samples(n: int, seed: int, width: int = 64, height: int = 48, negatives: float = 0.5) -> dict:
    """``n`` samples as a dict of arrays in the shard format."""
    rng = np.random.default_rng(seed)
    cam = camera(width, height)
    kinds = [(c, s) for c in COLOURS for s in SHAPES]
    out = {k: [] for k in ("rgb", "depth", "mask", "positive", "expression", "K", "T_world_cam", "target_xyz",
                           "segmentation", "objects", "target_id")}
    for _ in range(n):
        chosen = [kinds[i] for i in rng.choice(len(kinds), size=int(rng.integers(1, 4)), replace=False)]
        objects = []
        for j, (c, s) in enumerate(chosen):
            # well-separated columns of the image, 1–3 m ahead
            x = 2.125 + (j - 1) * 0.75 + rng.uniform(-0.1, 0.1)
            y = 0.125 + rng.uniform(1.0, 3.0)
            objects.append({"xyz": np.array([x, y, 0.5]), "colour": c, "shape": s,
                            "radius_px": int(rng.integers(2, 5))})
        rgb, depth, masks = render(cam, objects, rng)
        positive = rng.random() >= negatives
        if positive:
            t = int(rng.integers(len(objects)))
            c, s = chosen[t]
            mask, xyz = masks[t], objects[t]["xyz"]
        else:
            t = -1
            c, s = [kk for kk in kinds if kk not in chosen][int(rng.integers(len(kinds) - len(chosen)))]
            mask, xyz = np.zeros((height, width), bool), np.array([np.nan, np.nan, np.nan])
        seg = np.full((height, width), -1, np.int16)
        for j, m in enumerate(masks):
            seg[m] = j
        visible = [{"id": j, "category": kk[1], "colour": kk[0], "size": "medium",
                    "expression": f"the {kk[0]} {kk[1]}", "pixels": int(m.sum())}
                   for j, (kk, m) in enumerate(zip(chosen, masks)) if m.any()]
        out["segmentation"].append(seg)
        out["objects"].append(json.dumps(visible))
        out["target_id"].append(t)
        out["rgb"].append(rgb)
        out["depth"].append(depth.astype(np.float16))
        out["mask"].append(mask)
        out["positive"].append(positive)
        out["expression"].append(f"the {c} {s}")
        out["K"].append(cam.intrinsics.K)
        out["T_world_cam"].append(cam.T_world_cam)
        out["target_xyz"].append(xyz)
    return {k: np.array(v, dtype=str) if k in ("expression", "objects") else np.stack(v) for k, v in out.items()}


def write_dataset(root, n_train: int = 64, n_val: int = 16, n_test: int = 16, seed: int = 0, **kw) -> Path:
    """Write ``train/val/test-0000.npz`` and ``manifest.json`` under ``root``."""
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    for i, (split, n) in enumerate((("train", n_train), ("val", n_val), ("test", n_test))):
        if n:
            np.savez_compressed(root / f"{split}-0000.npz", **make_samples(n, seed * 10 + i, **kw))
    (root / "manifest.json").write_text(json.dumps({"source": "lcom_plugins.detectors.hu.synthetic",
                                                    "resolution": RESOLUTION, "seed": seed}))
    return root
