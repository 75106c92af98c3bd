"""Ground-truth masks of a split's positives: exact-cell rate, old projection (centroid pixel at mean depth) vs new.

Usage: python benchmarks/localisation_gt.py SPLIT [DATA]   (DATA defaults to data/household_large)
"""

import sys

import numpy as np

from lcom.detect.detection_data import camera_of, load_split
from lcom.model.projection import RESOLUTION, mask_to_point

split = sys.argv[1]
data = sys.argv[2] if len(sys.argv) > 2 else "data/household_large"
d = load_split(data, split, ("depth", "mask", "positive", "K", "T_world_cam", "target_xyz"))
H, W = d["mask"].shape[1:]


def old(m, dep, cam):
    valid = m & np.isfinite(dep) & (dep > 0)
    vs, us = np.nonzero(valid)
    return cam.backproject(us.mean(), vs.mean(), dep[valid].mean())


for name, f in (("old", old), ("new", mask_to_point)):
    n = h = e = 0
    for i in np.flatnonzero(d["positive"]):
        cam = camera_of(d["K"][i], d["T_world_cam"][i], H, W)
        p = f(d["mask"][i], d["depth"][i].astype(np.float32), cam)
        n += 1
        if p is None:  # no valid depth under the mask: a miss
            continue
        dx = np.floor(p[0] / RESOLUTION) - np.floor(d["target_xyz"][i, 0] / RESOLUTION)
        dy = np.floor(p[1] / RESOLUTION) - np.floor(d["target_xyz"][i, 1] / RESOLUTION)
        hit = np.hypot(dx, dy) <= 1.5
        h += hit
        e += hit and dx == 0 and dy == 0
    print(f"{split} GT masks {name}: positives {n} hits {h} exact/hit {e / h:.3f}")
