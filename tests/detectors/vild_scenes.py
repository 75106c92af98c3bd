"""Rendered test scenes for the ViLD tests: known objects in an empty room, seen from one pose."""

from __future__ import annotations

import numpy as np

from lcom.model.camera import Camera, robot_camera_pose
from lcom.model.grid import Direction, Pose

# (category, colour, size, cell, yaw): spread in front of a camera at (2, 8) facing east.
LAYOUTS = [
    [("ball", "red", "medium", (7, 6), 0), ("shoe", "blue", "medium", (7, 8), 30),
     ("box", "brown", "medium", (7, 10), 0), ("teddy_bear", "pink", "medium", (9, 8), 0)],
    [("mug", "green", "large", (6, 7), 40), ("bottle", "white", "medium", (6, 9), 0),
     ("pillow", "yellow", "medium", (8, 6), 10), ("ball", "blue", "medium", (8, 10), 0)],
    [("vase", "purple", "large", (6, 6), 0), ("box", "red", "medium", (7, 9), 20),
     ("lamp", "white", "medium", (9, 7), 0), ("shoe", "black", "medium", (6, 10), -30)],
    [("ball", "yellow", "medium", (6, 8), 0), ("book", "red", "large", (7, 6), 15),
     ("towel", "blue", "medium", (8, 10), 0), ("plant", "orange", "medium", (9, 8), 0)],
]
POSE = Pose(2, 8, int(Direction.E))


def empty_room(objects, n: int = 16):
    from lcom_plugins.environments.household.scene import Scene

    rows = ["#" * n] + ["#" + "." * (n - 2) + "#"] * (n - 2) + ["#" * n]
    objs = [{"category": c, "colour": col, "size": s, "cell": [x, y], "pos": [(x + 0.5) * 0.25, (y + 0.5) * 0.25, 0.0],
             "yaw": float(yaw), "support": "floor", "room": 0} for c, col, s, (x, y), yaw in objects]
    return Scene.from_dict({
        "seed": 0, "width": n, "height": n, "resolution": 0.25, "grid": rows,
        "rooms": [{"type": "living_room", "x0": 1, "y0": 1, "x1": n - 2, "y1": n - 2, "floor_rgb1": [0.6, 0.5, 0.4],
                   "floor_rgb2": [0.5, 0.4, 0.3], "floor_texture": "flat", "wall_rgb": [0.9, 0.9, 0.9]}],
        "furniture": [], "objects": objs, "light_dir": [0.2, 0.1, -1.0], "light_diffuse": 0.6, "ambient": 0.3,
    })


def render_layouts(width: int = 320, height: int = 240):
    """[(rgb, depth, seg, camera, objects)] for every layout (seg: object index, −1 elsewhere)."""
    from lcom_plugins.environments.household.render import SceneRenderer

    r = SceneRenderer(width, height, 90.0)
    out = []
    try:
        for objs in LAYOUTS:
            scene = empty_room(objs)
            r.load(scene)
            T = robot_camera_pose(POSE, scene.gridmap, 1.1, 20.0)
            rgb, depth, seg = r.render(T)
            out.append((rgb, depth, seg, Camera(r.intrinsics, T), objs))
    finally:
        r.close()
    return out


def noun(category: str) -> str:
    return category.replace("_", " ")


def iou(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum() / max((a | b).sum(), 1))
