"""h_L's projection (lcom.projection) against camera cases computed by hand."""

import numpy as np
import pytest

from lcom.camera import Camera, Intrinsics, robot_camera_pose
from lcom.fan import FanParams, FanTable
from lcom.grid import GridMap, Pose
from lcom.projection import mask_to_cell, mask_to_point, snap_to_view

GRID = GridMap(np.zeros((12, 12), dtype=np.int8), 0.25)
POSE = Pose(2, 0, 0)  # cell (2, 0), facing north: camera at (0.625, 0.125, 1.0)
K4 = Intrinsics.from_fov(4, 4, 90.0)  # f = 2 / tan 45° = 2, cx = cy = 1.5


def _frame(pixels, depth_value, pitch):
    mask = np.zeros((4, 4), bool)
    depth = np.full((4, 4), 9.0)
    for u, v in pixels:
        mask[v, u] = True
        depth[v, u] = depth_value
    return mask, depth, Camera(K4, robot_camera_pose(POSE, GRID, height=1.0, pitch_deg=pitch))


def test_intrinsics_by_hand():
    assert (K4.fx, K4.fy, K4.cx, K4.cy) == pytest.approx((2.0, 2.0, 1.5, 1.5))


def test_level_camera_case():
    # Pixels (u=3, v=1) and (3, 2): centroid (3, 1.5) at mean depth 2 m.
    # p_cam = ((3 − 1.5)·2/2, (1.5 − 1.5)·2/2, 2) = (1.5, 0, 2).
    # Facing north, level: right = +x (east), down = −z, forward = +y (north), so
    # p_world = (0.625 + 1.5, 0.125 + 2, 1.0) = (2.125, 2.125, 1.0) → cell (8, 8).
    mask, depth, cam = _frame([(3, 1), (3, 2)], 2.0, pitch=0.0)
    np.testing.assert_allclose(mask_to_point(mask, depth, cam), [2.125, 2.125, 1.0], atol=1e-9)
    view = FanTable(GRID, FanParams(90.0, 0.5, 4.0)).cells(POSE)
    assert GRID.flat(8, 8) in view
    assert mask_to_cell(mask, depth, cam, GRID, view) == (8, 8)


def test_invalid_depth_pixels_are_ignored():
    # A third mask pixel (0, 0) without depth (0 = no hit) must not move the centroid.
    mask, depth, cam = _frame([(3, 1), (3, 2)], 2.0, pitch=0.0)
    mask[0, 0], depth[0, 0] = True, 0.0
    mask[0, 1], depth[0, 1] = True, np.nan
    np.testing.assert_allclose(mask_to_point(mask, depth, cam), [2.125, 2.125, 1.0], atol=1e-9)


def test_camera_looking_straight_down():
    # pitch 90°: forward = −z, right = +x, down = forward × right = −y (image down = south).
    # Pixels (1, 0) and (2, 0): centroid (1.5, 0), depth 1 m (the floor, 1 m below):
    # p_cam = (0, (0 − 1.5)·1/2, 1) = (0, −0.75, 1) → world (0.625, 0.125 + 0.75, 0) → cell (2, 3).
    mask, depth, cam = _frame([(1, 0), (2, 0)], 1.0, pitch=90.0)
    np.testing.assert_allclose(mask_to_point(mask, depth, cam), [0.625, 0.875, 0.0], atol=1e-9)
    view = FanTable(GRID, FanParams(90.0, 0.5, 4.0)).cells(POSE)
    assert mask_to_cell(mask, depth, cam, GRID, view) == (2, 3)


def test_empty_mask_or_no_depth_is_null():
    mask, depth, cam = _frame([], 2.0, pitch=0.0)
    view = FanTable(GRID, FanParams()).cells(POSE)
    assert mask_to_cell(mask, depth, cam, GRID, view) is None
    mask, depth, cam = _frame([(3, 1)], 0.0, pitch=0.0)
    assert mask_to_cell(mask, depth, cam, GRID, view) is None


def test_snap_into_view():
    view = np.array(sorted([GRID.flat(4, 4), GRID.flat(6, 6)]))
    assert snap_to_view((6, 6), view, GRID) == (6, 6)
    assert snap_to_view((5, 6), view, GRID) == (6, 6)  # distance 1 vs √5
    assert snap_to_view((-3, 4), view, GRID) == (4, 4)  # out of bounds still snaps
    assert snap_to_view((5, 5), np.array([], dtype=np.int64), GRID) is None


def test_shape_mismatch_is_a_clear_error():
    mask, depth, cam = _frame([(3, 1)], 2.0, pitch=0.0)
    with pytest.raises(ValueError, match="does not match"):
        mask_to_point(mask[:3], depth, cam)
