"""The one plugin manager: hookspecs + entry points + registries by name.

Plugins (built-in ones included) are found through the ``lcom`` entry-point
group. Set ``LCOM_DISABLE_PLUGIN_AUTOLOAD=1`` to load only lcom's own
built-ins (third-party entry points are skipped). ``python -m lcom plugins``
lists what is loaded and where each component comes from.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import importlib.metadata
import os
from dataclasses import dataclass
from typing import Any, Callable, Iterable

import pluggy

from lcom.plugin import hookspecs

ENTRY_POINT_GROUP = "lcom"
DISABLE_AUTOLOAD_ENV = "LCOM_DISABLE_PLUGIN_AUTOLOAD"
_OWN_DIST = "lcom"
KINDS = ("detector", "planner", "environment")


class PluginError(RuntimeError):
    """A plugin failed to load or registered something invalid."""


class ModelUnavailable(FileNotFoundError):
    """The model or weights a detector's settings name are not on this machine and cannot be fetched (offline,
    not in the cache, no such folder). The message names the setting to change and how to fetch them; the
    command line prints it as one line with exit code 2."""


class PluginNotFoundError(KeyError):
    """A name that no installed plugin registered."""

    def __str__(self) -> str:  # KeyError's default repr-quotes the message
        return str(self.args[0])


@dataclass(frozen=True)
class Registration:
    """One registered component."""

    kind: str
    name: str
    factory: Callable[..., Any]
    description: str
    source: str  # plugin name and, for entry points, the distribution
    # the component's default config section: a dict (e.g. read from a YAML beside it) or a dataclass type
    # (a structured config: Hydra checks types at compose time)
    config: dict | type | None = None
    train_config: dict | type | None = None  # a trainable detector's ``train.*`` section (a dict or a dataclass)


class Registry:
    """Components of one kind, by name; a second registration of a name is refused."""

    def __init__(self, kind: str):
        self.kind = kind
        self._items: dict[str, Registration] = {}

    def register(
        self, name: str, factory: Callable[..., Any], description: str = "", config: dict | type | None = None, *,
        source: str, train_config: dict | type | None = None,
    ) -> None:
        if not isinstance(name, str) or not name.isidentifier():
            raise PluginError(f"{source}: {self.kind} name {name!r} must be an identifier (letters, digits, _)")
        if not callable(factory):
            raise PluginError(f"{source}: {self.kind} {name!r} factory {factory!r} is not callable")
        if name in self._items:
            raise PluginError(
                f"{self.kind} {name!r} is registered twice: by {self._items[name].source} and by {source}; "
                "uninstall one of them or rename its component"
            )
        for key, value in (("config", config), ("train_config", train_config)):
            structured = isinstance(value, type) and dataclasses.is_dataclass(value)
            if value is not None and not (isinstance(value, dict) or structured):
                raise PluginError(f"{source}: {self.kind} {name!r} {key} must be a dict or a dataclass (a structured "
                                  f"config), got {type(value).__name__}")
            if structured and key == "config" and "name" not in {f.name for f in dataclasses.fields(value)}:
                raise PluginError(f"{source}: {self.kind} {name!r}: the structured config {value.__name__} needs a "
                                  f"field `name: str = {name!r}`")
        self._items[name] = Registration(self.kind, name, factory, description, source, config, train_config)

    def get(self, name: str) -> Registration:
        try:
            return self._items[name]
        except KeyError:
            installed = ", ".join(sorted(self._items)) or "(none)"
            raise PluginNotFoundError(
                f"unknown {self.kind} {name!r}; installed {self.kind}s: {installed}. "
                f"Pick one of them (e.g. {self.kind}={next(iter(sorted(self._items)), '...')}) or install the "
                "plugin that provides it (entry-point group 'lcom')"
            ) from None

    def names(self) -> list[str]:
        return sorted(self._items)

    def __iter__(self):
        return iter(self._items[n] for n in self.names())

    def __contains__(self, name: str) -> bool:
        return name in self._items


class PluginHost:
    """The PluginManager and the three registries built from it."""

    def __init__(self, autoload: bool | None = None, extra: Iterable[tuple[str, object]] = ()):
        self.pm = pluggy.PluginManager(hookspecs.PROJECT)
        self.pm.add_hookspecs(hookspecs)
        self.sources: dict[str, str] = {}
        if autoload is None:
            autoload = os.environ.get(DISABLE_AUTOLOAD_ENV, "").strip().lower() not in ("1", "true", "yes")
        self._load_entry_points(third_party=autoload)
        for name, obj in extra:
            self._register(obj, name, source=f"{name} (registered in code)")
        self.pm.check_pending()  # a misspelled hookimpl would otherwise be ignored silently
        self.detectors, self.planners, self.environments = (Registry(k) for k in KINDS)
        self._collect()

    def _register(self, obj: object, name: str, source: str) -> None:
        if self.pm.has_plugin(name):
            raise PluginError(
                f"two plugins are named {name!r}: {self.sources[name]} and {source}; "
                "entry-point names in group 'lcom' must be unique"
            )
        self.pm.register(obj, name=name)
        self.sources[name] = source

    def _load_entry_points(self, third_party: bool) -> None:
        eps = importlib.metadata.entry_points(group=ENTRY_POINT_GROUP)
        for ep in sorted(eps, key=lambda e: e.name):
            dist = getattr(ep, "dist", None)
            dist_name = dist.metadata["Name"] if dist is not None else "?"
            if not third_party and dist_name != _OWN_DIST:
                continue
            try:
                obj = ep.load()
            except Exception as e:  # a broken plugin should say who it is
                raise PluginError(f"entry point {ep.name} = {ep.value} (from {dist_name}) failed to load: {e}") from e
            self._register(obj, ep.name, source=f"{ep.name} = {ep.value} [{dist_name}]")

    def _collect(self) -> None:
        hooks = {
            "detector": (self.pm.hook.lcom_register_detectors, self.detectors),
            "planner": (self.pm.hook.lcom_register_planners, self.planners),
            "environment": (self.pm.hook.lcom_register_environments, self.environments),
        }
        for hook, registry in hooks.values():
            # Call each implementation alone so every registration knows its source.
            for impl in hook.get_hookimpls():
                src = self.sources.get(impl.plugin_name, impl.plugin_name)

                impl.function(register=_registrar(registry, src))

    def registry(self, kind: str) -> Registry:
        return {"detector": self.detectors, "planner": self.planners, "environment": self.environments}[kind]

    def describe(self) -> str:
        """Human-readable listing for ``python -m lcom plugins``."""
        lines = []
        for kind in KINDS:
            reg = self.registry(kind)
            lines.append(f"{kind}s:")
            for r in reg:
                lines.append(f"  {r.name:<14} {r.description}  [{r.source}]")
            if not reg.names():
                lines.append("  (none)")
        return "\n".join(lines)


def load_config(path) -> dict:
    """A plugin's config file (YAML) as a plain dict: what a plugin passes as ``register(..., config=...)``.

    Built-in plugins keep their defaults, and fitted calibrations, in a YAML
    file beside their code and register it exactly as a third party would.
    """
    import yaml

    try:
        with open(path, encoding="utf-8") as f:
            # libyaml's parser where PyYAML has it (the same safe constructors): the fitted calibrations'
            # arrays are read on every command, --help included
            data = yaml.load(f, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
    except (OSError, yaml.YAMLError) as e:
        raise PluginError(f"cannot read the plugin config {str(path)!r}: {e}") from None
    if not isinstance(data, dict):
        raise PluginError(f"the plugin config {str(path)!r} must be a mapping, got {type(data).__name__}")
    return data


@functools.cache
def _read_yaml(path: str) -> dict:
    return load_config(path)


def yaml_default(path, key: str = "calibration"):
    """A dataclass field whose default is section ``key`` of the YAML file at ``path``.

    For data a tool writes rather than options a person chooses: a detector's
    structured config holds its options (types, defaults, checks) and takes
    its ``calibration`` — fitted by ``python -m lcom.stats`` — from the YAML
    beside the plugin, so each value is defined in one place::

        calibration: Any = yaml_default(HERE / "config.yaml")

    The file is read once; every instance gets its own copy.
    """
    path = str(path)

    def factory():
        data = _read_yaml(path)
        if key not in data:
            raise PluginError(f"the plugin config {path!r} has no {key!r} section")
        return copy.deepcopy(data[key])

    return dataclasses.field(default_factory=factory)


def _registrar(registry: Registry, source: str) -> hookspecs.Register:
    """The ``register`` callback a hook implementation receives: :class:`hookspecs.Register`'s signature."""

    def register(name, factory, description="", config=None, train_config=None):
        registry.register(name, factory, description, config, source=source, train_config=train_config)

    return register


_HOST: PluginHost | None = None


def get_plugin_host(reload: bool = False) -> PluginHost:
    """The process-wide plugin host (entry points are loaded once)."""
    global _HOST
    if _HOST is None or reload:
        _HOST = PluginHost()
    return _HOST


def build(registration: Registration, kwargs: dict) -> Any:
    """Construct a component from its config kwargs, with a clear error for bad keys."""
    try:
        return registration.factory(**kwargs)
    except TypeError as e:
        raise PluginError(
            f"cannot build {registration.kind} {registration.name!r} from config keys {sorted(kwargs)}: {e}"
        ) from e
