"""Depth from a separate camera registered into the RGB image: by hand, and against a single-camera render."""

import math

import numpy as np
import pytest

from lcom.model.camera import Camera, Intrinsics
from lcom.model.registration import register_depth


def _cam(w, h, fov, t=(0.0, 0.0, 0.0)):
    T = np.eye(4)
    T[:3, 3] = t
    return Camera(Intrinsics.from_fov(w, h, fov), T)


def test_the_same_camera_is_the_identity():
    cam = _cam(40, 30, 90)
    d = np.random.default_rng(0).uniform(1, 3, (30, 40)).astype(np.float32)
    np.testing.assert_allclose(register_depth(d, cam, cam, fill_holes=False), d, rtol=1e-6)


def test_a_plane_seen_from_a_shifted_coarser_camera_by_hand():
    # a wall 2 m ahead; the depth camera is 10 cm to the right, half the resolution, narrower field of view
    rgb_cam = _cam(64, 48, 90)
    depth_cam = _cam(32, 24, 60, t=(0.10, 0.0, 0.0))
    d = np.full((24, 32), 2.0, np.float32)
    d[0, 0] = 0.0  # a hole
    d[0, 1] = np.nan  # and another: both ignored
    out = register_depth(d, depth_cam, rgb_cam)
    covered = out > 0
    np.testing.assert_allclose(out[covered], 2.0, atol=1e-5)  # a fronto-parallel wall keeps its z
    # the depth camera sees x in [0.1 − 2·tan30°, 0.1 + 2·tan30°] m at 2 m; the RGB camera's column of x is
    # u = f·x/2 + c: the covered columns are that interval's image, and nothing outside it
    k = rgb_cam.intrinsics
    half = 2 * math.tan(math.radians(30))
    lo, hi = k.fx * (0.10 - half) / 2 + k.cx, k.fx * (0.10 + half) / 2 + k.cx
    cols = np.nonzero(covered.any(0))[0]
    assert abs(cols.min() - lo) <= 1.5 and abs(cols.max() - hi) <= 1.5


def test_the_nearest_surface_wins():
    cam = _cam(8, 6, 90)
    other = _cam(8, 6, 90, t=(0.0, 0.0, -1.0))  # 1 m behind: both points land on one RGB pixel region
    d = np.full((6, 8), 3.0, np.float32)
    d[2:4, 3:5] = 1.5  # a near box in front of a far wall
    out = register_depth(d, other, cam, fill_holes=False)
    assert out[out > 0].min() == pytest.approx(0.5) and out.max() == pytest.approx(2.0)


def test_a_depth_image_that_does_not_match_its_camera_is_refused():
    with pytest.raises(ValueError, match="intrinsics say 32x24"):
        register_depth(np.ones((10, 10)), _cam(32, 24, 60), _cam(64, 48, 90))


@pytest.mark.render
def test_a_separate_depth_camera_registers_onto_the_single_camera_render():
    household = pytest.importorskip("lcom_plugins.environments.household")
    from lcom.detect.mask_detector import aligned_depth, check_frame

    kw = dict(suite="smoke")
    one = household.HouseholdEnv(**kw)
    two = household.HouseholdEnv(**kw, depth_camera={"width": 200, "height": 150, "hfov_deg": 80.0,
                                                     "offset": [0.05, 0.0, 0.0]})
    try:
        task = one.tasks(1, 0)[0]
        one.reset(task)
        two.reset(task)
        pose = task.start
        a, b = one.observe(pose), two.observe(pose)
        check_frame(b)
        assert b.depth.shape == (150, 200) and b.depth_camera is not None and b.rgb.shape == a.rgb.shape
        reg = aligned_depth(b)
        both = (reg > 0) & (a.depth > 0)
        assert both.mean() > 0.5  # most of the RGB image is covered by the narrower depth camera
        err = np.abs(reg[both] - a.depth[both])
        # away from occlusion edges the two agree to within a few mm; edges (resolution, parallax) differ
        assert np.median(err) < 0.01 and np.mean(err < 0.05) > 0.9
    finally:
        one.close()
        two.close()


def test_mismatched_sizes_without_a_depth_camera_name_the_fix():
    from lcom.detect.mask_detector import FrameError, check_frame
    from lcom.plugin.interfaces import Frame

    cam = _cam(64, 48, 90)
    f = Frame(pose=(0, 0, 0), rgb=np.zeros((48, 64, 3), np.uint8), depth=np.ones((24, 32), np.float32), camera=cam)
    with pytest.raises(FrameError, match="needs Frame.depth_camera"):
        check_frame(f)
    f = Frame(pose=(0, 0, 0), rgb=np.zeros((48, 64, 3), np.uint8), depth=np.ones((20, 32), np.float32), camera=cam,
              depth_camera=_cam(32, 24, 60))
    with pytest.raises(FrameError, match="depth_camera's intrinsics are 32x24"):
        check_frame(f)
