"""Value checks for the built-in plugins' structured configs (their ``__post_init__``).

Hydra checks a key's *type* at compose time; these check its *value*, and
each message names the key as a user overrides it (``env.width``,
``detector.p_high``) and what it must be, so the fix is in the one line the
command line prints.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from typing import Any, Iterable

from lcom.api import FanParams

#: an environment's ``fan`` default: the run's own fan section (the core plans with it), interpolated by Hydra.
#: An environment built in Python, without a run, gets the string unresolved and treats it as null.
RUN_FAN = "${fan}"


def integer(key: str, v: Any, lo: int, what: str = "") -> None:
    """``v`` is an integer (not a bool) >= ``lo``."""
    if isinstance(v, bool) or not isinstance(v, numbers.Integral) or v < lo:
        raise ValueError(f"{key} must be an integer >= {lo}{what}, got {v!r}")


def optional_integer(key: str, v: Any, lo: int, what: str = "") -> None:
    if v is not None:
        if isinstance(v, bool) or not isinstance(v, numbers.Integral) or v < lo:
            raise ValueError(f"{key} must be an integer >= {lo}{what} or null, got {v!r}")


def number(key: str, v: Any, lo: float = -math.inf, hi: float = math.inf, what: str = "a finite number",
           optional: bool = False) -> None:
    """``v`` is a finite real number in [lo, hi] (or None when ``optional``)."""
    if v is None and optional:
        return
    ok = isinstance(v, numbers.Real) and not isinstance(v, bool) and math.isfinite(v) and lo <= v <= hi
    if not ok:
        raise ValueError(f"{key} must be {what}{' or null' if optional else ''}, got {v!r}")


def choice(key: str, v: Any, options: Iterable[str]) -> None:
    options = tuple(options)
    if v not in options:
        raise ValueError(f"unknown {key} {v!r}; choose one of {', '.join(options)}")


def number_list(key: str, v: Any, length: int | None = None, lo: float = -math.inf, what: str = "numbers") -> list[float]:
    """``v`` is a sequence of finite numbers >= ``lo`` (of ``length`` if given); returned as a list of floats."""
    try:
        out = [float(x) for x in v]
    except (TypeError, ValueError):
        raise ValueError(f"{key} must be a list of {what}, got {v!r}") from None
    if (length is not None and len(out) != length) or not all(math.isfinite(x) and x >= lo for x in out):
        n = f"{length} " if length is not None else ""
        raise ValueError(f"{key} must be a list of {n}{what}, got {v!r}")
    return out


def fan_option(key: str, fan: Any) -> FanParams | None:
    """An environment's ``fan`` option as :class:`FanParams`: the run's fan (a mapping), a FanParams, or None
    (null, or :data:`RUN_FAN` unresolved: no run)."""
    if fan is None or fan == RUN_FAN:
        return None
    if isinstance(fan, FanParams):
        return fan
    try:
        return FanParams(**(dataclasses.asdict(fan) if dataclasses.is_dataclass(fan) else dict(fan)))
    except TypeError as e:
        raise ValueError(f"{key} must be the fan section's keys (fov_deg, max_range, ...) or null, got {fan!r}: {e}") \
            from None
