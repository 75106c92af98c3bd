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
