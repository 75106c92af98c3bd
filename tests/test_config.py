"""lcom.config: the schema's defaults come from the core's classes, a wrong value fails at compose time with
its key, calibrations are borrowed by name, and the command line reports composition errors on one line."""

import dataclasses
import subprocess
import sys

import pytest

from lcom.config import FanConfig, LimitsConfig, RewardsConfig, compose, detector_calibration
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
])
def test_the_command_line_reports_a_composition_error_on_one_line(module, args, needle):
    r = subprocess.run([sys.executable, "-m", module, *args], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and needle in lines[0], r.stderr
