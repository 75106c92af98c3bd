"""detector=vild with the shipped offline weights: picks the described object, NULL rules, conformance."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("torch")

from lcom_plugins.detectors.vild.backends import DEFAULT_WEIGHTS  # noqa: E402
from lcom_plugins.detectors.vild.detector import NO_REGION_CONFIDENCE, VildDetector  # noqa: E402


def test_the_weights_ship_with_the_package():
    assert DEFAULT_WEIGHTS.is_file(), f"{DEFAULT_WEIGHTS} is missing: the package data lost the shipped weights"


@pytest.fixture(scope="module")
def detector():
    return VildDetector(num_threads=1)


@pytest.fixture(scope="module")
def rendered():
    pytest.importorskip("mujoco")
    from vild_scenes import render_layouts

    return render_layouts()


@pytest.mark.render
def test_shipped_weights_pick_the_described_object_among_distractors(detector, rendered):
    from vild_scenes import noun

    hits, n = 0, 0
    for rgb, depth, seg, _, objs in rendered:
        for i, (cat, colour, _, _, _) in enumerate(objs):
            if (seg == i).sum() < 20:
                continue
            for expr in (f"the {colour} {noun(cat)}", f"find the {noun(cat)}"):
                mask, c = detector.segment(rgb, depth, expr)
                n += 1
                # the picked region lies on the described object (a part of it counts: h_L projects its centroid)
                hits += bool(mask.any() and (mask & (seg == i)).sum() >= 0.5 * mask.sum())
    assert n >= 24
    # 4 objects + floor/wall segments per frame: chance is well under 1/4.
    assert hits / n >= 0.8, f"{hits}/{n}"


def test_threshold_none_always_returns_a_region_and_a_number_can_return_null(detector):
    from lcom_plugins.detectors.vild.synthetic import render

    f = render(np.random.default_rng(7))
    always = detector
    m1, c1 = always.segment(f.rgb, f.depth, "the purple towel")  # absent: ViLD still returns a region
    assert m1.any() and math.isfinite(c1) and -1.0 <= c1 <= 1.0
    strict = VildDetector(threshold=c1 + 1e-3)
    m2, c2 = strict.segment(f.rgb, f.depth, "the purple towel")
    assert not m2.any() and c2 == pytest.approx(c1, abs=1e-5)  # NULL still reports its confidence
    assert VildDetector(threshold="-inf").threshold is None
    with pytest.raises(ValueError, match="threshold"):
        VildDetector(threshold=float("nan"))


def test_no_proposals_is_null_with_the_lowest_confidence(detector):
    rgb = np.full((120, 160, 3), 200, np.uint8)
    depth = np.full((120, 160), 2.0, np.float32)
    mask, c = detector.segment(rgb, depth, "the red mug")
    assert not mask.any() and c == NO_REGION_CONFIDENCE


@pytest.mark.render
def test_conformance_on_the_household_environment(detector):
    pytest.importorskip("mujoco")
    from lcom.plugin.testing import check_detector
    from lcom_plugins.environments.household.env import HouseholdEnv

    env = HouseholdEnv(suite="smoke")
    try:
        dets = check_detector(detector, env=env, looks=3)
    finally:
        env.close()
    assert all(math.isfinite(d.confidence) for d in dets)


def test_registered_as_vild():
    from lcom.plugin.host import get_plugin_host

    reg = get_plugin_host().detectors.get("vild")
    assert reg.factory is VildDetector
    assert callable(VildDetector.train_from_config)


def test_plugin_import_is_light():
    import subprocess
    import sys

    code = ("import sys; import lcom_plugins.detectors.vild; "
            "bad = [m for m in ('torch', 'open_clip', 'sentence_transformers') if m in sys.modules]; "
            "assert not bad, bad")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_hydra_config_builds_the_detector_and_its_calibration():
    from lcom.model.noise import Calibration
    from lcom.run.config import compose
    from lcom.tools.stats import build_detector

    cfg = compose(["detector=vild", "env=household", "detector.threshold=0.3"])
    det = build_detector(cfg.detector)
    assert isinstance(det, VildDetector) and det.threshold == 0.3
    cal = Calibration.from_config(cfg.detector.calibration)
    assert cal.high["tpr"] > cal.low["tpr"]  # a high score means a more reliable look (measured)


def test_corrupt_or_missing_weights_are_named(tmp_path):
    import pytest

    pytest.importorskip("torch")
    from lcom_plugins.detectors.vild import region_encoder

    bad = tmp_path / "w.pt"
    bad.write_bytes(b"not a checkpoint at all")
    with pytest.raises(ValueError, match=r"cannot read ViLD region-encoder weights .*w\.pt.*corrupt"):
        region_encoder.load(bad)
    with pytest.raises(ValueError, match="do not exist"):
        region_encoder.load(tmp_path / "missing.pt")


def test_the_inference_model_is_the_trained_model_fused():
    """Conv-BN fusion and the channels-last layout change the arithmetic's order only: the embeddings of real
    crops agree with the unfused eager model to float rounding, for both shipped encoders."""
    torch = pytest.importorskip("torch")
    from lcom_plugins.detectors.vild import region_encoder
    from lcom_plugins.detectors.vild.backends import WEIGHTS_DIR

    rng = np.random.default_rng(0)
    crops = torch.from_numpy(rng.uniform(-0.5, 0.5, (9, 4, 32, 32)).astype(np.float32))
    geo = torch.from_numpy(rng.normal(0, 0.5, (9, region_encoder.GEO_DIM)).astype(np.float32))
    for path in sorted(WEIGHTS_DIR.glob("*.pt")):
        model, _, _ = region_encoder.load(path)
        fast = region_encoder.for_inference(model)
        n_bn = sum(isinstance(m, torch.nn.BatchNorm2d) for m in model.modules())
        assert n_bn == 4 and not any(isinstance(m, torch.nn.BatchNorm2d) for m in fast.modules())
        with torch.inference_mode():
            want = model(crops, geo)
            got = fast(crops.contiguous(memory_format=torch.channels_last), geo)
        assert torch.allclose(got, want, atol=1e-5), path.name
        assert any(isinstance(m, torch.nn.BatchNorm2d) for m in model.modules())  # the original is untouched


def test_region_features_by_hand():
    """region_inputs on a hand-made region: box geometry, median depth, and the mean / population std of CIE Lab
    over the mask (OpenCV's masked statistics) against numpy on the same pixels; the crop's mask channel."""
    import cv2

    from lcom_plugins.detectors.vild.proposals import Region
    from lcom_plugins.detectors.vild.region_encoder import GEO_DIM, region_inputs

    rng = np.random.default_rng(1)
    h, w = 60, 80
    rgb = rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
    depth = np.full((h, w), 2.0, np.float32)
    mask = np.zeros((h, w), dtype=bool)
    mask[10:30, 20:30] = True
    mask[12:14, 20:22] = False  # not a full box: statistics over the mask, not the box
    depth[10:20, 20:30] = 1.0
    depth[20:30, 20:30] = 3.0
    depth[10, 25] = np.nan  # invalid depth is left out of the median
    region = Region(mask, (20, 10, 30, 30), int(mask.sum()))
    crops, geo = region_inputs(rgb, depth, [region], crop=16)
    assert crops.shape == (1, 4, 16, 16) and geo.shape == (1, GEO_DIM)
    lab = cv2.cvtColor(rgb, cv2.COLOR_RGB2LAB).astype(np.float64)
    lab[..., 0] *= 100.0 / 255.0
    lab[..., 1:] -= 128.0
    px = lab[mask]
    d = depth[mask & np.isfinite(depth)]
    zd = float(np.median(d))
    want = [25 / w - 0.5, 20 / h - 0.5, 10 / w, 20 / h, np.log(mask.sum() / (h * w)) / 5.0, zd / 4.0,
            10 / w * zd, 20 / h * zd, *(px.mean(0) / 50.0), *(px.std(0) / 25.0)]
    np.testing.assert_allclose(geo[0], want, rtol=1e-5, atol=1e-5)
    # the mask channel: the crop's centre lies inside the region, its corners (context padding) outside
    assert crops[0, 3, 8, 8] > 0.5 and crops[0, 3, 0, 0] == 0.0
