"""``env=household``: the embedded household simulator as an lcom :class:`~lcom.plugin.interfaces.Environment`."""

from __future__ import annotations

import os
import random
from typing import Any, Sequence

import numpy as np

from lcom.api import Camera, Environment, Frame, Pose, Task, group_tasks, robot_camera_pose

from ...checks import fan_option
from .scene import Scene, SceneError
from .settings import HouseholdConfig
from .suites import build_suite, derive_seed, scene_tasks


class HouseholdEnv(Environment):
    """Procedural household rooms rendered RGB-D + instance masks with MuJoCo.

    Keyword options: the fields of :class:`~.settings.HouseholdConfig`
    (``env.<key>=value``; their types, defaults, meanings and checks live
    there, docs/household.md explains them). In short: ``suite`` or
    ``scene_files`` (+ ``targets_per_scene``) choose the tasks; ``width``,
    ``height``, ``hfov_deg``, ``camera_height``, ``pitch_deg`` the robot
    camera (:func:`lcom.model.camera.robot_camera_pose`); ``depth_noise`` (std =
    ``depth_noise · z`` m) and ``rgb_noise`` (0–255 units) are seeded per
    task; ``segmentation`` renders ground-truth instance masks (a second
    pass, ~40 % of the frame time; image detectors do not need them);
    ``fan``: the core's fan parameters, so that targets are only those some
    reachable pose can see (null: any target); ``depth_camera``: null (depth
    from the RGB camera), or a separate depth camera as on a robot
    (``{width, height, hfov_deg, offset}``, offset ``[right, down, forward]``
    metres in the RGB camera's frame): frames then carry that camera's depth
    and ``depth_camera``; detectors register it into the RGB image
    (:mod:`lcom.model.registration`). ``objects`` / ``split``: catalogued mesh
    objects in the rooms and the split their targets come from; ``catalogue``: your
    own catalogue files; ``world``: ``assets`` dresses the rooms with the packs' textures.
    """

    renders_images = True

    def __init__(self, **options):
        options.pop("name", None)
        cfg = HouseholdConfig(**options)
        self.suite = cfg.suite
        scene_files = cfg.scene_files
        if isinstance(scene_files, str):
            scene_files = ([os.path.join(scene_files, f) for f in sorted(os.listdir(scene_files))
                            if f.endswith(".json")] if os.path.isdir(scene_files) else [scene_files])
        self.scene_files = list(scene_files or [])
        self.targets_per_scene = int(cfg.targets_per_scene)
        self.width, self.height, self.hfov_deg = int(cfg.width), int(cfg.height), float(cfg.hfov_deg)
        self.camera_height, self.pitch_deg = float(cfg.camera_height), float(cfg.pitch_deg)
        self.depth_noise, self.rgb_noise = float(cfg.depth_noise), float(cfg.rgb_noise)
        self.segmentation = bool(cfg.segmentation)
        self.fan_params = fan_option("env.fan", cfg.fan)  # None: no visibility filter on the targets
        self.depth_camera = None
        dc = cfg.depth_camera
        if dc is not None:  # a separate depth camera; its null keys take the RGB camera's
            self.depth_camera = {"width": int(self.width if dc.width is None else dc.width),
                                 "height": int(self.height if dc.height is None else dc.height),
                                 "hfov_deg": float(self.hfov_deg if dc.hfov_deg is None else dc.hfov_deg),
                                 "offset": list(dc.offset)}
        self._renderer = None
        self._depth_renderer = None
        self._task: Task | None = None
        self._scene: Scene | None = None
        self._rng = np.random.default_rng(0)
        self.objects, self.split, self.world = cfg.objects, cfg.split, cfg.world
        if cfg.catalogue is not None:  # the user's own objects (docs/household.md, "Your own objects")
            from .assets import use_catalogue

            use_catalogue(*([cfg.catalogue] if isinstance(cfg.catalogue, str) else cfg.catalogue))
        for path in self.scene_files:  # fail at construction, naming the file and field
            Scene.load(path)

    # ---------------------------------------------------------------- tasks
    def tasks(self, n: int | None, seed: int, targets: int = 1) -> Sequence[Task]:
        if not self.scene_files:
            return build_suite(self.suite, seed, n, fan=self.fan_params, objects=self.objects, split=self.split,
                               world=self.world, targets=targets)
        out: list[Task] = []
        for i, path in enumerate(self.scene_files):
            if n is not None and len(out) >= n:
                break
            scene = Scene.load(path)
            rng = random.Random(derive_seed("files", seed, i))
            name = os.path.splitext(os.path.basename(path))[0]
            room = scene_tasks(scene, max(self.targets_per_scene, targets), rng, f"household-file-{name}",
                               fan=self.fan_params, split=None if self.split == "all" else self.split)
            out.extend(room if targets == 1 else group_tasks(room, targets))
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
        from lcom.api import Hint

        scene = self._as_scene(task.scene)
        room_type = (task.info or {}).get("room_type")
        if room_type is None:
            return []
        w = scene.gridmap.width
        cells = [y * w + x for r in scene.rooms if r.type == room_type
                 for y in range(r.y0, r.y1 + 1) for x in range(r.x0, r.x1 + 1)]
        return [Hint(f"it is in the {room_type}", tuple(cells))]

    def correlation_prior(self, task, confidence: float):
        """b₀ from the learned co-occurrence of the target's category with the furniture (:mod:`.cooccurrence`)."""
        from .cooccurrence import correlation_prior

        category = (task.info or {}).get("category")
        if category is None:
            return None
        return correlation_prior(self._as_scene(task.scene), category, confidence)

    def correlated_object(self, task, choice: str):
        """The object searched for beside the target (``correlated=``, :func:`.cooccurrence.correlated_object`)."""
        from .cooccurrence import correlated_object

        return correlated_object(self._as_scene(task.scene), task.info or {}, choice)

    def correlated_categories(self) -> list[str]:
        """The categories ``correlated=<category>`` may name: those of the co-occurrence table."""
        from .cooccurrence import load_table

        return sorted(load_table().targets)

    def close(self) -> None:
        for r in (self._renderer, self._depth_renderer):
            if r is not None:
                r.close()
        self._renderer = self._depth_renderer = None
        self._scene = None
