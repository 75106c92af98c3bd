"""Structured configs (types and defaults) for ``python -m lcom``.

The swappable parts (``env``, ``detector``, ``planner``) are open sections
chosen from Hydra config groups by their ``name`` (a registry key, never a
module path); every other key of a section becomes a constructor keyword of
the plugin. A detector section may carry ``calibration`` (its g_L values),
which the core reads and does not pass on.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lcom.model.fan import FanParams
from lcom.model.noise import DEFAULT_NULL_POLICY
from lcom.model.problem import DELTA, DISCOUNT, Rewards
from lcom.plugin.host import get_plugin_host
from lcom.run.episode import Limits

#: omegaconf's MISSING (a value the config must be given), spelt out: importing this module, as every command
#: line does through lcom.run.cli, does not import omegaconf (tests/run/test_config.py checks the two agree)
MISSING = "???"


def _config_of(cls: type) -> type:
    """A structured-config dataclass with ``cls``'s fields, types and defaults.

    The core's value classes (``FanParams``, ``Limits``, ``Rewards``) are the
    one place their defaults are written; the config schema is derived from
    them (they are frozen and validate in ``__post_init__``, which a Hydra
    node cannot be), and the runner builds them from the composed section.
    """
    import dataclasses
    import typing

    hints = typing.get_type_hints(cls)
    return dataclasses.make_dataclass(
        f"{cls.__name__}Config",
        [(f.name, hints[f.name], dataclasses.field(default=f.default)) for f in dataclasses.fields(cls)],
    )


FanConfig = _config_of(FanParams)
LimitsConfig = _config_of(Limits)
RewardsConfig = _config_of(Rewards)


@dataclass
class NoiseConfig:
    mode: str = "auto"  # auto (evidence if fitted, else dynamic_both) | static | dynamic_sigma | dynamic_eps | dynamic_tpr | dynamic_tnr | dynamic_both | calibrated | evidence
    # what g_L does with a NULL look's confidence: reported (bin it like any other; a null's confidence,
    # e.g. the image's max raw score, is informative) | low_bin (the paper: every null falls in the low bin)
    # | static (the static values)
    null_policy: str = DEFAULT_NULL_POLICY


@dataclass
class LcomConfig:
    env: Any = MISSING
    detector: Any = MISSING
    planner: Any = MISSING
    noise: NoiseConfig = field(default_factory=NoiseConfig)
    seed: int = 0
    tasks: int | None = 4  # tasks taken from the environment's suite (null = all)
    targets: int = 1  # objects to find in each task (docs/design.md §9)
    # several targets: joint (every Look updates every unfound target) | sequential (one target after another)
    multi: str = "joint"
    repeats: int = 1
    fan: FanConfig = field(default_factory=FanConfig)
    limits: LimitsConfig = field(default_factory=LimitsConfig)
    rewards: RewardsConfig = field(default_factory=RewardsConfig)
    discount: float = DISCOUNT  # γ
    delta: float = DELTA  # additive smoothing of the null event
    # A second look from the same pose: auto (independent only for simulated
    # sensors), independent (the paper: update again), skip (no update).
    repeat_looks: str = "auto"
    # Spatial-language hints from the environment ("it is in the kitchen") as
    # the initial belief, trusted with this probability (0: ignore hints).
    hint_confidence: float = 0.0
    # what the hints are: room (the environment's named regions) | correlation (where the target's category
    # stands relative to the furniture, learned from training scenes: docs/design.md §10)
    hint: str = "room"
    # a correlated object looked for beside the target on every Look, whose detections update the target's
    # belief (COS-POMDP; docs/design.md §10): none | auto (the bigger category most often near the target's)
    # | a category name. One target per task.
    correlated: str = "none"
    spl_reference: bool = True  # also run the planner with the perfect sensor (SPL's l_i)
    traces: bool = True  # keep per-step traces in episodes.jsonl
    # true: skip episodes already in episodes.jsonl | false: move the earlier run's files aside and start
    # afresh | wait: as true, after waiting for another run writing the same directory (lcom/run/rundir.py)
    resume: Any = True
    quiet: bool = False
    # write every episode (frames, cameras, poses, actions, detections, noise, beliefs) to
    # <run dir>/recordings/<task>_r<repeat>.mcap; replay with python -m lcom.replay
    record: bool = False
    # a live view: rerun (the belief over the map, the robot, its fan, RGB, depth, the mask) saved to
    # <run dir>/viz/<task>_r<repeat>.rrd, or streamed to a Rerun viewer it spawns with viz_spawn=true
    viz: str | None = None
    viz_spawn: bool = False
    output_dir: str | None = None  # default: Hydra's run directory


@dataclass(frozen=True)
class Range:
    """The values a numeric option accepts: ``low``/``high`` (None: unbounded), each end open or closed.

    ``null``: what a null value means, when the option may be null (``tasks=null``: the whole suite).
    """

    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    null: str | None = None

    def __contains__(self, v) -> bool:
        if v is None:
            return self.null is not None
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            return False
        # written as `not (...)` of the accepted side, so that NaN is out of every range
        if self.low is not None and not (v > self.low if self.low_open else v >= self.low):
            return False
        return self.high is None or bool(v < self.high if self.high_open else v <= self.high)

    def text(self, key: str) -> str:
        if self.low is not None and self.high is not None:
            t = f"{key} in {'(' if self.low_open else '['}{self.low:g}, {self.high:g}{')' if self.high_open else ']'}"
        elif self.low is not None:
            t = f"{key} {'>' if self.low_open else '>='} {self.low:g}"
        elif self.high is not None:
            t = f"{key} {'<' if self.high_open else '<='} {self.high:g}"
        else:
            t = f"{key} a number"
        return t + (f", or null for {self.null}" if self.null else "")


#: The range of every numeric option of :class:`LcomConfig` (the one table: ``check_values`` reads it;
#: the plugins' sections check their own options in their dataclasses). The value classes (FanParams,
#: Limits) also refuse what they cannot hold; this table refuses it at compose time, naming the key.
RANGES: dict[str, Range] = {
    "seed": Range(0),  # numpy's SeedSequence takes non-negative integers
    "tasks": Range(1, null="the whole suite"),  # fewer than 1 runs nothing
    "repeats": Range(1),
    "targets": Range(1, 4),  # objects per task (the factored belief is linear in them; 4 is the planners' cap)
    "fan.fov_deg": Range(0, 360, low_open=True),
    "fan.min_range": Range(0),
    "fan.max_range": Range(0, low_open=True),
    "limits.max_finds": Range(1),
    "limits.max_steps": Range(1),
    "limits.max_seconds": Range(0, low_open=True, null="no time limit"),
    # R (docs/design.md §2): moving and looking cost, a right Find pays, a wrong one costs
    "rewards.move": Range(high=0),
    "rewards.look": Range(high=0),
    "rewards.find_success": Range(0, low_open=True),
    "rewards.find_failure": Range(high=0),
    "discount": Range(0, 1, low_open=True),  # γ
    "delta": Range(0, 1, high_open=True),  # δ: p(z = NULL | C) = 1 − δ (docs/design.md §4)
    "hint_confidence": Range(0, 1),  # a probability; 0: hints are ignored
}

#: options that take one of a few values (beside the plugin groups, which Hydra checks)
CHOICES: dict[str, tuple] = {
    "resume": (True, False, "wait"),
    "multi": ("joint", "sequential"),
    "hint": ("room", "correlation"),
}


def check_values(cfg) -> None:
    """Refuse a value outside its :data:`RANGES` entry (or :data:`CHOICES`): one ``ValueError`` naming the key,
    the range and the value. Run on the composed config, before any work starts."""
    from omegaconf import OmegaConf

    for key, rng in RANGES.items():
        v = OmegaConf.select(cfg, key, default=None)
        if v not in rng:
            raise ValueError(f"{key}={v if v is not None else 'null'} is out of range; give {rng.text(key)}")
    for key, allowed in CHOICES.items():
        v = OmegaConf.select(cfg, key, default=None)
        if not any(v is a or (type(v) is type(a) and v == a) for a in allowed):
            names = ", ".join(str(a).lower() if isinstance(a, bool) else str(a) for a in allowed)
            raise ValueError(f"{key}={v} is not one of {names}")
    if OmegaConf.select(cfg, "hint", default="room") == "correlation" and not OmegaConf.select(
            cfg, "hint_confidence", default=0.0):
        raise ValueError("hint=correlation needs a trust in the prior: give hint_confidence in (0, 1], e.g. 0.8")
    if str(OmegaConf.select(cfg, "correlated", default="none")) != "none" and OmegaConf.select(
            cfg, "targets", default=1) != 1:
        raise ValueError("correlated= looks for a correlated object beside one target: use targets=1 or correlated=none")


def config_dir() -> str:
    """Absolute path of the installed ``conf/`` directory (works editable and installed)."""
    import importlib.resources

    return str(Path(str(importlib.resources.files("lcom_conf"))).resolve())


GROUPS = {"detector": "detector", "planner": "planner", "environment": "env"}


def register_schema(host=None) -> None:
    """Store the schema, and the default configs of plugins that ship no YAML, in Hydra's ConfigStore.

    Every compose calls this; converting a node with ``OmegaConf.structured`` costs tens of
    milliseconds, so an entry that the store still holds from the same source object (the same
    dataclass, or the same plugin's config dict) is not stored again.
    """
    from hydra.core.config_store import ConfigStore

    cs = ConfigStore.instance()
    _store(cs, None, "lcom_schema", LcomConfig, LcomConfig)
    if host is None:
        host = get_plugin_host()
    root = Path(config_dir())
    for kind, group in GROUPS.items():
        for reg in host.registry(kind):
            if not (root / group / f"{reg.name}.yaml").exists():  # a file in conf/ would take precedence
                _store(cs, group, reg.name, reg.config,
                       lambda reg=reg: reg.config if isinstance(reg.config, type)
                       else {"name": reg.name, **(reg.config or {})})
            if reg.train_config is not None and not (root / "train" / f"{reg.name}.yaml").exists():
                tc = reg.train_config
                _store(cs, "train", reg.name, tc, lambda tc=tc: tc if isinstance(tc, type) else dict(tc))


#: (ConfigStore id, group, name) → (the source object, the ConfigNode stored from it)
_STORED: dict = {}


def _held(cs, group, name: str):
    """The ConfigNode ``cs`` holds for ``group/name``, or None."""
    cur = cs.repo
    for d in (group.split("/") if group else []):
        cur = cur.get(d) if isinstance(cur, dict) else None
    return cur.get(f"{name}.yaml") if isinstance(cur, dict) else None


def _store(cs, group, name: str, source, node) -> None:
    """``cs.store(group=group, name=name, node=node())`` unless that entry is already there from ``source``."""
    key = (id(cs), group, name)
    held, prev = _held(cs, group, name), _STORED.get(key)
    if held is not None and prev is not None and prev[0] is source and prev[1] is held:
        return
    cs.store(name=name, node=node() if callable(node) and not isinstance(node, type) else node, group=group)
    _STORED[key] = (source, _held(cs, group, name))


def compose(overrides: list[str] | None = None, config_name: str = "config", return_hydra_config: bool = False):
    """The config ``python -m lcom <overrides>`` would run (for tests, notebooks, scripts).

    ``config_name="stats"`` / ``"train"``: the configs of ``python -m lcom.stats`` / ``lcom.tools.train``.
    """
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir

    register_schema()
    with initialize_config_dir(config_dir=config_dir(), version_base="1.3"):
        return hydra_compose(config_name=config_name, overrides=list(overrides or []),
                             return_hydra_config=return_hydra_config)


def check_sections(cfg) -> None:
    """Run the value checks of every plugin section that has a structured config, on a composed config.

    Hydra checks each key's type as it composes; a plugin's dataclass checks
    the values in ``__post_init__`` (``env.width=-5``, ``env.suite=nope``).
    Building the dataclass from the composed section runs those checks before
    any run starts; a ``ValueError`` names the key.
    """
    import dataclasses

    from omegaconf import DictConfig, OmegaConf

    for key in ("env", "detector", "planner", "train"):
        node = cfg.get(key) if isinstance(cfg, DictConfig) else None
        if isinstance(node, DictConfig) and dataclasses.is_dataclass(OmegaConf.get_type(node)):
            OmegaConf.to_object(node)


def detector_calibration(name: str) -> dict:
    """The ``calibration`` section of detector ``name``'s default config (its YAML, or its plugin's config).

    What ``detector.profile=<name>`` borrows: a simulated sensor then draws
    (z, c) from that detector's fitted statistics and g_L uses them too.
    """
    from omegaconf import OmegaConf

    path = Path(config_dir()) / "detector" / f"{name}.yaml"
    if path.exists():
        section = OmegaConf.to_container(OmegaConf.load(path), resolve=True)
    else:
        config = get_plugin_host().detectors.get(name).config  # unknown: lists the installed ones
        section = OmegaConf.to_container(OmegaConf.structured(config)) if isinstance(config, type) else dict(config or {})
    cal = section.get("calibration") if isinstance(section, dict) else None
    if not cal:
        raise ValueError(f"detector {name!r} has no calibration section to borrow as detector.profile; "
                         f"measure one with `python -m lcom.stats detector={name} split=val`")
    return cal
