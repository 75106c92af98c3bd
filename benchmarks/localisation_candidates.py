"""Exact-cell rate of hits of candidate projections on GT masks and the dumped hu / vild masks of a split.

Usage: python benchmarks/localisation_candidates.py val  (after benchmarks/localisation_dump_masks.py hu|vild val)
"""

import sys

import numpy as np

from lcom.detect.detection_data import load_split

split = sys.argv[1]
d = load_split("data/household_large", split, ("depth", "mask", "positive", "K", "T_world_cam", "target_xyz"))
H, W = d["mask"].shape[1:]
res = 0.25
vv, uu = np.mgrid[0:H, 0:W]
srcs = {"gt": (np.flatnonzero(d["positive"]), None)}
for n in ("hu", "vild"):
    z = np.load(f"runs/loc/masks_{n}_{split}.npz")
    srcs[n] = (z["index"], np.unpackbits(z["masks"], axis=1)[:, : H * W].reshape(-1, H, W).astype(bool))
offs = (0.0, 0.04, 0.06, 0.08, 0.10)
for n, (index, masks) in srcs.items():
    res_ = {}
    for j, i in enumerate(index):
        m = d["mask"][i] if masks is None else masks[j]
        dep = d["depth"][i].astype(float)
        valid = m & np.isfinite(dep) & (dep > 0)
        if not valid.any():
            continue
        K = d["K"][i].astype(float)
        T = d["T_world_cam"][i].astype(float)
        zz = dep[valid]
        u = uu[valid]
        v = vv[valid]
        pc = np.stack([(u - K[0, 2]) * zz / K[0, 0], (v - K[1, 2]) * zz / K[1, 1], zz], 1)
        pw = pc @ T[:3, :3].T + T[:3, 3]
        ray = pw[:, :2] - T[:2, 3]
        ray /= np.linalg.norm(ray, axis=1, keepdims=True)
        fwd = T[:2, 2] / np.linalg.norm(T[:2, 2])
        for o in offs:
            q = pw[:, :2] + o * ray
            res_.setdefault(("mean_radial", o), []).append((i, *q.mean(0)))
            res_.setdefault(("median_radial", o), []).append((i, *np.median(q, 0)))
            res_.setdefault(("median_fwd", o), []).append((i, *(np.median(pw[:, :2], 0) + o * fwd)))
            c = np.floor(q / res).astype(np.int64)
            key = c[:, 0] * (1 << 20) + c[:, 1]
            vals, inv, cnt = np.unique(key, return_inverse=True, return_counts=True)
            sel = inv == np.argmax(cnt)
            res_.setdefault(("modecell_radial", o), []).append((i, *q[sel].mean(0)))
            # mode-cell among 3x3 neighbourhood sums (smoothed vote)
    print("==", n)
    for (meth, o), rows in sorted(res_.items()):
        a = np.array(rows)
        idx = a[:, 0].astype(int)
        dx = np.floor(a[:, 1] / res) - np.floor(d["target_xyz"][idx, 0] / res)
        dy = np.floor(a[:, 2] / res) - np.floor(d["target_xyz"][idx, 1] / res)
        hit = np.hypot(dx, dy) <= 1.5
        ex = (dx == 0) & (dy == 0)
        print(f"{meth:16s} {o:.2f} hits={hit.sum()} exact/hit={ex[hit].mean():.3f}")
