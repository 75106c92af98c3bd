"""What every Hydra command (``python -m lcom``, ``lcom.stats``, ``lcom.train``) shares: :func:`hydra_main`.

A user error is one line, exit code 2, no traceback: Hydra catches
exceptions raised in its task function and prints its own traceback, so the
task function is wrapped with :func:`one_line_errors`, and the overrides are
composed up front (:func:`check_overrides`). ``LCOM_TRACEBACK=1`` re-raises,
for debugging.

``--help`` is rendered here (:func:`help_text`), not by Hydra: Hydra's
listing of the config groups deep-copies the whole config repository once
per group (85 copies, ~9 s of a 10 s ``--help`` measured on these machines),
and its config dump prints the detectors' fitted calibration arrays
(600 of 760 lines). The help template stays in the command's YAML
(``hydra.help.template``); ``--cfg job`` still prints every value.
"""

from __future__ import annotations

import functools
import os
import sys
from pathlib import Path
from typing import Any, Callable

from lcom.plugin.host import PluginError, PluginNotFoundError
from lcom.run.config import check_sections, check_values, compose, config_dir, register_schema
from lcom.run.extras import check_launcher, check_run

HELP_FLAGS = ("--help", "-h")


def user_errors() -> tuple[type[BaseException], ...]:
    """The exception types that mean "the input is wrong" (bad values, unknown plugins, missing files)."""
    return (ValueError, TypeError, PluginError, PluginNotFoundError, FileNotFoundError)


def fail(e: BaseException) -> None:
    """Print ``error: <message>`` on one line and exit 2 (or re-raise with LCOM_TRACEBACK=1)."""
    if os.environ.get("LCOM_TRACEBACK"):
        raise e
    msg = " ".join(str(e).split()) or type(e).__name__
    print(f"error: {msg}", file=sys.stderr)
    sys.exit(2)


def one_line_errors(fn: Callable) -> Callable:
    """Wrap a Hydra task function so that a user error ends as :func:`fail` does."""

    @functools.wraps(fn)
    def wrapped(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except user_errors() as e:
            fail(e)

    return wrapped


def check_overrides(argv: list[str], config_name: str = "config") -> None:
    """Compose a single run's config up front, so that a bad override is one line and exit 2.

    Hydra reports a composition error (an unknown key, a value of the wrong
    type, an unknown group option) itself, on several lines with exit code 1,
    before any task function runs. Composing first turns it into :func:`fail`;
    so does a bad value that a plugin's structured config refuses
    (:func:`lcom.run.config.check_sections`).
    Multiruns (``-m``) and Hydra's own flags (``--help``, ``--cfg`` ...) are
    left to Hydra: their arguments are not one run's overrides.
    """
    try:
        check_launcher(argv)  # multiruns too: a launcher is what -m runs with
        for a in argv:  # a multirun's folder, when given as a plain path (Hydra creates it before any job)
            key, _, value = a.partition("=")
            if key == "hydra.sweep.dir" and value and "${" not in value:
                check_creatable(value, key)
    except user_errors() as e:
        fail(e)
    if any(a.startswith("-") for a in argv):
        return
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    try:
        cfg = compose(argv, config_name=config_name, return_hydra_config=config_name == "config")
    except (HydraException, OmegaConfBaseException) as e:
        fail(ValueError(composition_message(e) + " (python -m lcom --help lists the groups and keys)"))
    try:
        check_sections(cfg)  # the plugins' value checks (their structured configs' __post_init__)
        if config_name == "config":
            check_values(cfg)  # every numeric option against its range (lcom.run.config.RANGES)
            check_run(cfg)  # the optional dependencies the run needs (lcom.run.extras)
            check_creatable(str(cfg.hydra.run.dir), "hydra.run.dir")  # Hydra creates it before the run starts
    except OmegaConfBaseException as e:
        fail(ValueError(composition_message(e)))
    except user_errors() as e:
        fail(e)


def check_creatable(path: str, key: str) -> None:
    """Raise a one-line ``ValueError`` unless the directory ``path`` exists writable or can be created.

    Nothing is left behind: a trial folder is made (and removed) in the nearest
    existing parent, which also catches the file systems that refuse even root
    (``/proc``).
    """
    import tempfile
    from pathlib import Path

    p = Path(path).absolute()
    parent = p
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    try:
        if parent != p and not parent.is_dir():
            raise NotADirectoryError(20, "Not a directory", str(parent))
        os.rmdir(tempfile.mkdtemp(prefix=".lcom-check-", dir=parent))
    except OSError as e:
        raise ValueError(f"{key}={path} cannot be created or written ({e.strerror or e} in {parent}); "
                         f"pick a writable {key}") from None


def composition_message(e: BaseException) -> str:
    """Hydra's multi-line composition error (and its cause) as one line; option lists as a comma list."""
    text = str(e)
    if e.__cause__ is not None and str(e.__cause__) not in text:
        text += "\n" + str(e.__cause__)
    text = text.split("Config search path:")[0]
    parts: list[str] = []
    options: list[str] | None = None
    for ln in (x.strip() for x in text.splitlines()):
        if not ln or ln.startswith(("object_type", "Set the environment variable")):
            continue
        if ln.startswith("Available options"):
            options = []
            parts.append(ln.rstrip(":") + ":")
        elif options is not None and ln.isidentifier():
            options.append(ln)
        else:
            if options is not None:
                parts[-1] += " " + ", ".join(options)
                options = None
            parts.append(ln.rstrip("."))
    if options is not None:
        parts[-1] += " " + ", ".join(options)
    return "; ".join(parts)


def hydra_main(task: Callable[[Any], Any], config_name: str, argv: list[str] | None = None,
               prog: str = "python -m lcom") -> int:
    """Run ``task(cfg)`` as a Hydra app over ``conf/<config_name>.yaml`` with ``argv`` (default: sys.argv[1:]).

    ``version_base="1.3"`` (Hydra then keeps the working directory), the installed ``conf/``, every
    plugin's configs in the ConfigStore, a bad override or a user error as one line and exit 2,
    ``--help`` as :func:`help_text`. Hydra parses ``sys.argv``: it is set to ``argv`` for the run
    and put back after.
    """
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        if any(a in HELP_FLAGS for a in argv):
            # the config the overrides compose; Hydra's flags (-m, --multirun ...) choose no value, and a
            # multirun's sweeps (noise=static,evidence) are many configs: the help shows the one without them
            multirun = any(a in ("-m", "--multirun") for a in argv)
            overrides = [a for a in argv if not a.startswith("-") and not (multirun and "," in a)]
            text = help_text(overrides, config_name, prog)
            try:
                print(text)
                sys.stdout.flush()
            except BrokenPipeError:  # `--help | head`: the reader has what it wanted
                os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
            return 0
        import hydra

        register_schema()  # every installed plugin's configs (built-in and third-party) in Hydra's ConfigStore
        check_overrides(argv, config_name=config_name)
        main = hydra.main(version_base="1.3", config_path=config_dir(), config_name=config_name)(one_line_errors(task))
        saved = sys.argv
        sys.argv = [saved[0] if saved else prog, *argv]
        try:
            main()
        finally:
            sys.argv = saved
    except user_errors() as e:  # raised outside the task function (schema registration, plugin loading)
        fail(e)
    return 0


#: what a help page shows of the detectors' fitted data (python -m lcom.stats writes it; --cfg job prints it)
FITTED = "fitted by python -m lcom.stats ({keys}); --cfg job prints it"


def config_groups() -> dict[str, list[str]]:
    """Every config group and its options: the YAML files of ``conf/`` and the plugins' registered configs."""
    from hydra.core.config_store import ConfigStore

    register_schema()
    groups: dict[str, set[str]] = {}
    for d in Path(config_dir()).iterdir():
        if d.is_dir() and not d.name.startswith(("_", ".")):
            groups.setdefault(d.name, set()).update(p.stem for p in d.glob("*.yaml"))
    for name, node in ConfigStore.instance().repo.items():
        if isinstance(node, dict) and name != "hydra":  # Hydra's own groups (launchers, logging) are --hydra-help's
            groups.setdefault(name, set()).update(k[: -len(".yaml")] for k in node if k.endswith(".yaml"))
    return {g: sorted(o) for g, o in sorted(groups.items()) if o}


def _brief(node):
    """``node`` with every ``calibration`` section replaced by one line naming its keys."""
    if isinstance(node, dict):
        return {k: FITTED.format(keys=", ".join(map(str, v))) if k == "calibration" and isinstance(v, dict)
                else _brief(v) for k, v in node.items()}
    if isinstance(node, list):
        return [_brief(v) for v in node]
    return node


def _help_dumper():
    import yaml

    class HelpDumper(yaml.SafeDumper):
        """Block mappings, as Hydra prints a config; a list of scalars on one line."""

    def seq(dumper, data):
        flat = all(not isinstance(v, (dict, list)) for v in data)
        return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=flat)

    HelpDumper.add_representer(list, seq)
    return HelpDumper


def help_text(overrides: list[str], config_name: str = "config", prog: str = "python -m lcom") -> str:
    """The help page of ``conf/<config_name>.yaml``: its ``hydra.help.template`` with the groups and options.

    ``$APP_CONFIG_GROUPS``: one line per group, its options; ``$CONFIG``: the config ``overrides``
    compose (``python -m lcom detector=hu --help`` shows hu's options), lists of numbers on one
    line, each detector's fitted ``calibration`` as one line.
    """
    import yaml
    from hydra.errors import HydraException
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    own = OmegaConf.load(Path(config_dir()) / f"{config_name}.yaml")
    template = OmegaConf.select(own, "hydra.help.template", default=None) or (
        f"Usage: {prog} [-m] [group=option ...] [key=value ...]\n\n"
        "== Configuration groups ==\n$APP_CONFIG_GROUPS\n\n== Config (override any key with key=value) ==\n$CONFIG")
    try:
        cfg = compose(overrides, config_name=config_name)
    except (HydraException, OmegaConfBaseException) as e:
        raise ValueError(composition_message(e)) from None
    groups = "\n".join(f"{g}: {', '.join(o)}" for g, o in config_groups().items())
    body = yaml.dump(_brief(OmegaConf.to_container(cfg, resolve=False)), Dumper=_help_dumper(), sort_keys=False,
                     width=120, allow_unicode=True)
    return (str(template).replace("$APP_CONFIG_GROUPS", groups).replace("$CONFIG", body.rstrip())
            .replace("$FLAGS_HELP", "Hydra's own flags: --hydra-help"))
