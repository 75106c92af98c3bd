"""Pinhole camera model shared by the simulator, h_L's projection and a real robot.

Camera frame follows OpenCV: x right, y down, z forward (the optical axis);
depth images hold metric z-depth (distance along the optical axis, metres),
0 or non-finite where nothing was hit. Pixel (u, v) = (column, row) with pixel
centres at integer coordinates.

A camera is fully described by :class:`Camera`: intrinsics K (fx, fy, cx, cy),
image size, and the extrinsics ``T_world_cam`` (4×4, maps camera-frame points
to world points). The world frame is lcom's grid frame (x east, y north, z up;
see :mod:`lcom.model.grid`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lcom.model.grid import Direction, GridMap, Pose


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics in pixels."""

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int

    @classmethod
    def from_fov(cls, width: int, height: int, hfov_deg: float) -> Intrinsics:
        """Square pixels, principal point at the image centre, horizontal FOV ``hfov_deg``."""
        if width <= 0 or height <= 0:
            raise ValueError(f"image size must be positive, got {width}x{height}")
        if not 0 < hfov_deg < 180:
            raise ValueError(f"horizontal field of view must be in (0, 180) degrees, got {hfov_deg}")
        f = (width / 2.0) / math.tan(math.radians(hfov_deg) / 2.0)
        return cls(f, f, (width - 1) / 2.0, (height - 1) / 2.0, int(width), int(height))

    @property
    def K(self) -> np.ndarray:
        return np.array([[self.fx, 0, self.cx], [0, self.fy, self.cy], [0, 0, 1]], dtype=np.float64)

    @property
    def vfov_deg(self) -> float:
        """Vertical field of view (MuJoCo's ``fovy``)."""
        return math.degrees(2 * math.atan((self.height / 2.0) / self.fy))


@dataclass(frozen=True)
class Camera:
    """Intrinsics plus extrinsics of one frame."""

    intrinsics: Intrinsics
    T_world_cam: np.ndarray  # 4x4 float64

    def backproject(self, u: float, v: float, depth: float) -> np.ndarray:
        """Pixel (u, v) at z-depth ``depth`` → world point (3,).

        p_cam = ((u − cx)·z / fx, (v − cy)·z / fy, z);  p_world = T_world_cam · p_cam
        """
        k = self.intrinsics
        p = np.array([(u - k.cx) * depth / k.fx, (v - k.cy) * depth / k.fy, depth, 1.0])
        return (self.T_world_cam @ p)[:3]

    def project(self, p_world: np.ndarray) -> tuple[float, float, float]:
        """World point → (u, v, z-depth). z ≤ 0 means behind the camera."""
        T_cam_world = np.linalg.inv(self.T_world_cam)
        p = T_cam_world @ np.append(np.asarray(p_world, dtype=np.float64), 1.0)
        k = self.intrinsics
        z = p[2]
        if z <= 0:
            return (math.nan, math.nan, float(z))
        return (k.fx * p[0] / z + k.cx, k.fy * p[1] / z + k.cy, float(z))


def robot_camera_pose(
    pose: Pose, grid: GridMap, height: float = 1.0, pitch_deg: float = 20.0
) -> np.ndarray:
    """``T_world_cam`` of the robot's camera at pose r.

    The camera stands over the centre of the pose's cell at ``height`` metres,
    looks along the heading θ, tilted down by ``pitch_deg`` degrees.
    """
    yaw = Direction(pose.theta).yaw
    p = math.radians(pitch_deg)
    forward = np.array([math.cos(yaw) * math.cos(p), math.sin(yaw) * math.cos(p), -math.sin(p)])
    right = np.array([math.sin(yaw), -math.cos(yaw), 0.0])
    down = np.cross(forward, right)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2] = right, down, forward
    cx, cy = grid.cell_center(pose.x, pose.y)
    T[:3, 3] = (cx, cy, height)
    return T
