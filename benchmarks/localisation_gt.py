"""Ground-truth masks and boxes of a split's positives: where the projection puts them.

For each positive look, the target's ground-truth mask is projected three ways: ``centroid`` (the centroid
pixel at the mean depth, the projection lcom replaced), ``mask`` (lcom.model.projection, every mask
detector's), and ``box`` (the mask's bounding box cut to its object's depth mode by lcom.api.box_mask, then
the same projection: what a box detector such as detector=owl gives when its box is exact). It prints the
share of hits (within 1.5 cells) that land in the target's own cell.

Usage: python benchmarks/localisation_gt.py SPLIT [DATA]   (DATA defaults to data/household_large)
"""

import sys

import numpy as np

from lcom.api import box_mask
from lcom.detect.detection_data import camera_of, load_split
from lcom.model.projection import RESOLUTION, mask_to_point

split = sys.argv[1]
data = sys.argv[2] if len(sys.argv) > 2 else "data/household_large"
d = load_split(data, split, ("depth", "mask", "positive", "K", "T_world_cam", "target_xyz"))
H, W = d["mask"].shape[1:]


def centroid(m, dep, cam):
    valid = m & np.isfinite(dep) & (dep > 0)
    if not valid.any():
        return None
    vs, us = np.nonzero(valid)
    return cam.backproject(us.mean(), vs.mean(), dep[valid].mean())


def box(m, dep, cam):
    vs, us = np.nonzero(m)
    if not len(vs):
        return None
    return mask_to_point(box_mask((us.min(), vs.min(), us.max() + 1, vs.max() + 1), dep), dep, cam)


for name, f in (("centroid", centroid), ("mask", mask_to_point), ("box", box)):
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
    print(f"{split} ground truth, {name:8s}: positives {n} hits {h} in the target's own cell {e} "
          f"({e / h:.3f} of hits, {e / n:.3f} of positives)")
