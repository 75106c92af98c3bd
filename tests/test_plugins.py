"""Plugin discovery, registries and their errors."""

import pytest

from lcom import hookimpl
from lcom.plugins import PluginError, PluginHost, PluginNotFoundError


def test_builtins_come_through_the_entry_point_group():
    host = PluginHost()
    assert {"simulated", "perfect"} <= set(host.detectors.names())
    assert "greedy" in host.planners.names() and "grid" in host.environments.names()
    reg = host.detectors.get("simulated")
    assert "lcom_plugins.detectors.simulated" in reg.source and "[lcom]" in reg.source


def test_unknown_name_lists_the_installed_ones():
    host = PluginHost()
    with pytest.raises(PluginNotFoundError) as e:
        host.detectors.get("vlid")
    msg = str(e.value)
    assert "unknown detector 'vlid'" in msg and "simulated" in msg and "perfect" in msg


class Dup:
    @hookimpl
    def lcom_register_detectors(self, register):
        register("simulated", object, description="impostor")


def test_duplicate_names_are_refused_naming_both_sources():
    with pytest.raises(PluginError, match="registered twice.*simulated_detectors.*dup"):
        PluginHost(extra=[("dup", Dup())])


class Typo:
    @hookimpl
    def lcom_register_detector(self, register):  # missing the final 's'
        register("x", object)


def test_misspelled_hook_is_an_error_not_silence():
    from pluggy import PluginValidationError

    with pytest.raises(PluginValidationError, match="lcom_register_detector"):
        PluginHost(extra=[("typo", Typo())])


class Extra:
    @hookimpl
    def lcom_register_planners(self, register):
        register("mine", object, description="test planner", config={"depth": 2})


def test_code_registered_plugin_and_its_config():
    host = PluginHost(extra=[("extra", Extra())])
    r = host.planners.get("mine")
    assert r.config == {"depth": 2} and "registered in code" in r.source
    assert "mine" in host.describe()


def test_autoload_switch_keeps_builtins(monkeypatch):
    monkeypatch.setenv("LCOM_DISABLE_PLUGIN_AUTOLOAD", "1")
    host = PluginHost()
    assert "simulated" in host.detectors.names()
    assert all("[lcom]" in r.source for r in host.detectors)


def test_bad_registration_name():
    class Bad:
        @hookimpl
        def lcom_register_environments(self, register):
            register("my-env", object)

    with pytest.raises(PluginError, match="must be an identifier"):
        PluginHost(extra=[("bad", Bad())])


class Trainable:
    @hookimpl
    def lcom_register_detectors(self, register):
        register("blobby", object, description="test detector", config={"threshold": 0.5},
                 train_config={"epochs": 3, "data": "somewhere"})


def test_a_plugins_detector_and_train_configs_reach_every_app(monkeypatch):
    # what a plugin registers is what `python -m lcom`, `lcom.stats` and `lcom.train` compose
    from hydra.core.config_store import ConfigStore

    from lcom import plugins as plugins_mod
    from lcom.config import compose

    host = PluginHost(extra=[("trainable", Trainable())])
    monkeypatch.setattr(plugins_mod, "_HOST", host)
    try:
        assert compose(["detector=blobby"]).detector == {"name": "blobby", "threshold": 0.5}
        assert compose(["detector=blobby"], config_name="stats").detector.threshold == 0.5
        cfg = compose(["detector=blobby"], config_name="train")
        assert (cfg.train.epochs, cfg.train.data) == (3, "somewhere")
    finally:
        repo = ConfigStore.instance().repo
        for group in ("detector", "train"):
            repo.get(group, {}).pop("blobby.yaml", None)


def test_load_config_reads_a_plugins_yaml_and_names_a_bad_one(tmp_path):
    from lcom.plugins import load_config

    good = tmp_path / "c.yaml"
    good.write_text("threshold: 0.5\nfan: ${fan}\n")
    assert load_config(good) == {"threshold": 0.5, "fan": "${fan}"}
    bad = tmp_path / "bad.yaml"
    bad.write_text("- just\n- a list\n")
    with pytest.raises(PluginError, match="bad.yaml.*must be a mapping"):
        load_config(bad)
    with pytest.raises(PluginError, match="cannot read the plugin config"):
        load_config(tmp_path / "missing.yaml")
