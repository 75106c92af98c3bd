"""env=grid and env=household's structured configs (GridConfig, HouseholdConfig): the composed defaults are
the documented ones written out below, a wrong type fails at compose time naming the key, and a bad
value fails when the dataclass is built (at compose time through lcom.run.config.check_sections), naming the key."""

import pytest
from hydra.errors import HydraException
from omegaconf import OmegaConf
from omegaconf.errors import OmegaConfBaseException

from lcom.model.fan import FanParams
from lcom.run.config import check_sections, compose
from lcom_plugins.environments.grid import GridConfig, GridEnvironment
from lcom_plugins.environments.household import HouseholdEnv
from lcom_plugins.environments.household.settings import DepthCameraConfig, HouseholdConfig

FAN = {"fov_deg": 90.0, "min_range": 0.5, "max_range": 4.0}  # conf's fan section (FanParams' defaults)

# the documented defaults of env=grid and env=household, written out: the composed defaults must be these
PINNED_GRID = {"name": "grid", "maps": [], "width": 16, "height": 16, "n_tasks": 30, "furniture": 4, "fan": FAN,
               "dims": 2}
PINNED_HOUSEHOLD = {"name": "household", "suite": "paper", "scene_files": None, "targets_per_scene": 2, "width": 320,
                 "height": 240, "hfov_deg": 90.0, "camera_height": 1.1, "pitch_deg": 20.0, "depth_noise": 0.0,
                 "rgb_noise": 0.0, "segmentation": True, "fan": FAN, "depth_camera": None, "objects": "primitives",
                 "split": "all", "catalogue": None, "world": "procedural"}


@pytest.mark.parametrize("name,pinned,schema", [("grid", PINNED_GRID, GridConfig), ("household", PINNED_HOUSEHOLD,
                                                                             HouseholdConfig)])
def test_the_composed_defaults_are_the_pinned_values(name, pinned, schema):
    cfg = compose([f"env={name}"])
    assert OmegaConf.get_type(cfg.env) is schema
    assert OmegaConf.to_container(cfg.env, resolve=True) == pinned
    assert OmegaConf.to_container(compose([f"env={name}", "fan.max_range=3.0"]).env, resolve=True)["fan"] == \
        {**FAN, "max_range": 3.0}  # the env's fan is the run's


@pytest.mark.parametrize("env,override,key", [
    ("grid", "env.width=abc", "env.width"), ("grid", "env.n_tasks=1.5", "env.n_tasks"), ("grid", "env.maps=3", "env.maps"),
    ("grid", "env.furniture=[1]", "env.furniture"), ("grid", "env.nokey=1", "nokey"),
    ("household", "env.width=wide", "env.width"), ("household", "env.hfov_deg=wide", "env.hfov_deg"),
    ("household", "env.segmentation=maybe", "env.segmentation"),
    ("household", "env.targets_per_scene=2.5", "env.targets_per_scene"), ("household", "env.bogus=1", "bogus"),
])
def test_a_wrong_type_fails_at_compose_time_naming_the_key(env, override, key):
    with pytest.raises((HydraException, OmegaConfBaseException)) as e:
        compose([f"env={env}", override])
    assert key in str(e.value) + str(e.value.__cause__)


@pytest.mark.parametrize("env,override,message", [
    ("grid", "env.width=4", "env.width must be an integer >= 6"),
    ("grid", "env.n_tasks=0", "env.n_tasks must be an integer >= 1"),
    ("grid", "env.furniture=-1", "env.furniture must be an integer >= 0"),
    ("grid", "env.dims=4", "env.dims must be 2 (cells) or 3 (voxels"),
    ("household", "env.width=-5", "env.width must be an integer >= 1 (image width in pixels), got -5"),
    ("household", "env.suite=nope", "unknown env.suite 'nope'; choose one of paper, large, big, smoke"),
    ("household", "env.hfov_deg=180", "env.hfov_deg must be a horizontal field of view in (0, 180)"),
    ("household", "env.depth_noise=-0.1", "env.depth_noise must be"),
    ("household", "env.scene_files=3", "env.scene_files must be a path"),
    ("household", "env.depth_camera={bogus:1}", "env.depth_camera has unknown keys ['bogus']"),
    ("household", "env.depth_camera={offset:[1,2]}", "env.depth_camera.offset must be a list of 3"),
    ("household", "env.depth_camera={width:0}", "env.depth_camera.width must be an integer >= 1"),
    ("household", "env.objects=clay", "unknown env.objects 'clay'; choose one of primitives, assets, mixed"),
    ("household", "env.split=test", "unknown env.split 'test'; choose one of train, heldout_asset, heldout_category"),
    ("household", "env.world=moon", "unknown env.world 'moon'; choose one of procedural, assets"),
    ("household", "env.catalogue=3", "env.catalogue must be a catalogue file"),
])
def test_a_bad_value_fails_when_the_config_is_checked_naming_the_key(env, override, message):
    cfg = compose([f"env={env}", override])  # the type is right: composing succeeds
    with pytest.raises(ValueError) as e:
        check_sections(cfg)
    assert message in str(e.value)
    kw = OmegaConf.to_container(cfg.env, resolve=True)
    kw.pop("name")
    factory = GridEnvironment if env == "grid" else HouseholdEnv
    with pytest.raises(ValueError) as built:
        factory(**kw)  # the same check when the plugin is built, however it is built
    assert message in str(built.value)


def test_built_in_python_the_defaults_are_the_pinned_constructor_defaults():
    grid = GridEnvironment()
    assert (grid.width, grid.height, grid.n_tasks, grid.furniture, grid.map_files) == (16, 16, 30, 4, [])
    assert grid.fan_params == FanParams()  # fan unresolved (no run) or null: FanParams' defaults
    assert GridEnvironment(fan={"max_range": 3.0}).fan_params == FanParams(max_range=3.0)
    house = HouseholdEnv()
    assert (house.suite, house.width, house.height, house.hfov_deg, house.camera_height, house.pitch_deg) == \
        ("paper", 320, 240, 90.0, 1.1, 20.0)
    assert house.fan_params is None and house.depth_camera is None and house.segmentation is True
    assert HouseholdEnv(fan=FAN).fan_params == FanParams()
    with pytest.raises(TypeError, match="bogus"):
        HouseholdEnv(bogus=1)


def test_a_depth_camera_takes_the_rgb_cameras_values_for_its_missing_keys():
    cfg = compose(["env=household", "env.width=160", "env.height=120", "env.depth_camera={width:80,offset:[0.05,0,0]}"])
    kw = OmegaConf.to_container(cfg.env, resolve=True)
    kw.pop("name")
    env = HouseholdEnv(**kw)
    assert env.depth_camera == {"width": 80, "height": 120, "hfov_deg": 90.0, "offset": [0.05, 0.0, 0.0]}
    assert HouseholdEnv(depth_camera=DepthCameraConfig(hfov_deg=70.0)).depth_camera == \
        {"width": 320, "height": 240, "hfov_deg": 70.0, "offset": [0.0, 0.0, 0.0]}
