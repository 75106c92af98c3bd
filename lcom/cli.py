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
    from lcom.plugins import PluginError, PluginNotFoundError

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
