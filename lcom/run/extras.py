"""The optional dependencies (``pip install -e ".[extra]"``): checked before any work starts.

A run that asks for a part of an extra that is not installed (``viz=rerun``
without ``.[viz]``, ``hydra/launcher=joblib`` without ``.[launchers]``,
``python -m lcom.server`` without ``.[robot]``) is refused in one line that
names the install command, instead of failing with an import traceback after
the run directory has been written to. The extras themselves are listed in
``pyproject.toml``; this table says which module each of their parts needs.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

from lcom.run.config import config_dir

#: the Hydra launchers of ``hydra/launcher=<name>`` (a prefix match: submitit_local, submitit_slurm)
LAUNCHERS = {
    "joblib": "hydra_plugins.hydra_joblib_launcher",
    "ray": "hydra_plugins.hydra_ray_launcher",
    "submitit": "hydra_plugins.hydra_submitit_launcher",
}


class MissingExtra(ValueError):
    """A part of an optional dependency that is not installed, with the command that installs it."""


def installed(module: str) -> bool:
    """Whether ``module`` can be imported (without importing it)."""
    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):  # a missing parent package; a module set to None in sys.modules
        return False


def require(module: str, extra: str, what: str) -> None:
    """Raise :class:`MissingExtra` unless ``module`` is installed: "<what> needs ... pip install -e ".[extra]"."""
    if not installed(module):
        raise MissingExtra(f"{what} needs the {extra!r} extra ({module} is not installed); "
                           f'install it with: pip install -e ".[{extra}]"')


def check_run(cfg) -> None:
    """The extras a composed ``python -m lcom`` config needs (``viz=rerun``: rerun-sdk)."""
    if cfg.get("viz") == "rerun":
        require("rerun", "viz", "viz=rerun")


def launcher_of(argv: list[str]) -> str | None:
    """The Hydra launcher the command line chooses: ``hydra/launcher=<name>``, or an experiment's default."""
    return _launcher(argv)[0]


def _launcher(argv: list[str]) -> tuple[str | None, str]:
    """The launcher's name and the argument that chose it."""
    for a in reversed(argv):  # the last override wins
        key, sep, value = a.lstrip("+~").partition("=")
        if sep and key.strip("/") == "hydra/launcher":
            return value, f"hydra/launcher={value}"
    for a in argv:
        key, sep, value = a.lstrip("+").partition("=")
        if sep and key == "experiment":
            name = _experiment_launcher(value)
            if name is not None:
                return name, f"{a} (its hydra/launcher={name})"
    return None, ""


def _experiment_launcher(experiment: str) -> str | None:
    """The ``override /hydra/launcher: <name>`` in ``conf/experiment/<experiment>.yaml``'s defaults, if any."""
    path = Path(config_dir()) / "experiment" / f"{experiment}.yaml"
    if not path.exists():
        return None  # Hydra reports the unknown experiment itself
    from omegaconf import OmegaConf

    defaults = OmegaConf.to_container(OmegaConf.load(path)).get("defaults") or []
    for entry in defaults:
        if isinstance(entry, dict):
            for key, value in entry.items():
                if str(key).split()[-1].strip("/") == "hydra/launcher":
                    return str(value)
    return None


def check_launcher(argv: list[str]) -> None:
    """Refuse ``hydra/launcher=joblib|ray|submitit_*`` (or ``+experiment=paper``, which picks joblib) without
    the ``launchers`` extra."""
    name, chosen_by = _launcher(argv)
    if name is None:
        return
    for prefix, module in LAUNCHERS.items():
        if name.startswith(prefix):
            require(module, "launchers", chosen_by)
