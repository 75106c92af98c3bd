"""What every ``python -m lcom...`` command does with a user error: one line, exit code 2, no traceback.

Hydra catches exceptions raised in its task function and prints its own
traceback, so the commands wrap their task function with :func:`one_line_errors`.
``LCOM_TRACEBACK=1`` re-raises, for debugging.
"""

from __future__ import annotations

import functools
import os
import sys
from typing import Callable


def user_errors() -> tuple[type[BaseException], ...]:
    """The exception types that mean "the input is wrong" (bad values, unknown plugins, missing files)."""
    from lcom.run.plugins import PluginError, PluginNotFoundError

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
    if any(a.startswith("-") for a in argv):
        return
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    from lcom.run.config import check_sections, compose

    try:
        cfg = compose(argv, config_name=config_name)
    except (HydraException, OmegaConfBaseException) as e:
        fail(ValueError(_composition_message(e) + " (python -m lcom --help lists the groups and keys)"))
    try:
        check_sections(cfg)  # the plugins' value checks (their structured configs' __post_init__)
    except OmegaConfBaseException as e:
        fail(ValueError(_composition_message(e)))
    except user_errors() as e:
        fail(e)


def _composition_message(e: BaseException) -> str:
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
