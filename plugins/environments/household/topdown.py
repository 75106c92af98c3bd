"""The top-down picture of a household scene (walls, furniture, objects), for previews and episode pictures."""

from __future__ import annotations

from typing import Sequence

import numpy as np

from lcom.api import WALL

from . import objects as lib
from .scene import Scene


def topdown_image(scene: Scene, px_per_cell: int = 16, objects: bool = True,
                  highlight: Sequence[int] = ()) -> np.ndarray:
    """A top-down RGB map (uint8, north up) for plots: walls dark, furniture in its colour, objects as dots.

    ``highlight``: object indices drawn with a ring (e.g. the target).
    Row 0 of the image is the northern edge (y = height − 1).
    """
    k = px_per_cell
    H, W = scene.height, scene.width
    img = np.zeros((H * k, W * k, 3), dtype=np.float32)
    cells = scene.gridmap.cells
    for r in scene.rooms:
        img[(H - 1 - r.y1) * k:(H - r.y0) * k, r.x0 * k:(r.x1 + 1) * k] = np.array(r.floor_rgb1) * 0.9 + 0.1
    walls = np.repeat(np.repeat(cells[::-1] == WALL, k, 0), k, 1)
    img[walls] = (0.2, 0.2, 0.22)
    for f in scene.furniture:
        ys, ye = (H - (f.y + f.h)) * k, (H - f.y) * k
        xs, xe = f.x * k, (f.x + f.w) * k
        img[ys:ye, xs:xe] = np.array(f.rgb) * 0.8
        img[ys + 1:ye - 1, xs + 1:xe - 1] = np.array(f.rgb)
    if objects:
        yy, xx = np.mgrid[0:H * k, 0:W * k]
        for i, o in enumerate(scene.objects):
            u = o.pos[0] / scene.resolution * k
            v = (H - o.pos[1] / scene.resolution) * k
            rad = max(2.5, o.radius / scene.resolution * k * 0.8)
            d2 = (xx - u) ** 2 + (yy - v) ** 2
            if i in highlight:
                img[(d2 <= (rad + 4) ** 2) & (d2 >= (rad + 2) ** 2)] = (1.0, 0.0, 1.0)
            img[d2 <= (rad + 1) ** 2] = (0, 0, 0)
            img[d2 <= rad ** 2] = lib.COLOURS[o.colour]
    return (np.clip(img, 0, 1) * 255).astype(np.uint8)
