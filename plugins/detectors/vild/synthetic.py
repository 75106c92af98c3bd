"""Synthetic RGB-D frames (shaded coloured shapes on a room-like background).

Used to develop and test the proposals, the region encoder and the training
loop without the household simulator; the shipped weights are trained on the
simulator's dataset (see ``train.py``). Each frame has a floor and a wall
(depth from a tilted plane), a few objects (ellipses and boxes of a named
colour, nearer than the background) and ground-truth instance masks.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

COLOURS = {
    "red": (200, 30, 30),
    "green": (40, 160, 50),
    "blue": (40, 60, 200),
    "yellow": (220, 200, 40),
    "white": (230, 230, 230),
    "black": (25, 25, 25),
    "orange": (235, 130, 30),
    "purple": (130, 50, 160),
}
SHAPES = ("ball", "box", "mug", "bottle")


@dataclass
class SyntheticFrame:
    rgb: np.ndarray
    depth: np.ndarray
    masks: list  # bool H×W per object
    labels: list  # (colour, shape) per object


def render(rng: np.random.Generator, h: int = 120, w: int = 160, n_objects: int = 4) -> SyntheticFrame:
    """One frame with ``n_objects`` non-overlapping objects of distinct (colour, shape)."""
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    horizon = int(h * rng.uniform(0.3, 0.5))
    wall = np.array(rng.integers(120, 200, 3), np.float32)
    floor = np.array(rng.integers(60, 140, 3), np.float32)
    rgb = np.where((yy < horizon)[..., None], wall, floor) * (0.85 + 0.15 * (xx / w))[..., None]
    depth = np.where(yy < horizon, 4.0, 4.0 * horizon / np.maximum(yy, horizon) * 1.0).astype(np.float32)
    depth = np.maximum(depth, 0.8)
    occupied = np.zeros((h, w), bool)
    masks, labels = [], []
    combos = [(c, s) for c in COLOURS for s in SHAPES]
    for k in rng.permutation(len(combos))[: n_objects * 3]:
        if len(masks) == n_objects:
            break
        colour, shape = combos[k]
        size = int(rng.integers(6, 22))
        cx, cy = int(rng.integers(size, w - size)), int(rng.integers(max(horizon, size), h - size))
        m = np.zeros((h, w), np.uint8)
        if shape == "ball":
            cv2.circle(m, (cx, cy), size // 2, 1, -1)
        elif shape == "box":
            cv2.rectangle(m, (cx - size // 2, cy - size // 2), (cx + size // 2, cy + size // 2), 1, -1)
        elif shape == "mug":
            cv2.rectangle(m, (cx - size // 2, cy - size // 2), (cx + size // 3, cy + size // 2), 1, -1)
            cv2.circle(m, (cx + size // 2, cy), max(size // 5, 2), 1, 2)
        else:
            cv2.rectangle(m, (cx - size // 5, cy - size), (cx + size // 5, cy + size // 2), 1, -1)
        m = m.astype(bool)
        if (m & cv2.dilate(occupied.astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool)).any():
            continue
        occupied |= m
        shade = (0.75 + 0.25 * np.cos((xx - cx) / max(size, 1)))[..., None]
        rgb = np.where(m[..., None], np.array(COLOURS[colour], np.float32) * shade, rgb)
        depth = np.where(m, depth[cy, cx] - 0.1, depth)
        masks.append(m)
        labels.append((colour, shape))
    rgb = np.clip(rgb + rng.normal(0, 2.0, rgb.shape), 0, 255).astype(np.uint8)
    return SyntheticFrame(rgb, depth.astype(np.float32), masks, labels)
