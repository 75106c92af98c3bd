"""Plugin discovery, registries and their errors."""

import pytest

from lcom.api import hookimpl
from lcom.plugin.host import PluginError, PluginHost, PluginNotFoundError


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
    # what a plugin registers is what `python -m lcom`, `lcom.tools.stats` and `lcom.tools.train` compose
    from hydra.core.config_store import ConfigStore

    from lcom.plugin import host as plugins_mod
    from lcom.run.config import compose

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
    from lcom.plugin.host import load_config

    good = tmp_path / "c.yaml"
    good.write_text("threshold: 0.5\nfan: ${fan}\n")
    assert load_config(good) == {"threshold": 0.5, "fan": "${fan}"}
    bad = tmp_path / "bad.yaml"
    bad.write_text("- just\n- a list\n")
    with pytest.raises(PluginError, match="bad.yaml.*must be a mapping"):
        load_config(bad)
    with pytest.raises(PluginError, match="cannot read the plugin config"):
        load_config(tmp_path / "missing.yaml")


# ----------------------------------------------------------------------------------------------------------
# entry points (stand-ins for installed distributions), the registries, the listing, the helpers


class _Dist:
    def __init__(self, name):
        self.metadata = {"Name": name}


class _EP:
    def __init__(self, name, plugin, dist):
        self.name, self.value, self._plugin = name, f"pkg.{name}", plugin
        self.dist = _Dist(dist) if dist else None

    def load(self):
        if isinstance(self._plugin, Exception):
            raise self._plugin
        return self._plugin


def _detector_plugin(det_name):
    class P:
        @hookimpl
        def lcom_register_detectors(self, register):
            register(det_name, object)

    return P()


@pytest.fixture
def entry_points(monkeypatch):
    """Set the entry points of group 'lcom' a PluginHost finds."""
    import importlib.metadata

    def use(*eps):
        def fake(**kw):
            assert kw == {"group": "lcom"}
            return list(eps)

        monkeypatch.setattr(importlib.metadata, "entry_points", fake)

    return use


def test_without_autoload_only_lcoms_own_entry_points_load(entry_points):
    # the third party's sorts first: skipping it must not stop the loading of the rest
    entry_points(_EP("b_own", _detector_plugin("own"), "lcom"), _EP("a_third", _detector_plugin("third"), "other"),
                 _EP("c_nodist", _detector_plugin("nodist"), None))
    assert PluginHost(autoload=False).detectors.names() == ["own"]
    host = PluginHost(autoload=True)
    assert host.detectors.names() == ["nodist", "own", "third"]
    assert host.detectors.get("third").source == "a_third = pkg.a_third [other]"
    assert host.detectors.get("nodist").source == "c_nodist = pkg.c_nodist [?]"
    assert host.sources["b_own"] == "b_own = pkg.b_own [lcom]"


@pytest.mark.parametrize("value,third_party", [("1", False), ("true", False), (" YES ", False), ("True", False),
                                               ("", True), ("0", True), ("no", True)])
def test_the_autoload_switch_is_read_from_the_environment(entry_points, monkeypatch, value, third_party):
    entry_points(_EP("a_third", _detector_plugin("third"), "other"), _EP("b_own", _detector_plugin("own"), "lcom"))
    monkeypatch.setenv("LCOM_DISABLE_PLUGIN_AUTOLOAD", value)
    assert ("third" in PluginHost().detectors) is third_party
    monkeypatch.delenv("LCOM_DISABLE_PLUGIN_AUTOLOAD")
    assert "third" in PluginHost().detectors
    monkeypatch.setenv("LCOM_DISABLE_PLUGIN_AUTOLOAD", "1")
    assert "third" in PluginHost(autoload=True).detectors  # an explicit argument wins over the environment


def test_a_broken_entry_point_says_who_it_is(entry_points):
    entry_points(_EP("broken", ImportError("no module named nope"), "otherdist"))
    with pytest.raises(PluginError, match=r"entry point broken = pkg.broken \(from otherdist\) failed to load: "
                                          r"no module named nope") as e:
        PluginHost()
    assert isinstance(e.value.__cause__, ImportError)


def test_two_plugins_of_one_name_are_refused_naming_both(entry_points):
    entry_points(_EP("same", _detector_plugin("a"), "lcom"))
    with pytest.raises(PluginError, match=r"two plugins are named 'same': same = pkg.same \[lcom\] and "
                                          r"same \(registered in code\); entry-point names in group 'lcom' must be "
                                          r"unique"):
        PluginHost(extra=[("same", _detector_plugin("b"))])


def test_registrations_keep_their_plugin_source_and_defaults(entry_points):
    entry_points()

    class P:
        @hookimpl
        def lcom_register_detectors(self, register):
            register("plain", int)
            register("full", float, "a description", {"k": 1}, train_config={"epochs": 2})

        @hookimpl
        def lcom_register_environments(self, register):
            register("room", dict)

    host = PluginHost(extra=[("p", P()), ("q", _detector_plugin("other"))])
    plain, full = host.detectors.get("plain"), host.detectors.get("full")
    assert (plain.kind, plain.name, plain.factory, plain.description, plain.config, plain.train_config) == (
        "detector", "plain", int, "", None, None)
    assert (full.factory, full.description, full.config, full.train_config) == (float, "a description", {"k": 1},
                                                                                {"epochs": 2})
    assert plain.source == "p (registered in code)" and host.detectors.get("other").source == "q (registered in code)"
    assert host.environments.get("room").kind == "environment" and host.planners.names() == []
    assert [host.registry(k).kind for k in ("detector", "planner", "environment")] == ["detector", "planner",
                                                                                       "environment"]
    assert host.registry("environment") is host.environments and host.registry("detector") is host.detectors


def test_describe_lists_each_kind_with_sources(entry_points):
    entry_points()

    class P:
        @hookimpl
        def lcom_register_detectors(self, register):
            register("zeta", object, "the last")
            register("alpha", object, "the first")

    assert PluginHost(extra=[("p", P())]).describe() == (
        "detectors:\n"
        "  alpha          the first  [p (registered in code)]\n"
        "  zeta           the last  [p (registered in code)]\n"
        "planners:\n"
        "  (none)\n"
        "environments:\n"
        "  (none)")


def test_a_registry_lists_sorted_and_refuses_bad_registrations():
    from dataclasses import dataclass

    from lcom.plugin.host import Registry

    reg = Registry("planner")
    with pytest.raises(PluginNotFoundError) as e:
        reg.get("x")
    assert str(e.value) == ("unknown planner 'x'; installed planners: (none). Pick one of them (e.g. planner=...) or "
                            "install the plugin that provides it (entry-point group 'lcom')")
    reg.register("b", object, source="s")
    reg.register("a", object, source="s")
    assert reg.names() == ["a", "b"] and [r.name for r in reg] == ["a", "b"] and "a" in reg and "c" not in reg
    with pytest.raises(PluginNotFoundError, match=r"installed planners: a, b\. Pick one of them \(e\.g\. planner=a\)"):
        reg.get("c")
    with pytest.raises(PluginError, match=r"^s: planner name 3 must be an identifier \(letters, digits, _\)$"):
        reg.register(3, object, source="s")
    with pytest.raises(PluginError, match=r"^s: planner 'c' factory 5 is not callable$"):
        reg.register("c", 5, source="s")
    with pytest.raises(PluginError, match=r"^planner 'a' is registered twice: by s and by t; uninstall one of them "
                                          r"or rename its component$"):
        reg.register("a", object, source="t")

    @dataclass
    class NoName:
        depth: int = 1

    @dataclass
    class Named:
        name: str = "c"

    with pytest.raises(PluginError, match=r"^s: planner 'c': the structured config NoName needs a field "
                                          r"`name: str = 'c'`$"):
        reg.register("c", object, config=NoName, source="s")
    for key, value, got in (("config", ["a"], "list"), ("train_config", "x", "str"), ("config", Named(), "Named"),
                            ("train_config", int, "type")):
        with pytest.raises(PluginError, match=rf"^s: planner 'c' {key} must be a dict or a dataclass \(a structured "
                                              rf"config\), got {got}$"):
            reg.register("c", object, **{key: value}, source="s")
    assert "c" not in reg
    reg.register("c", object, config=Named, train_config=NoName, source="s")  # a train section needs no name
    assert reg.get("c").config is Named and reg.get("c").train_config is NoName


def test_an_unknown_name_is_a_key_error_whose_message_is_not_quoted():
    e = PluginNotFoundError("unknown thing 'x'")
    assert isinstance(e, KeyError) and str(e) == "unknown thing 'x'"


def test_yaml_default_reads_the_file_once_and_copies_the_section(tmp_path):
    import dataclasses

    from lcom.plugin.host import yaml_default

    path = tmp_path / "p.yaml"
    path.write_text("calibration:\n  static: {sigma: 1.0}\nother: {a: [1, 2]}\n")

    @dataclasses.dataclass
    class C:
        calibration: dict = yaml_default(path)  # a pathlib.Path
        other: dict = yaml_default(str(path), "other")

    a, b = C(), C()
    assert a.calibration == {"static": {"sigma": 1.0}} and a.other == {"a": [1, 2]}
    a.calibration["static"]["sigma"] = 9.0
    a.other["a"].append(3)
    assert C().calibration == {"static": {"sigma": 1.0}} and b.other == {"a": [1, 2]}  # each its own copy
    path.write_text("calibration: {changed: true}\n")
    assert C().calibration == {"static": {"sigma": 1.0}}  # read once
    with pytest.raises(PluginError, match=r"the plugin config '.*p\.yaml' has no 'missing' section"):
        yaml_default(path, "missing").default_factory()


def test_load_config_names_a_file_that_is_not_yaml(tmp_path):
    from lcom.plugin.host import load_config

    bad = tmp_path / "broken.yaml"
    bad.write_text("a: [1, 2\n")
    with pytest.raises(PluginError, match=r"cannot read the plugin config '.*broken\.yaml': "):
        load_config(bad)
    empty = tmp_path / "empty.yaml"
    empty.write_text("")
    with pytest.raises(PluginError, match="must be a mapping, got NoneType"):
        load_config(empty)


def test_the_process_wide_host_is_made_once_and_remade_on_reload(entry_points, monkeypatch):
    from lcom.plugin import host as plugins_mod

    entry_points(_EP("one", _detector_plugin("d1"), "lcom"))
    monkeypatch.setattr(plugins_mod, "_HOST", None)
    host = plugins_mod.get_plugin_host()
    assert plugins_mod.get_plugin_host() is host and plugins_mod._HOST is host and "d1" in host.detectors
    again = plugins_mod.get_plugin_host(reload=True)
    assert again is not host and plugins_mod.get_plugin_host() is again


def test_build_passes_the_config_keys_and_names_bad_ones():
    from lcom.plugin.host import Registration, build

    def factory(a, b=2):
        return (a, b)

    reg = Registration("planner", "pair", factory, "", "src")
    assert build(reg, {"a": 1, "b": 3}) == (1, 3)
    with pytest.raises(PluginError, match=r"^cannot build planner 'pair' from config keys \['a', 'zz'\]: .*zz") as e:
        build(reg, {"zz": 1, "a": 0})
    assert isinstance(e.value.__cause__, TypeError)
