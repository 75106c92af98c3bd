"""``env=household``: the embedded household simulator as an lcom :class:`~lcom.interfaces.Environment`."""

from __future__ import annotations

import os
import random
from typing import Any, Sequence

import numpy as np

from lcom.camera import Camera, robot_camera_pose
from lcom.grid import Pose
from lcom.interfaces import Environment, Frame, Task

from .scene import Scene, SceneError
from .suites import build_suite, derive_seed, scene_tasks, suite_spec


class HouseholdEnv(Environment):
    """Procedural household rooms rendered RGB-D + instance masks with MuJoCo.

    Parameters (the keys of ``plugins/environments/household/config.yaml``):

    * ``suite``: ``paper`` | ``large`` | ``big`` | ``smoke`` (see :mod:`.suites`).
    * ``scene_files``: JSON scene files (or one directory of them) to use
      instead of a suite; ``targets_per_scene`` tasks each.
    * ``width``, ``height``, ``hfov_deg``: image size and horizontal FOV
      (default 320×240, 90° = the fan's FOV).
    * ``camera_height`` (m), ``pitch_deg`` (down): the robot camera
      (:func:`lcom.camera.robot_camera_pose`).
    * ``depth_noise``: Gaussian depth noise, std = ``depth_noise · z`` (m);
      ``rgb_noise``: Gaussian pixel noise std (0–255 units). Seeded per task.
    * ``segmentation``: render the ground-truth instance masks (a second pass,
      ~40 % of the frame time); image detectors do not need them.
    * ``fan``: the core's fan parameters; when given, targets are only those
      some reachable pose can see.
    * ``depth_camera``: null (depth from the RGB camera), or a separate depth
      camera as on a robot: ``{width, height, hfov_deg, offset}``, offset
      ``[right, down, forward]`` metres in the RGB camera's frame. Frames then
      carry that camera's depth and ``depth_camera``; detectors register it
      into the RGB image (:mod:`lcom.registration`).
    """

    renders_images = True

    def __init__(self, suite: str = "paper", scene_files: Sequence[str] | str | None = None,
                 targets_per_scene: int = 2, width: int = 320, height: int = 240, hfov_deg: float = 90.0,
                 camera_height: float = 1.1, pitch_deg: float = 20.0, depth_noise: float = 0.0,
                 rgb_noise: float = 0.0, segmentation: bool = True, fan: dict | None = None,
                 depth_camera: dict | None = None):
        self.suite = suite
        suite_spec(suite)  # fail early, listing the valid suites
        if isinstance(scene_files, str):
            scene_files = ([os.path.join(scene_files, f) for f in sorted(os.listdir(scene_files))
                            if f.endswith(".json")] if os.path.isdir(scene_files) else [scene_files])
        self.scene_files = list(scene_files or [])
        self.targets_per_scene = int(targets_per_scene)
        self.width, self.height, self.hfov_deg = int(width), int(height), float(hfov_deg)
        self.camera_height, self.pitch_deg = float(camera_height), float(pitch_deg)
        self.depth_noise, self.rgb_noise = float(depth_noise), float(rgb_noise)
        self.segmentation = bool(segmentation)
        self.fan_params = None
        if fan is not None:
            from lcom.fan import FanParams

            self.fan_params = fan if isinstance(fan, FanParams) else FanParams(**dict(fan))
        self.depth_camera = None
        if depth_camera is not None:  # a separate depth camera: {width, height, hfov_deg, offset: [right, down, forward] m}
            dc = dict(depth_camera)
            unknown = set(dc) - {"width", "height", "hfov_deg", "offset"}
            if unknown:
                raise ValueError(f"env.depth_camera has unknown keys {sorted(unknown)}; "
                                 "use width, height, hfov_deg, offset ([right, down, forward] metres)")
            offset = [float(x) for x in dc.get("offset", (0.0, 0.0, 0.0))]
            if len(offset) != 3:
                raise ValueError(f"env.depth_camera.offset must be [right, down, forward] metres, got {offset}")
            self.depth_camera = {"width": int(dc.get("width", self.width)), "height": int(dc.get("height", self.height)),
                                 "hfov_deg": float(dc.get("hfov_deg", self.hfov_deg)), "offset": offset}
        self._renderer = None
        self._depth_renderer = None
        self._task: Task | None = None
        self._scene: Scene | None = None
        self._rng = np.random.default_rng(0)
        for path in self.scene_files:  # fail at construction, naming the file and field
            Scene.load(path)

    # ---------------------------------------------------------------- tasks
    def tasks(self, n: int | None, seed: int) -> Sequence[Task]:
        if not self.scene_files:
            return build_suite(self.suite, seed, n, fan=self.fan_params)
        out: list[Task] = []
        for i, path in enumerate(self.scene_files):
            if n is not None and len(out) >= n:
                break
            scene = Scene.load(path)
            rng = random.Random(derive_seed("files", seed, i))
            name = os.path.splitext(os.path.basename(path))[0]
            out.extend(scene_tasks(scene, self.targets_per_scene, rng, f"household-file-{name}", fan=self.fan_params))
        return out if n is None else out[:n]

    # ---------------------------------------------------------------- rendering
    @staticmethod
    def _as_scene(s: Any) -> Scene:
        if isinstance(s, Scene):
            return s
        if isinstance(s, dict):
            return Scene.from_dict(s)
        if isinstance(s, (str, os.PathLike)):
            return Scene.load(str(s))
        raise SceneError(f"task.scene must be a Scene, a scene dict or a JSON path, got {type(s).__name__}")

    @property
    def renderer(self):
        if self._renderer is None:
            from .render import SceneRenderer

            self._renderer = SceneRenderer(self.width, self.height, self.hfov_deg)
        return self._renderer

    @property
    def depth_renderer(self):
        """The separate depth camera's renderer (``depth_camera`` set), else None."""
        if self.depth_camera is not None and self._depth_renderer is None:
            from .render import SceneRenderer

            dc = self.depth_camera
            self._depth_renderer = SceneRenderer(dc["width"], dc["height"], dc["hfov_deg"])
        return self._depth_renderer

    def reset(self, task: Task) -> None:
        scene = self._as_scene(task.scene)
        if scene is not self._scene:
            self.renderer.load(scene)
            if self.depth_renderer is not None:
                self.depth_renderer.load(scene)
            self._scene = scene
        self._task = task
        self._rng = np.random.default_rng(derive_seed("noise", task.task_id))

    def camera(self, pose: Pose) -> Camera:
        """Intrinsics and extrinsics of the robot camera at ``pose`` in the current scene."""
        if self._scene is None:
            raise RuntimeError("call reset(task) before observe()")
        T = robot_camera_pose(pose, self._scene.gridmap, self.camera_height, self.pitch_deg)
        return Camera(self.renderer.intrinsics, T)

    def observe(self, pose: Pose) -> Frame:
        if self._task is None:
            raise RuntimeError("call reset(task) before observe()")
        pose = Pose(int(pose[0]), int(pose[1]), int(pose[2]))
        cam = self.camera(pose)
        rgb, depth, seg = self.renderer.render(cam.T_world_cam, self.segmentation)
        depth_cam = None
        if self.depth_camera is not None:  # depth from the separate camera, at its own resolution and mounting
            T = cam.T_world_cam.copy()
            T[:3, 3] = T[:3, 3] + T[:3, :3] @ np.asarray(self.depth_camera["offset"])
            depth_cam = Camera(self.depth_renderer.intrinsics, T)
            _, depth, _ = self.depth_renderer.render(T, False)
        if self.rgb_noise > 0:
            noisy = rgb.astype(np.float32) + self._rng.normal(0, self.rgb_noise, rgb.shape)
            rgb = np.clip(np.rint(noisy), 0, 255).astype(np.uint8)
        if self.depth_noise > 0:
            hit = depth > 0
            depth = depth + (self._rng.normal(0, 1, depth.shape) * self.depth_noise * depth).astype(np.float32)
            depth[~hit] = 0
            depth = np.maximum(depth, 0).astype(np.float32)
        info = self._task.info or {}
        return Frame(pose=pose, rgb=rgb, depth=depth, camera=cam, depth_camera=depth_cam, segmentation=seg,
                     target_id=info.get("target_index"), target_cell=self._task.target_cell)

    def hints(self, task: Task) -> list:
        """"it is in the <room type>": every room of the target's room type (a house may have several)."""
        from lcom.hints import Hint

        scene = self._as_scene(task.scene)
        room_type = (task.info or {}).get("room_type")
        if room_type is None:
            return []
        w = scene.gridmap.width
        cells = [y * w + x for r in scene.rooms if r.type == room_type
                 for y in range(r.y0, r.y1 + 1) for x in range(r.x0, r.x1 + 1)]
        return [Hint(f"it is in the {room_type}", tuple(cells))]

    def close(self) -> None:
        for r in (self._renderer, self._depth_renderer):
            if r is not None:
                r.close()
        self._renderer = self._depth_renderer = None
        self._scene = None
