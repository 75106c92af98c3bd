"""lcom.run.config: the schema's defaults come from the core's classes, a wrong value fails at compose time with
its key, calibrations are borrowed by name, and the command line reports composition errors on one line."""

import dataclasses
import subprocess
import sys
from pathlib import Path

import pytest

from lcom.model.fan import FanParams
from lcom.model.problem import Rewards
from lcom.run.config import (
    FanConfig,
    LimitsConfig,
    RewardsConfig,
    check_sections,
    compose,
    detector_calibration,
)
from lcom.run.episode import Limits


@pytest.mark.parametrize("schema,core", [(FanConfig, FanParams), (LimitsConfig, Limits), (RewardsConfig, Rewards)])
def test_schema_sections_are_the_core_classes_fields_and_defaults(schema, core):
    assert dataclasses.asdict(schema()) == dataclasses.asdict(core())
    assert [f.name for f in dataclasses.fields(schema)] == [f.name for f in dataclasses.fields(core)]


def test_composed_sections_build_the_core_classes():
    cfg = compose(["fan.max_range=3.5", "limits.max_steps=7", "rewards.look=-3"])
    assert FanParams(**cfg.fan).max_range == 3.5 and Limits(**cfg.limits).max_steps == 7
    assert Rewards(**cfg.rewards) == Rewards(look=-3.0)


@pytest.mark.parametrize("override,key", [("tasks=abc", "tasks"), ("fan.max_range=far", "fan.max_range"),
                                          ("limits.max_finds=1.5", "limits.max_finds"), ("nokey=1", "nokey")])
def test_a_wrong_type_or_unknown_key_fails_at_compose_time_naming_the_key(override, key):
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    with pytest.raises((HydraException, OmegaConfBaseException)) as e:
        compose([override])
    assert key in str(e.value) + str(e.value.__cause__)


def test_detector_calibration_is_borrowed_by_name():
    cal = detector_calibration("vild")
    assert set(cal["static"]) == {"sigma", "tpr", "tnr"} and "evidence" in cal
    assert cal == dict(compose(["detector=vild"]).detector.calibration)


def test_a_detector_without_calibration_cannot_be_borrowed(monkeypatch):
    from lcom.api import hookimpl
    from lcom.plugin import host as plugins_mod
    from lcom.plugin.host import PluginHost

    class Bare:
        @hookimpl
        def lcom_register_detectors(self, register):
            register("bare", object, config={"threshold": 1})

    monkeypatch.setattr(plugins_mod, "_HOST", PluginHost(extra=[("bare", Bare())]))
    with pytest.raises(ValueError, match="no calibration.*python -m lcom.stats detector=bare"):
        detector_calibration("bare")
    with pytest.raises(plugins_mod.PluginNotFoundError, match="vild"):  # an unknown name lists the installed ones
        detector_calibration("nosuch")


@pytest.mark.parametrize("module,args,needle", [
    ("lcom", ["tasks=abc"], "full_key: tasks"),
    ("lcom", ["detector=nope"], "Available options in 'detector': clipseg, hu, hu_mixed, owl, perfect, simulated, vild, vild_clip, vild_mixed"),
    ("lcom", ["env=grid", "planner.bogus=1"], "planner.bogus"),
    ("lcom.tools.stats", ["detector=nope"], "Available options in 'detector'"),
    ("lcom.tools.train", ["train.nokey=1"], "train.nokey"),
    # a plugin's structured config: a wrong type fails at compose time naming the key ...
    ("lcom", ["env.width=abc"], "full_key: env.width"),
    ("lcom", ["env=grid", "env.n_tasks=many"], "full_key: env.n_tasks"),
    ("lcom", ["env=grid", "detector=simulated", "detector.p_high=abc"], "full_key: detector.p_high"),
    ("lcom", ["detector.proposals.min_area=tiny"], "full_key: detector.proposals.min_area"),
    ("lcom.tools.stats", ["detector.min_pixels=few"], "full_key: detector.min_pixels"),
    # ... and a bad value when its dataclass checks it (lcom.run.config.check_sections), before the run starts
    ("lcom", ["env.width=-5"], "env.width must be an integer >= 1 (image width in pixels), got -5"),
    ("lcom", ["env.suite=nope"], "unknown env.suite 'nope'; choose one of paper, large, big, smoke"),
    ("lcom", ["env=grid", "detector=simulated", "detector.p_high=2"], "detector.p_high must be a probability"),
    ("lcom", ["detector.backend=clip4"], "unknown ViLD embedding backend detector.backend='clip4'"),
    ("lcom.tools.stats", ["detector.component=biggest"], "detector.component must be 'total', 'peak' or 'all'"),
    ("lcom", ["-m", "env=grid", "detector=simulated", "planner=greedy", "env.width=-5", "hydra.sweep.dir=__TMP__"],
     "env.width must be an integer >= 6"),  # a multirun's job: the same line when the plugin is built
])
def test_the_command_line_reports_a_composition_error_on_one_line(module, args, needle, tmp_path):
    args = [a.replace("__TMP__", str(tmp_path / "sweep")) for a in args]
    r = subprocess.run([sys.executable, "-m", module, *args], capture_output=True, text=True, timeout=120,
                       cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    lines = [ln for ln in r.stderr.strip().splitlines() if "[HYDRA]" not in ln]  # a multirun logs its jobs
    assert len(lines) == 1 and lines[0].startswith("error: ") and needle in lines[0], r.stderr


def test_a_plugins_dataclass_config_composes_with_its_fitted_data_from_a_yaml(monkeypatch, tmp_path):
    """The pattern of the built-in detectors, for a third party: options in a dataclass, data in a YAML."""
    from dataclasses import dataclass
    from typing import Any

    from omegaconf import OmegaConf

    from lcom.api import hookimpl
    from lcom.plugin import host as plugins_mod
    from lcom.plugin.host import PluginError, PluginHost, yaml_default

    (tmp_path / "blob.yaml").write_text("calibration:\n  static: {sigma: 1.0, tpr: 0.7, tnr: 0.8}\n  threshold: 0.5\n")

    @dataclass
    class BlobConfig:
        name: str = "blob"
        threshold: float = 0.5
        calibration: Any = yaml_default(tmp_path / "blob.yaml")

        def __post_init__(self):
            if not 0 <= self.threshold <= 1:
                raise ValueError(f"detector.threshold must be in [0, 1], got {self.threshold}")

    class Blob:
        @hookimpl
        def lcom_register_detectors(self, register):
            register("blob", object, config=BlobConfig)

    monkeypatch.setattr(plugins_mod, "_HOST", PluginHost(extra=[("blob", Blob())]))
    cfg = compose(["detector=blob", "detector.threshold=0.25"])
    assert OmegaConf.to_container(cfg.detector) == {"name": "blob", "threshold": 0.25, "calibration": {
        "static": {"sigma": 1.0, "tpr": 0.7, "tnr": 0.8}, "threshold": 0.5}}
    assert detector_calibration("blob")["threshold"] == 0.5
    with pytest.raises(ValueError, match="detector.threshold must be in"):
        check_sections(compose(["detector=blob", "detector.threshold=2"]))
    with pytest.raises(PluginError, match="has no 'evidence' section"):
        yaml_default(tmp_path / "blob.yaml", "evidence").default_factory()


# ----------------------------------------------------------------------------------------------------------
# in process: the derived schema classes, the ConfigStore entries, composition, the checks, borrowed calibrations


def test_config_of_copies_fields_resolved_types_and_defaults():
    from lcom.run import config

    @dataclasses.dataclass(frozen=True)
    class Knob:
        turns: "int" = 3  # a string annotation (as under `from __future__ import annotations`)
        label: "str | None" = None

    made = config._config_of(Knob)
    assert made.__name__ == "KnobConfig"
    assert [(f.name, f.type, f.default) for f in dataclasses.fields(made)] == [("turns", int, 3),
                                                                              ("label", str | None, None)]
    assert made(turns=5).turns == 5 and not made.__dataclass_params__.frozen  # a Hydra node can set it
    assert FanConfig.__name__ == "FanParamsConfig" and LimitsConfig.__name__ == "LimitsConfig"


def test_config_dir_is_the_installed_conf_folder():
    from pathlib import Path

    from lcom.run.config import config_dir

    d = Path(config_dir())
    assert d.is_absolute() and d == d.resolve()
    assert {"config.yaml", "stats.yaml", "train.yaml"} <= {p.name for p in d.iterdir()}


@pytest.fixture
def store():
    """Hydra's ConfigStore; the groups' entries that a test adds are removed afterwards."""
    from hydra.core.config_store import ConfigStore

    repo = ConfigStore.instance().repo
    before = {g: set(repo[g]) for g in ("detector", "planner", "env", "train") if g in repo}
    yield repo
    for g in ("detector", "planner", "env", "train"):
        for name in set(repo.get(g, {})) - before.get(g, set()):
            del repo[g][name]


@pytest.fixture
def only(monkeypatch):
    """A plugin host holding only the given plugin (no entry points: nothing else to store or look up)."""
    import importlib.metadata

    from lcom.plugin.host import PluginHost

    monkeypatch.setattr(importlib.metadata, "entry_points", lambda **kw: [])
    return lambda plugin: PluginHost(extra=[("t", plugin)])


def test_register_schema_stores_the_schema_and_every_plugins_config(store, only, tmp_path, monkeypatch):
    from omegaconf import OmegaConf

    from lcom.api import hookimpl
    from lcom.run import config

    @dataclasses.dataclass
    class PlanCfg:
        name: str = "plan_x"
        depth: int = 2

    class Plugin:
        @hookimpl
        def lcom_register_detectors(self, register):
            register("det_x", object, config={"threshold": 1}, train_config={"epochs": 2})
            register("det_y", object)  # no config: only its name
            register("det_conf", object, config={"threshold": 3}, train_config={"epochs": 4})

        @hookimpl
        def lcom_register_planners(self, register):
            register("plan_x", object, config=PlanCfg, train_config=PlanCfg)

        @hookimpl
        def lcom_register_environments(self, register):
            register("env_x", object, config={"width": 7})

    # a YAML in conf/ takes precedence over a plugin's registered config (stored nowhere then)
    (tmp_path / "detector").mkdir()
    (tmp_path / "train").mkdir()
    (tmp_path / "detector" / "det_conf.yaml").write_text("name: det_conf\n")
    (tmp_path / "train" / "det_conf.yaml").write_text("epochs: 1\n")
    monkeypatch.setattr(config, "config_dir", lambda: str(tmp_path))
    store.pop("lcom_schema.yaml", None)
    config.register_schema(only(Plugin()))
    assert OmegaConf.get_type(store["lcom_schema.yaml"].node) is config.LcomConfig
    node = lambda g, n: OmegaConf.to_container(store[g][f"{n}.yaml"].node)  # noqa: E731
    assert node("detector", "det_x") == {"name": "det_x", "threshold": 1}
    assert node("detector", "det_y") == {"name": "det_y"}
    assert node("train", "det_x") == {"epochs": 2}
    assert node("env", "env_x") == {"name": "env_x", "width": 7}
    assert OmegaConf.get_type(store["planner"]["plan_x.yaml"].node) is PlanCfg
    assert OmegaConf.get_type(store["train"]["plan_x.yaml"].node) is PlanCfg
    assert "det_conf.yaml" not in store["detector"] and "det_conf.yaml" not in store["train"]
    assert "det_y.yaml" not in store["train"]


def test_register_schema_stores_an_entry_again_only_when_its_source_changed(store, only):
    """Every compose registers; an entry already stored from the same config object is kept as it is."""
    from omegaconf import OmegaConf

    from lcom.api import hookimpl
    from lcom.run import config

    cfg_a, cfg_b = {"threshold": 1}, {"threshold": 2}

    class Plugin:
        source = cfg_a

        @hookimpl
        def lcom_register_detectors(self, register):
            register("det_memo", object, config=Plugin.source)

    host = only(Plugin())
    config.register_schema(host)
    first = store["detector"]["det_memo.yaml"]
    config.register_schema(host)
    assert store["detector"]["det_memo.yaml"] is first  # the same source: not converted again
    Plugin.source = cfg_b  # another config object: stored again, with its values
    config.register_schema(only(Plugin()))
    assert OmegaConf.to_container(store["detector"]["det_memo.yaml"].node) == {"name": "det_memo", "threshold": 2}
    del store["detector"]["det_memo.yaml"]  # an entry removed from the store (a test's cleanup) comes back
    config.register_schema(only(Plugin()))
    assert OmegaConf.to_container(store["detector"]["det_memo.yaml"].node)["threshold"] == 2


def test_register_schema_uses_the_process_wide_host_by_default(store, only, monkeypatch):
    from lcom.api import hookimpl
    from lcom.plugin import host as plugins_mod
    from lcom.run import config

    class Plugin:
        @hookimpl
        def lcom_register_planners(self, register):
            register("plan_default_host", object)

    monkeypatch.setattr(plugins_mod, "_HOST", only(Plugin()))
    config.register_schema()
    assert "plan_default_host.yaml" in store["planner"]


def test_compose_passes_the_config_name_and_returns_hydra_config_when_asked():
    cfg = compose(["limit=3"], config_name="stats", return_hydra_config=True)
    assert cfg.hydra.job.config_name == "stats" and cfg.limit == 3 and cfg.split == "test"


def test_check_sections_checks_the_train_and_env_sections_too():
    with pytest.raises(ValueError, match="epochs"):
        check_sections(compose(["detector=hu", "train.epochs=0"], config_name="train"))
    with pytest.raises(ValueError, match="env.width"):
        check_sections(compose(["env.width=-5"]))
    check_sections({"env": {"width": -5}})  # not a composed config: nothing to check


def test_a_calibration_in_a_conf_yaml_is_borrowed_resolved(tmp_path, monkeypatch):
    from lcom.run import config

    (tmp_path / "detector").mkdir()
    (tmp_path / "detector" / "cam.yaml").write_text(
        "name: cam\ns: 0.7\ncalibration:\n  static: {sigma: 1.0, tpr: '${s}', tnr: 0.9}\n  threshold: 0.5\n")
    (tmp_path / "detector" / "listy.yaml").write_text("- a\n- b\n")
    monkeypatch.setattr(config, "config_dir", lambda: str(tmp_path))
    assert detector_calibration("cam") == {"static": {"sigma": 1.0, "tpr": 0.7, "tnr": 0.9}, "threshold": 0.5}
    with pytest.raises(ValueError, match="'listy' has no calibration section"):
        detector_calibration("listy")


def test_a_calibration_from_a_structured_config_is_a_plain_dict(only, monkeypatch):
    from typing import Any

    from lcom.api import hookimpl
    from lcom.plugin import host as plugins_mod

    @dataclasses.dataclass
    class CamConfig:
        name: str = "cam2"
        calibration: Any = dataclasses.field(default_factory=lambda: {"static": {"sigma": 2.0}, "threshold": 1.0})

    class Plugin:
        @hookimpl
        def lcom_register_detectors(self, register):
            register("cam2", object, config=CamConfig)
            register("cam3", object)  # no config at all
            register("cam4", object, config={"calibration": {"threshold": 0.1}})

    monkeypatch.setattr(plugins_mod, "_HOST", only(Plugin()))
    cal = detector_calibration("cam2")
    assert cal == {"static": {"sigma": 2.0}, "threshold": 1.0} and type(cal) is dict
    assert detector_calibration("cam4") == {"threshold": 0.1}
    with pytest.raises(ValueError, match="'cam3' has no calibration"):
        detector_calibration("cam3")


# ---------------------------------------------------------------------------- the range table (RANGES)


def test_the_range_table_covers_every_numeric_option_of_the_schema():
    """One table: every int/float key outside the plugins' sections has a range, and every range a key."""
    from omegaconf import OmegaConf

    from lcom.run.config import RANGES

    cfg = OmegaConf.to_container(compose(["env=grid"]))
    numeric = set()

    def walk(node, prefix=""):
        for k, v in node.items():
            key = prefix + k
            if isinstance(v, dict):
                walk(v, key + ".")
            elif isinstance(v, (int, float)) and not isinstance(v, bool) or key in ("tasks", "limits.max_seconds"):
                numeric.add(key)

    walk({k: v for k, v in cfg.items() if k not in ("env", "detector", "planner")})  # plugins check their own
    assert numeric == set(RANGES)


def test_range_membership_by_hand():
    from lcom.run.config import Range

    r = Range(0, 1, low_open=True)
    assert [v in r for v in (0, 1e-9, 0.5, 1, 1.0000001, float("nan"), None, True, "0.5")] == [
        False, True, True, True, False, False, False, False, False]
    assert [v in Range(1, null="all") for v in (0, 1, 10**9, None)] == [False, True, True, True]
    assert [v in Range(high=0, high_open=True) for v in (-1e9, -0.1, 0, float("-inf"))] == [True, True, False, True]
    assert Range(0, 1, high_open=True).text("delta") == "delta in [0, 1)"
    assert Range(0, low_open=True, null="no limit").text("x") == "x > 0, or null for no limit"
    assert Range(high=0).text("rewards.move") == "rewards.move <= 0"


@pytest.mark.parametrize("override, line", [
    ("limits.max_seconds=-1", "limits.max_seconds=-1.0 is out of range; give limits.max_seconds > 0, or null for no "
                              "time limit"),
    ("limits.max_seconds=0", "limits.max_seconds=0.0 is out of range"),
    ("hint_confidence=2", "hint_confidence=2.0 is out of range; give hint_confidence in [0, 1]"),
    ("hint_confidence=-1", "hint_confidence=-1.0 is out of range; give hint_confidence in [0, 1]"),
    ("tasks=0", "tasks=0 is out of range; give tasks >= 1, or null for the whole suite"),
    ("repeats=0", "give repeats >= 1"),
    ("seed=-1", "seed=-1 is out of range; give seed >= 0"),
    ("limits.max_steps=0", "give limits.max_steps >= 1"),
    ("limits.max_finds=0", "give limits.max_finds >= 1"),
    ("fan.fov_deg=0", "give fan.fov_deg in (0, 360]"),
    ("fan.fov_deg=361", "fan.fov_deg=361.0 is out of range"),
    ("fan.min_range=-0.5", "give fan.min_range >= 0"),
    ("fan.max_range=0", "give fan.max_range > 0"),
    ("discount=0", "give discount in (0, 1]"),
    ("discount=1.5", "discount=1.5 is out of range"),
    ("delta=1", "give delta in [0, 1)"),
    ("delta=nan", "delta=nan is out of range"),
    ("rewards.move=1", "give rewards.move <= 0"),
    ("rewards.look=0.5", "give rewards.look <= 0"),
    ("rewards.find_success=0", "give rewards.find_success > 0"),
    ("rewards.find_failure=5", "give rewards.find_failure <= 0"),
    ("resume=yes", "resume=yes is not one of true, false, wait"),
    ("resume=1", "resume=1 is not one of true, false, wait"),
])
def test_check_values_refuses_each_out_of_range_value_naming_key_range_and_value(override, line):
    from lcom.run.config import check_values

    with pytest.raises(ValueError) as e:
        check_values(compose(["env=grid", override]))
    assert line in str(e.value)


@pytest.mark.parametrize("override", ["limits.max_seconds=null", "limits.max_seconds=0.5", "hint_confidence=0",
                                      "hint_confidence=1", "tasks=null", "tasks=1", "seed=0", "discount=1",
                                      "delta=0", "fan.fov_deg=360", "fan.min_range=0", "rewards.look=0",
                                      "resume=true", "resume=false", "resume=wait"])
def test_check_values_accepts_the_ends_of_each_range(override):
    from lcom.run.config import check_values

    check_values(compose(["env=grid", override]))


def test_every_shipped_experiment_is_within_the_ranges():
    from lcom.run.config import check_values, config_dir

    names = sorted(p.stem for p in (Path(config_dir()) / "experiment").glob("*.yaml"))
    assert "paper" in names
    for name in names:
        check_values(compose([f"+experiment={name}"]))


@pytest.mark.parametrize("override, says", [
    ("limits.max_seconds=-1", "limits.max_seconds=-1.0 is out of range"),
    ("hint_confidence=2", "hint_confidence=2.0 is out of range; give hint_confidence in [0, 1]"),  # on grid too
    ("hint_confidence=-1", "hint_confidence=-1.0 is out of range"),
])
def test_the_command_refuses_an_out_of_range_value_before_any_work(tmp_path, override, says):
    r = subprocess.run([sys.executable, "-m", "lcom", "env=grid", "detector=simulated", "planner=greedy", "tasks=1",
                        override, f"hydra.run.dir={tmp_path}/run"], capture_output=True, text=True, timeout=120,
                       cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ") and says in lines[0], r.stderr
    assert r.stdout == "" and not (tmp_path / "run").exists()  # no progress bar, no run directory


def test_a_run_directory_that_cannot_be_created_is_one_line_before_hydra_makes_it(tmp_path):
    (tmp_path / "file").write_text("x")
    for bad in ("/proc/forbidden/x", str(tmp_path / "file" / "run")):
        r = subprocess.run([sys.executable, "-m", "lcom", "env=grid", "detector=simulated", "planner=greedy",
                            "tasks=1", f"hydra.run.dir={bad}"], capture_output=True, text=True, timeout=120,
                           cwd=tmp_path)
        assert r.returncode == 2, r.stderr
        lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
        assert len(lines) == 1 and lines[0].startswith(f"error: hydra.run.dir={bad} cannot be created"), r.stderr
        assert "pick a writable hydra.run.dir" in lines[0] and "Traceback" not in r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]  # the check leaves nothing behind


def test_a_multiruns_sweep_dir_that_cannot_be_created_is_one_line(tmp_path):
    r = subprocess.run([sys.executable, "-m", "lcom", "-m", "env=grid", "seed=0,1", "hydra.sweep.dir=/proc/x/y"],
                       capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert r.stderr.splitlines() == ["error: hydra.sweep.dir=/proc/x/y cannot be created or written (No such file or "
                                     "directory in /proc); pick a writable hydra.sweep.dir"]


def test_the_schemas_missing_marker_is_omegaconfs():
    import omegaconf

    from lcom.run import config

    assert config.MISSING == omegaconf.MISSING
    assert omegaconf.OmegaConf.is_missing(omegaconf.OmegaConf.structured(config.LcomConfig), "env")
