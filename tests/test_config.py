"""lcom.config: the schema's defaults come from the core's classes, a wrong value fails at compose time with
its key, calibrations are borrowed by name, and the command line reports composition errors on one line."""

import dataclasses
import subprocess
import sys

import pytest

from lcom.config import FanConfig, LimitsConfig, RewardsConfig, check_sections, compose, detector_calibration
from lcom.episode import Limits
from lcom.fan import FanParams
from lcom.problem import Rewards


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
    from lcom import hookimpl
    from lcom import plugins as plugins_mod
    from lcom.plugins import PluginHost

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
    ("lcom", ["detector=nope"], "Available options in 'detector': hu, perfect, simulated, vild"),
    ("lcom", ["env=grid", "planner.bogus=1"], "planner.bogus"),
    ("lcom.stats", ["detector=nope"], "Available options in 'detector'"),
    ("lcom.train", ["train.nokey=1"], "train.nokey"),
    # a plugin's structured config: a wrong type fails at compose time naming the key ...
    ("lcom", ["env.width=abc"], "full_key: env.width"),
    ("lcom", ["env=grid", "env.n_tasks=many"], "full_key: env.n_tasks"),
    ("lcom", ["env=grid", "detector=simulated", "detector.p_high=abc"], "full_key: detector.p_high"),
    ("lcom", ["detector.proposals.min_area=tiny"], "full_key: detector.proposals.min_area"),
    ("lcom.stats", ["detector.min_pixels=few"], "full_key: detector.min_pixels"),
    # ... and a bad value when its dataclass checks it (lcom.config.check_sections), before the run starts
    ("lcom", ["env.width=-5"], "env.width must be an integer >= 1 (image width in pixels), got -5"),
    ("lcom", ["env.suite=nope"], "unknown env.suite 'nope'; choose one of paper, large, big, smoke"),
    ("lcom", ["env=grid", "detector=simulated", "detector.p_high=2"], "detector.p_high must be a probability"),
    ("lcom", ["detector.backend=clip4"], "unknown ViLD embedding backend detector.backend='clip4'"),
    ("lcom.stats", ["detector.component=biggest"], "detector.component must be 'total', 'peak' or 'all'"),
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

    from lcom import hookimpl
    from lcom import plugins as plugins_mod
    from lcom.plugins import PluginError, PluginHost, yaml_default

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
