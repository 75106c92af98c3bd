"""``env=household``'s options: one dataclass holds each option's type, default, meaning and check.

It is the environment's structured config: the plugin registers it (Hydra
then rejects a wrong type at compose time, naming the key), and
:class:`~.env.HouseholdEnv` builds one from its keyword arguments, so the
value checks of ``__post_init__`` run for every way of building the
environment. docs/household.md explains the defaults.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

from ...checks import RUN_FAN, integer, number, number_list, optional_integer
from .assets import SPLIT_CHOICES
from .generate import OBJECT_KINDS
from .suites import SUITES, UnknownSuiteError


@dataclass
class DepthCameraConfig:
    """A separate depth camera, as on a robot (``env.depth_camera``); null keys take the RGB camera's."""

    width: int | None = None  # pixels; null: the RGB image's
    height: int | None = None
    hfov_deg: float | None = None  # horizontal field of view; null: the RGB camera's
    offset: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])  # [right, down, forward] m, RGB frame

    def __post_init__(self) -> None:
        optional_integer("env.depth_camera.width", self.width, 1, " (pixels)")
        optional_integer("env.depth_camera.height", self.height, 1, " (pixels)")
        number("env.depth_camera.hfov_deg", self.hfov_deg, 1e-6, 179.9, "a field of view in (0, 180) degrees",
               optional=True)
        self.offset = number_list("env.depth_camera.offset", self.offset, 3, what="metres [right, down, forward]")


WORLDS = ("procedural", "assets")


@dataclass
class HouseholdConfig:
    """Every option of ``env=household`` (``env.<key>=value``)."""

    name: str = "household"
    suite: str = "paper"  # paper (15 rooms x 2 targets) | large (100 x 3) | big (64x64 houses) | smoke
    scene_files: Any = None  # JSON scene files, or a directory of them, instead of a suite (a path or a list)
    targets_per_scene: int = 2  # with scene_files
    width: int = 320  # image size: a 0.1 m mug spans ~4 px at 4 m with 90 deg
    height: int = 240
    hfov_deg: float = 90.0  # = the fan's field of view
    camera_height: float = 1.1  # metres
    pitch_deg: float = 20.0  # tilted down
    depth_noise: float = 0.0  # depth std = depth_noise * z (m)
    rgb_noise: float = 0.0  # pixel noise std (0..255)
    segmentation: bool = True  # ground-truth instance masks in every frame (a second render pass)
    fan: Any = RUN_FAN  # targets only where some reachable pose can see them (the run's fan)
    # a separate depth camera: {width, height, hfov_deg, offset: [right, down, forward] m} (DepthCameraConfig's keys;
    # typed Any, as OmegaConf 2.3 cannot override a null Optional[Dict] node with a dict); null: the RGB camera's depth
    depth_camera: Any = None
    objects: str = "primitives"  # primitives (the built-in library) | assets (catalogued mesh objects) | mixed
    split: str = "all"  # with assets/mixed: the targets' split: train | heldout_asset | heldout_category | heldout | all
    catalogue: Any = None  # your own catalogue file(s) (`... household.catalogue add`), beside the shipped one
    world: str = "procedural"  # procedural (flat-coloured rooms) | assets (the packs' floor, wall, wood textures)

    def __post_init__(self) -> None:
        if self.objects not in OBJECT_KINDS:
            raise ValueError(f"unknown env.objects {self.objects!r}; choose one of {', '.join(OBJECT_KINDS)}")
        if self.split not in SPLIT_CHOICES:
            raise ValueError(f"unknown env.split {self.split!r}; choose one of {', '.join(SPLIT_CHOICES)}")
        if self.world not in WORLDS:
            raise ValueError(f"unknown env.world {self.world!r}; choose one of {', '.join(WORLDS)}")
        cat = self.catalogue
        if cat is not None and not isinstance(cat, str) and not (
                isinstance(cat, (list, tuple)) and all(isinstance(f, str) for f in cat)):
            raise ValueError(f"env.catalogue must be a catalogue file, a list of them, or null, got {cat!r}")
        if self.suite not in SUITES:
            raise UnknownSuiteError(f"unknown env.suite {self.suite!r}; choose one of {', '.join(SUITES)} "
                                    "(or give env.scene_files)")
        files = self.scene_files
        if files is not None and not isinstance(files, str) and not (
                isinstance(files, (list, tuple)) and all(isinstance(f, str) for f in files)):
            raise ValueError(f"env.scene_files must be a path (a JSON file or a directory of them), a list of paths, "
                             f"or null (use env.suite), got {files!r}")
        integer("env.targets_per_scene", self.targets_per_scene, 1)
        integer("env.width", self.width, 1, " (image width in pixels)")
        integer("env.height", self.height, 1, " (image height in pixels)")
        number("env.hfov_deg", self.hfov_deg, 1e-6, 179.9, "a horizontal field of view in (0, 180) degrees")
        number("env.camera_height", self.camera_height, 0.0, math.inf, "a height >= 0 in metres")
        number("env.pitch_deg", self.pitch_deg, -90.0, 90.0, "a pitch in [-90, 90] degrees (positive: down)")
        number("env.depth_noise", self.depth_noise, 0.0, math.inf, "a relative depth noise >= 0")
        number("env.rgb_noise", self.rgb_noise, 0.0, math.inf, "a pixel noise std >= 0 (0..255 units)")
        dc = self.depth_camera
        if dc is not None and not isinstance(dc, DepthCameraConfig):
            if dataclasses.is_dataclass(dc):
                dc = dataclasses.asdict(dc)
            if not hasattr(dc, "keys"):
                raise ValueError(f"env.depth_camera must be null or {{width, height, hfov_deg, offset}}, got {dc!r}")
            unknown = set(dc) - {"width", "height", "hfov_deg", "offset"}
            if unknown:
                raise ValueError(f"env.depth_camera has unknown keys {sorted(unknown)}; "
                                 "use width, height, hfov_deg, offset ([right, down, forward] metres)")
            self.depth_camera = DepthCameraConfig(**{k: v for k, v in dict(dc).items() if v is not None})
