"""lcom.model.camera: pinhole projection round trips, the robot camera's pose, intrinsics from a field of view."""

import math

import numpy as np
import pytest

from lcom.model.camera import Camera, Intrinsics, robot_camera_pose
from lcom.model.grid import GridMap, Pose

ROOM = "\n".join(["#" * 8] + ["#......#"] * 6 + ["#" * 8])


def test_project_inverts_backproject_with_a_non_square_camera_and_a_rotation():
    k = Intrinsics(fx=210.0, fy=140.0, cx=61.0, cy=37.0, width=120, height=80)
    T = robot_camera_pose(Pose(3, 2, 1), GridMap.from_text(ROOM), height=1.1, pitch_deg=20.0)
    cam = Camera(k, T)
    for u, v, z in ((10.0, 5.0, 0.7), (61.0, 37.0, 2.0), (119.0, 79.0, 3.5)):
        p = cam.backproject(u, v, z)
        assert cam.project(p) == pytest.approx((u, v, z))
    assert math.isnan(cam.project(T[:3, 3] - 1.0 * T[:3, 2])[0])  # behind the camera


def test_robot_camera_looks_along_the_heading_tilted_down():
    g = GridMap.from_text(ROOM)
    for theta, (dx, dy) in enumerate(((0, 1), (1, 0), (0, -1), (-1, 0))):  # N, E, S, W
        T = robot_camera_pose(Pose(3, 3, theta), g, height=1.0, pitch_deg=30.0)
        forward = T[:3, 2]
        assert forward[:2] / np.linalg.norm(forward[:2]) == pytest.approx([dx, dy], abs=1e-12)
        assert forward[2] == pytest.approx(-math.sin(math.radians(30)))
        assert T[:3, 3] == pytest.approx([*g.cell_center(3, 3), 1.0])
        assert np.allclose(T[:3, :3].T @ T[:3, :3], np.eye(3))  # a rotation
        assert np.linalg.det(T[:3, :3]) == pytest.approx(1.0)


def test_intrinsics_from_fov_by_hand():
    k = Intrinsics.from_fov(320, 240, 90.0)
    assert k.fx == k.fy == pytest.approx(160.0)  # (W / 2) / tan(45°)
    assert (k.cx, k.cy) == (159.5, 119.5)
    assert k.vfov_deg == pytest.approx(math.degrees(2 * math.atan(120 / 160)))
    with pytest.raises(ValueError, match="field of view"):
        Intrinsics.from_fov(320, 240, 180.0)


# ---------------------------------------------------------------- mutation testing
def test_intrinsics_from_fov_fields_and_bounds():
    k = Intrinsics.from_fov(640, 480, 90.0)  # tan(45°) = 1: f = half the width
    assert (k.fx, k.fy, k.cx, k.cy, k.width, k.height) == (pytest.approx(320.0), pytest.approx(320.0), 319.5,
                                                           239.5, 640, 480)
    assert k.vfov_deg == pytest.approx(math.degrees(2 * math.atan(240 / 320)))
    assert Intrinsics.from_fov(1, 1, 60.0).width == 1
    for w, h in ((0, 10), (10, 0), (-1, 10)):
        with pytest.raises(ValueError, match=f"image size must be positive, got {w}x{h}"):
            Intrinsics.from_fov(w, h, 60.0)
    for fov in (0.0, 180.0):
        with pytest.raises(ValueError, match="horizontal field of view must be in \\(0, 180\\)"):
            Intrinsics.from_fov(10, 10, fov)
    assert Intrinsics.from_fov(10, 10, 0.5).fx > 0


def test_a_point_in_the_camera_plane_does_not_project():
    cam = Camera(Intrinsics(100.0, 100.0, 50.0, 40.0, 100, 80), np.eye(4))
    u, v, z = cam.project([1.0, 0.0, 0.0])  # z = 0 exactly
    assert np.isnan(u) and np.isnan(v) and z == 0.0
    assert cam.project([0.0, 0.0, 2.0]) == (50.0, 40.0, 2.0)


def test_the_robot_camera_by_hand():
    g = GridMap.from_text("...\n...")
    T = robot_camera_pose(Pose(1, 0, 1), g)  # facing east; defaults: 1 m high, 20° down
    p = math.radians(20.0)
    assert np.allclose(T[:3, 3], (0.375, 0.125, 1.0))
    assert np.allclose(T[:3, 2], (math.cos(p), 0.0, -math.sin(p)))  # optical axis: east and down
    assert np.allclose(T[:3, 0], (0.0, -1.0, 0.0))  # image x (right): south when facing east
    assert np.allclose(T[:3, 1], np.cross(T[:3, 2], T[:3, 0]))
    assert np.allclose(robot_camera_pose(Pose(1, 0, 0), g)[:3, 0], (1.0, 0.0, 0.0))  # facing north: right is east
