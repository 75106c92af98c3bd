"""ViLD region proposals: they cover rendered objects' ground-truth masks; bad and empty input."""

from __future__ import annotations

import numpy as np
import pytest

from lcom_plugins.detectors.vild.proposals import ProposalConfig, best_iou, propose
from lcom_plugins.detectors.vild.synthetic import render


def test_proposals_cover_synthetic_objects():
    rng = np.random.default_rng(0)
    ious = []
    for _ in range(10):
        f = render(rng)
        regions = propose(f.rgb, f.depth)
        ious += [best_iou(regions, m) for m in f.masks]
    assert np.mean(np.array(ious) > 0.7) >= 0.95


def test_proposals_are_unique_and_well_formed():
    f = render(np.random.default_rng(1))
    regions = propose(f.rgb, f.depth, ProposalConfig(nms_iou=0.8))
    assert regions
    masks = np.stack([r.mask for r in regions]).reshape(len(regions), -1)
    for i, r in enumerate(regions):
        ys, xs = np.nonzero(r.mask)
        assert r.box == (xs.min(), ys.min(), xs.max() + 1, ys.max() + 1)
        assert r.area == r.mask.sum()
        for j in range(i):  # NMS: no two proposals are near duplicates
            inter = (masks[i] & masks[j]).sum()
            assert inter / (masks[i] | masks[j]).sum() <= 0.8


def test_blank_wall_has_no_proposals():
    rgb = np.full((60, 80, 3), 180, np.uint8)
    depth = np.full((60, 80), 2.0, np.float32)
    assert propose(rgb, depth) == []


def test_bad_input_and_config():
    rgb = np.zeros((10, 12, 3), np.uint8)
    with pytest.raises(ValueError, match="depth shape"):
        propose(rgb, np.zeros((10, 11), np.float32))
    with pytest.raises(ValueError, match="uint8"):
        propose(rgb.astype(np.float32), np.zeros((10, 12), np.float32))
    with pytest.raises(ValueError, match="unknown proposal options"):
        ProposalConfig.from_dict({"colour_edges": [1]})
    with pytest.raises(ValueError, match="same length"):
        ProposalConfig.from_dict({"color_edges": [1, 2], "depth_edges": [0.1]})


@pytest.mark.render
def test_proposals_cover_rendered_objects():
    pytest.importorskip("mujoco")
    from vild_scenes import render_layouts

    ious = []
    for rgb, depth, seg, _, objs in render_layouts():
        regions = propose(rgb, depth)
        for i in range(len(objs)):
            m = seg == i
            if m.sum() >= 20:
                ious.append(best_iou(regions, m))
    assert len(ious) >= 12
    # Multi-part objects (a lamp's shade and pole) may be proposed in parts: most, not all.
    assert np.mean(np.array(ious) >= 0.5) >= 0.75, ious
    assert np.median(ious) >= 0.7, ious
