"""Run a detector on a split's positives; save its masks (packed) to runs/loc/masks_<det>_<split>.npz.

Usage: python benchmarks/localisation_dump_masks.py hu val  (then benchmarks/localisation_candidates.py val)
"""

import os
import sys

import numpy as np

from lcom.detect.detection_data import iter_samples
from lcom.run.config import compose
from lcom.tools.stats import build_detector

name, split = sys.argv[1], sys.argv[2]
det = build_detector(compose([f"detector={name}"]).detector)
idx, masks, conf = [], [], []
for s in iter_samples("data/household_large", split):
    if not s.positive:
        continue
    m, c = det.segment(s.rgb, s.depth, s.expression)
    idx.append(s.index)
    masks.append(np.packbits(np.asarray(m, bool)))
    conf.append(c)
os.makedirs("runs/loc", exist_ok=True)
np.savez_compressed(
    f"runs/loc/masks_{name}_{split}.npz", index=np.array(idx), masks=np.array(masks), conf=np.array(conf)
)
print("done", len(idx))
