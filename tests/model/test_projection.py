"""h_L's projection (lcom.model.projection) against camera cases computed by hand."""

import numpy as np
import pytest

from lcom.model.camera import Camera, Intrinsics, robot_camera_pose
from lcom.model.fan import FanParams, FanTable
from lcom.model.grid import GridMap, Pose
from lcom.model.projection import DEPTH_OFFSET, mask_to_cell, mask_to_point, snap_to_view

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
    # (per pixel: heights 1.5 and 0.5, mean 1.0). Pushed back by δ along the horizontal
    # ray (1.5, 2) / 2.5 = (0.6, 0.8): (2.125 + 0.6δ, 2.125 + 0.8δ), still cell (8, 8).
    mask, depth, cam = _frame([(3, 1), (3, 2)], 2.0, pitch=0.0)
    np.testing.assert_allclose(mask_to_point(mask, depth, cam, depth_offset=0.0), [2.125, 2.125, 1.0], atol=1e-9)
    np.testing.assert_allclose(mask_to_point(mask, depth, cam),
                               [2.125 + 0.6 * DEPTH_OFFSET, 2.125 + 0.8 * DEPTH_OFFSET, 1.0], atol=1e-9)
    view = FanTable(GRID, FanParams(90.0, 0.5, 4.0)).cells(POSE)
    assert GRID.flat(8, 8) in view
    assert mask_to_cell(mask, depth, cam, GRID, view) == (8, 8)


def test_invalid_depth_pixels_are_ignored():
    # A third mask pixel (0, 0) without depth (0 = no hit) must not move the centroid.
    mask, depth, cam = _frame([(3, 1), (3, 2)], 2.0, pitch=0.0)
    mask[0, 0], depth[0, 0] = True, 0.0
    mask[0, 1], depth[0, 1] = True, np.nan
    mask[0, 2], depth[0, 2] = True, np.inf
    np.testing.assert_allclose(mask_to_point(mask, depth, cam, depth_offset=0.0), [2.125, 2.125, 1.0], atol=1e-9)


def test_camera_looking_straight_down():
    # pitch 90°: forward = −z, right = +x, down = forward × right = −y (image down = south).
    # Pixels (1, 0) and (2, 0): centroid (1.5, 0), depth 1 m (the floor, 1 m below):
    # p_cam = (0, (0 − 1.5)·1/2, 1) = (0, −0.75, 1) → world (0.625, 0.125 + 0.75, 0) → cell (2, 3).
    # Per pixel, x = 0.625 ∓ 0.25: 0.375 (cell 1) and 0.875 (cell 3), one point each; the vote
    # ties, both cell centres are 0.25 from the mean x 0.625, so the lowest (x, y) wins: (1, 3),
    # the point of pixel (1, 0) alone. Pushed back by δ along its horizontal ray from the camera,
    # (−0.25, 0.75)/‖·‖, it stays in cell (1, 3).
    mask, depth, cam = _frame([(1, 0), (2, 0)], 1.0, pitch=90.0)
    np.testing.assert_allclose(mask_to_point(mask, depth, cam, depth_offset=0.0), [0.375, 0.875, 0.0], atol=1e-9)
    r = np.array([-0.25, 0.75]) / np.hypot(0.25, 0.75)
    np.testing.assert_allclose(mask_to_point(mask, depth, cam),
                               [0.375 + DEPTH_OFFSET * r[0], 0.875 + DEPTH_OFFSET * r[1], 0.0], atol=1e-9)
    view = FanTable(GRID, FanParams(90.0, 0.5, 4.0)).cells(POSE)
    assert mask_to_cell(mask, depth, cam, GRID, view) == (1, 3)
    # A third pixel (2, 1): y_cam = (1 − 1.5)·1/2 = −0.25 → world (0.875, 0.125 + 0.25) = (0.875, 0.375),
    # cell (3, 1). Three cells tie with one point each; the mean of the points is (0.7083, 0.7083),
    # and of the centres (0.375, 0.875), (0.875, 0.875), (0.875, 0.375) the nearest is (0.875, 0.875):
    # cell (3, 3) wins, whose only point is pixel (2, 0)'s.
    mask[1, 2], depth[1, 2] = True, 1.0
    p = mask_to_point(mask, depth, cam, depth_offset=0.0)
    np.testing.assert_allclose(p, [0.875, 0.875, 0.0], atol=1e-9)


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


# A non-square camera (fx ≠ fy, cx ≠ cy) so that swapped focal lengths or principal-point
# coordinates give other numbers: 8×6 image, level, facing north from cell (2, 0)'s centre.
K86 = Intrinsics(16.0, 12.0, 3.5, 2.5, 8, 6)
CAM86 = Camera(K86, robot_camera_pose(POSE, GRID, height=1.0, pitch_deg=0.0))


def _box_front(depth_value=1.825, extra=()):
    """The front face of a box seen by CAM86: pixels u ∈ {3, 4}, v ∈ {2, 3} at one depth."""
    mask = np.zeros((6, 8), bool)
    depth = np.full((6, 8), 0.0)
    for u in (3, 4):
        for v in (2, 3):
            mask[v, u], depth[v, u] = True, depth_value
    for u, v, d in extra:
        mask[v, u], depth[v, u] = True, d
    return mask, depth


def _by_hand(pixels, cam_xy=(0.625, 0.125), cam_z=1.0, f=(16.0, 12.0), c=(3.5, 2.5), delta=DEPTH_OFFSET):
    """Each pixel's world point pushed back by δ, computed by hand (level camera facing north:
    world = (cam_x + x_cam, cam_y + z, cam_z − y_cam))."""
    out = []
    for u, v, d in pixels:
        x, y, z = cam_xy[0] + (u - c[0]) * d / f[0], cam_xy[1] + d, cam_z - (v - c[1]) * d / f[1]
        rx, ry = x - cam_xy[0], y - cam_xy[1]
        n = (rx * rx + ry * ry) ** 0.5
        out.append((x + delta * rx / n, y + delta * ry / n, z))
    return np.array(out)


def test_front_face_of_a_box_is_pushed_back_into_its_centre_cell():
    # A 0.16 m deep box centred at (0.625, 2.03): cell (2, 8) (y ∈ [2.0, 2.25)). Its front face,
    # at y = 1.95, is in cell (2, 7): depth d = 1.95 − 0.125 = 1.825 m. By hand, the four pixels:
    # x_cam = (u − 3.5)·1.825/16 = ∓0.05703 (world x 0.568, 0.682: cell 2), y_cam = (v − 2.5)·1.825/12
    # = ∓0.07604; their mean is (0.625, 1.95, 1.0).
    # Without the push-back the face's points fall in cell (2, 7), one cell short of the centre;
    # pushed back by δ = 8 cm along each horizontal ray they fall in (2, 8), the box's own cell.
    mask, depth = _box_front()
    pix = [(u, v, 1.825) for u in (3, 4) for v in (2, 3)]
    p0 = mask_to_point(mask, depth, CAM86, depth_offset=0.0)
    np.testing.assert_allclose(p0, _by_hand(pix, delta=0.0).mean(axis=0), atol=1e-9)
    np.testing.assert_allclose(p0, [0.625, 1.95, 1.0], atol=1e-9)
    assert GRID.world_to_cell(p0[0], p0[1]) == (2, 7)
    p = mask_to_point(mask, depth, CAM86)
    np.testing.assert_allclose(p, _by_hand(pix).mean(axis=0), atol=1e-9)
    assert GRID.world_to_cell(p[0], p[1]) == (2, 8)
    view = FanTable(GRID, FanParams(90.0, 0.5, 4.0)).cells(POSE)
    assert mask_to_cell(mask, depth, CAM86, GRID, view) == (2, 8)
    assert mask_to_cell(mask, depth, CAM86, GRID, view, depth_offset=0.0) == (2, 7)


def test_pixel_offsets_use_fx_for_columns_and_fy_for_rows():
    # One pixel (u=7, v=0) at depth 2: x_cam = (7 − 3.5)·2/16 = 0.4375, y_cam = (0 − 2.5)·2/12 = −0.41667
    # → world (0.625 + 0.4375, 0.125 + 2, 1 + 0.41667). Swapping fx, fy or cx, cy gives other numbers.
    mask, depth = np.zeros((6, 8), bool), np.zeros((6, 8))
    mask[0, 7], depth[0, 7] = True, 2.0
    np.testing.assert_allclose(mask_to_point(mask, depth, CAM86, depth_offset=0.0),
                               [1.0625, 2.125, 1.0 + 5.0 / 12.0], atol=1e-9)


def test_leak_onto_the_wall_behind_does_not_drag_the_cell():
    # Four box pixels at 1.825 m plus two leaking onto a wall at 4 m (columns 3, 4 of row 1):
    # a mean depth (4·1.825 + 2·4)/6 = 2.55 m would put the point at y = 2.675, cell (2, 10);
    # the majority cell is the box's (2, 8) and the point is the mean of the box's four points.
    mask, depth = _box_front(extra=[(3, 1, 4.0), (4, 1, 4.0)])
    p = mask_to_point(mask, depth, CAM86)
    pix = [(u, v, 1.825) for u in (3, 4) for v in (2, 3)]
    np.testing.assert_allclose(p, _by_hand(pix).mean(axis=0), atol=1e-9)
    view = FanTable(GRID, FanParams(90.0, 0.5, 4.0)).cells(POSE)
    assert mask_to_cell(mask, depth, CAM86, GRID, view) == (2, 8)


def test_vote_uses_the_given_resolution():
    # With 1 m cells the wall points (y ≈ 4.2) and the box (y ≈ 2.03) are separate cells too,
    # but with the box's 4 points against 2 the box still wins; 0.5 m cells likewise.
    mask, depth = _box_front(extra=[(3, 1, 4.0), (4, 1, 4.0)])
    for res in (0.5, 1.0):
        p = mask_to_point(mask, depth, CAM86, resolution=res)
        assert 1.9 < p[1] < 2.2


def test_invalid_depth_only_and_empty_are_null_on_a_real_robot_camera():
    mask, depth = _box_front()
    assert mask_to_point(np.zeros_like(mask), depth, CAM86) is None
    depth[mask] = np.nan
    assert mask_to_point(mask, depth, CAM86) is None
    depth[mask] = 0.0
    view = FanTable(GRID, FanParams(90.0, 0.5, 4.0)).cells(POSE)
    assert mask_to_cell(mask, depth, CAM86, GRID, view) is None
    assert mask_to_cell(*_box_front(), CAM86, GRID, np.array([], dtype=np.int64)) is None
