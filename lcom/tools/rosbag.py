"""ROS 2 bags of RGB-D images and poses as lcom frames (read with ``rosbags``: no ROS install needed).

A robot's recording of a search (e.g. ``ros2 bag record`` of the hand cameras
and the localisation) holds, per topic:

* RGB images (``sensor_msgs/msg/Image``, ``rgb8`` or ``bgr8``) and their ``CameraInfo`` (K);
* depth images (``32FC1`` metres or ``16UC1`` millimetres) and their ``CameraInfo``;
* the RGB camera's pose in the map frame (``geometry_msgs/msg/PoseStamped``,
  OpenCV camera axes: x right, y down, z forward), and optionally the depth camera's.

:func:`read_frames` pairs every RGB image with the nearest depth image and
camera pose in time (within ``max_dt`` seconds) and returns
:class:`lcom.plugin.interfaces.Frame` objects; a depth image from another camera
than the RGB one is registered by the detector (``Frame.depth_camera``).
``python -m lcom.replay --bag DIR --map FILE --language TEXT`` replays them
as Looks through any detector and g_L (:func:`replay_frames`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lcom.model.actions import LOOK, Move
from lcom.model.camera import Camera, Intrinsics
from lcom.model.grid import Pose
from lcom.plugin.interfaces import Frame, Task
from lcom.run.agent import ScriptedPlanner, SearchAgent, snap_pose
from lcom.run.factory import search_problem


@dataclass(frozen=True)
class BagTopics:
    rgb: str = "/camera/color/image_raw"
    rgb_info: str = "/camera/color/camera_info"
    depth: str = "/camera/depth/image_raw"
    depth_info: str | None = None  # None: the depth is registered to the RGB camera already
    pose: str = "/camera/pose"  # the RGB camera in the map frame
    depth_pose: str | None = None


def quaternion_matrix(x: float, y: float, z: float, w: float) -> np.ndarray:
    """The rotation matrix of a unit quaternion (x, y, z, w)."""
    n = x * x + y * y + z * z + w * w
    if n < 1e-12:
        raise ValueError("a pose's orientation quaternion is zero")
    s = 2.0 / n
    return np.array([
        [1 - s * (y * y + z * z), s * (x * y - z * w), s * (x * z + y * w)],
        [s * (x * y + z * w), 1 - s * (x * x + z * z), s * (y * z - x * w)],
        [s * (x * z - y * w), s * (y * z + x * w), 1 - s * (x * x + y * y)],
    ])


def matrix_quaternion(R: np.ndarray) -> tuple[float, float, float, float]:
    """A rotation matrix → the unit quaternion (x, y, z, w) (Shepperd's method; inverse of :func:`quaternion_matrix`)."""
    R = np.asarray(R, dtype=np.float64)
    tr = np.trace(R)
    if tr > 0:
        s = 2.0 * np.sqrt(tr + 1.0)
        w, x, y, z = 0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k])
        q = np.zeros(3)
        q[i] = 0.25 * s
        q[j] = (R[j, i] + R[i, j]) / s
        q[k] = (R[k, i] + R[i, k]) / s
        w = (R[k, j] - R[j, k]) / s
        x, y, z = q
    return float(x), float(y), float(z), float(w)


def _stamp(msg) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def _image(msg) -> np.ndarray:
    h, w, enc = int(msg.height), int(msg.width), str(msg.encoding)
    data = np.asarray(msg.data, dtype=np.uint8)
    if enc in ("rgb8", "bgr8"):
        img = data.reshape(h, int(msg.step))[:, : w * 3].reshape(h, w, 3)
        return img[..., ::-1].copy() if enc == "bgr8" else img.copy()
    if enc == "32FC1":
        return data.reshape(h, int(msg.step)).view(np.float32)[:, :w].copy()
    if enc in ("16UC1", "mono16"):
        return data.reshape(h, int(msg.step)).view(np.uint16)[:, :w].astype(np.float32) / 1000.0
    raise ValueError(f"image encoding {enc!r} is not supported; use rgb8/bgr8 for colour, 32FC1 (m) or 16UC1 (mm) "
                     "for depth")


def _camera(info, pose_msg):
    K = np.asarray(info.k, dtype=np.float64).reshape(3, 3)
    p, q = pose_msg.pose.position, pose_msg.pose.orientation
    T = np.eye(4)
    T[:3, :3] = quaternion_matrix(q.x, q.y, q.z, q.w)
    T[:3, 3] = (p.x, p.y, p.z)
    return Camera(Intrinsics(float(K[0, 0]), float(K[1, 1]), float(K[0, 2]), float(K[1, 2]), int(info.width),
                             int(info.height)), T)


def read_frames(path, topics: BagTopics = BagTopics(), max_dt: float = 0.05) -> list:
    """Frames of a ROS 2 bag: every RGB image with the nearest depth and pose within ``max_dt`` seconds."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    wanted = {t for t in (topics.rgb, topics.rgb_info, topics.depth, topics.depth_info, topics.pose, topics.depth_pose)
              if t}
    by: dict[str, list] = {t: [] for t in wanted}
    try:
        reader = Reader(path)
    except Exception as e:  # rosbags raises its own types for a missing or broken bag
        raise ValueError(f"cannot open the ROS 2 bag {str(path)!r}: {e}") from None
    with reader:
        have = {c.topic for c in reader.connections}
        missing = sorted(t for t in wanted if t not in have)
        if missing:
            raise ValueError(f"the bag {str(path)!r} has no topic {missing}; it has {sorted(have)} (set the topics)")
        conns = [c for c in reader.connections if c.topic in wanted]
        for conn, _, raw in reader.messages(connections=conns):
            msg = ts.deserialize_cdr(raw, conn.msgtype)
            by[conn.topic].append((_stamp(msg), msg))

    def nearest(topic, t):
        items = by.get(topic) or []
        if not items:
            return None
        s, m = min(items, key=lambda x: abs(x[0] - t))
        return m if abs(s - t) <= max_dt else None

    frames = []
    rgb_info = by[topics.rgb_info][-1][1] if by[topics.rgb_info] else None
    for t, msg in sorted(by[topics.rgb], key=lambda x: x[0]):
        depth_msg, pose_msg = nearest(topics.depth, t), nearest(topics.pose, t)
        if depth_msg is None or pose_msg is None or rgb_info is None:
            continue  # an image without depth or pose close in time is not a Look
        cam = _camera(rgb_info, pose_msg)
        dcam = None
        if topics.depth_info:
            dpose = nearest(topics.depth_pose, t) if topics.depth_pose else pose_msg
            dcam = _camera(by[topics.depth_info][-1][1], dpose)
        frames.append(Frame(pose=Pose(0, 0, 0), rgb=_image(msg), depth=_image(depth_msg), camera=cam,
                            depth_camera=dcam))
    return frames


def camera_grid_pose(grid, camera):
    """The grid pose a camera stands at: its cell, and the heading nearest its forward axis."""
    import math

    x, y = camera.T_world_cam[0, 3], camera.T_world_cam[1, 3]
    fwd = camera.T_world_cam[:3, 2]
    return snap_pose(grid, float(x), float(y), math.atan2(fwd[1], fwd[0]))


def replay_frames(frames, grid, language: str, detector, noise, cfg, target=None, seed: int = 0) -> dict:
    """Each frame a Look from its camera's grid pose, through ``detector`` and ``noise``; per-look belief mass."""
    from dataclasses import replace

    poses = [camera_grid_pose(grid, f.camera) for f in frames]
    if not poses:
        raise ValueError("the bag gave no frame with depth and pose; check the topics and max_dt")
    problem = search_problem(cfg, grid, noise, detector)
    task = Task("bag", grid, poses[0], target, language)
    script = [a for p in poses for a in (Move(0), LOOK)]
    agent = SearchAgent(problem, task, detector, ScriptedPlanner(script), noise, seed=seed)
    rows = []
    for f, pose in zip(frames, poses):
        agent.act()
        agent.moved(pose)
        agent.act()
        rec = agent.observe(replace(f, pose=pose, target_cell=target))
        mass = float(agent.belief.prob(target)) if target is not None else None
        rows.append({"pose": list(pose), **rec, "mass": mass})
    return {"looks": len(rows), "rows": rows, "map_cell": list(agent.belief.map_cell()),
            "final_mass": rows[-1]["mass"]}
