"""The requests of ``python -m lcom.server``, one msgspec schema per op (docs/robot.md lists them).

A request's header is parsed once (:func:`parse_header`), checked for its
token and op by the server, then converted to its op's :class:`msgspec.Struct`
(:func:`validate`). msgspec checks every field's type and range in C; its
errors are rewritten here so that each names the field, what was expected and
the value sent, e.g.::

    seed = "abc": expected int, got str (the episode seed, an integer >= 0)
    start[0] = true: expected int, got bool (the robot's grid pose [x, y, heading 0-3])

Bools are not ints, strings are not numbers, unknown fields are refused (a
misspelt ``target_cel`` would otherwise be ignored), and a header nested too
deep for the parser is refused as such.
"""

from __future__ import annotations

import json
import re
from typing import Annotated, Any, Literal

import msgspec
from msgspec import Meta, Struct

from lcom.run.config import RANGES

#: the dtypes a buffer may have (its bytes are read with numpy in that dtype)
DTYPE_NAMES = ("uint8", "float32", "float16", "uint16", "float64")


class RequestError(ValueError):
    """A request the server refuses (its message says what is wrong)."""


NonNegative = Annotated[int, Meta(ge=0)]
Heading = Annotated[int, Meta(ge=0, le=3)]
Positive = Annotated[int, Meta(gt=0)]
Row3 = tuple[float, float, float]
Row4 = tuple[float, float, float, float]
Mat3 = tuple[Row3, Row3, Row3]
Mat4 = tuple[Row4, Row4, Row4, Row4]


class BufferSpec(Struct, forbid_unknown_fields=True):
    name: str
    dtype: Literal["uint8", "float32", "float16", "uint16", "float64"]
    shape: Annotated[list[Positive], Meta(min_length=1, max_length=3)]


class Request(Struct, forbid_unknown_fields=True, kw_only=True):
    """Fields every request may carry."""

    op: str
    token: str | None = None
    session: str | None = None
    buffers: list[BufferSpec] = []


class SessionRequest(Request, kw_only=True):
    session: str


class Ping(Request, kw_only=True):
    pass


class MapSpec(Struct, forbid_unknown_fields=True, kw_only=True):
    rows: Annotated[list[str], Meta(min_length=1)]
    resolution: Annotated[float, Meta(gt=0, le=1000)] = 0.25


Expression = Annotated[str, Meta(min_length=1, max_length=1000)]
Cell = tuple[NonNegative, NonNegative]
#: the most targets one search takes: the ``targets`` option's range (lcom.run.config.RANGES)
MAX_TARGETS = int(RANGES["targets"].high)


class Start(Request, kw_only=True):
    language: Expression | Annotated[list[Expression], Meta(min_length=1, max_length=MAX_TARGETS)]
    map: MapSpec
    start: tuple[NonNegative, NonNegative, Heading]
    overrides: list[str] = []
    seed: NonNegative = 0
    target_cell: Cell | None = None
    task_id: Annotated[str, Meta(min_length=1, max_length=200)] = "robot"
    target_cells: Annotated[list[Cell], Meta(min_length=1, max_length=MAX_TARGETS)] | None = None


class Act(SessionRequest, kw_only=True):
    pass


class Moved(SessionRequest, kw_only=True):
    pose: tuple[NonNegative, NonNegative, Heading] | None = None
    metric: tuple[float, float, float] | None = None


class Observe(SessionRequest, kw_only=True):
    K: Mat3
    T_world_cam: Mat4
    depth_K: Mat3 | None = None
    depth_T_world_cam: Mat4 | None = None


class Declared(SessionRequest, kw_only=True):
    success: bool


class Belief(SessionRequest, kw_only=True):
    pass


class End(SessionRequest, kw_only=True):
    pass


#: op name → its schema, in the order docs/robot.md lists them
OPS: dict[str, type[Request]] = {"ping": Ping, "start": Start, "act": Act, "moved": Moved, "observe": Observe,
                                 "declared": Declared, "belief": Belief, "end": End}

#: what a field means, appended to an error about it (keyed by its path without indices, else its top-level name)
HELP = {
    "session": "the id op=start returned",
    "map": '{"rows": ["..#=", ...], "resolution": metres}, north at the top, "." free, "=" furniture, "#" wall',
    "language": f'the expression to find, e.g. "the red mug", or a list of 1-{MAX_TARGETS} distinct expressions, '
                'one per target',
    "start": "the robot's grid pose [x, y, heading 0-3], heading 0 N, 1 E, 2 S, 3 W",
    "pose": "the robot's grid pose [x, y, heading 0-3], heading 0 N, 1 E, 2 S, 3 W",
    "metric": "odometry [x metres, y metres, yaw radians] in the map frame",
    "overrides": "a list of key=value strings: detector=..., planner=..., noise=...",
    "seed": "the episode seed, an integer >= 0",
    "target_cell": "the object's cell [x, y], for simulated robots only",
    "target_cells": "one cell [x, y] per target, in the order of language's expressions, for simulated robots only",
    "task_id": "a name for the search in logs",
    "K": "the RGB camera's 3x3 intrinsics, a list of rows",
    "T_world_cam": "the RGB camera's 4x4 pose, camera -> map, OpenCV axes",
    "depth_K": "the depth camera's 3x3 intrinsics",
    "depth_T_world_cam": "the depth camera's 4x4 pose, camera -> map",
    "success": "true or false: was the object at the Find's cell?",
    "map.rows": 'a non-empty list of strings, north at the top, "." free, "=" furniture, "#" wall',
    "map.resolution": "metres a cell side, > 0",
    "buffers": 'a list of {"name", "dtype", "shape"}, one per binary frame after the header',
    "buffers.name": "the buffer's name, e.g. rgb or depth",
    "buffers.dtype": "one of " + ", ".join(DTYPE_NAMES),
    "buffers.shape": "1-3 positive integers: height, width, channels",
    "token": "the server's shared secret",
}


def parse_header(data: bytes) -> dict:
    """The header frame as a JSON object; RequestError if it is not JSON, too deep, or not an object."""
    try:
        header = msgspec.json.decode(data)
    except msgspec.DecodeError as e:
        raise RequestError(f"the header is not JSON ({str(e)[:100]})") from None
    except RecursionError:  # msgspec stops at Python's recursion limit and unwinds cleanly
        raise RequestError("the header nests arrays/objects deeper than the server parses; a request's header "
                           "is at most 4 levels deep (docs/robot.md)") from None
    if not isinstance(header, dict):
        raise RequestError("the header must be a JSON object")
    return header


def validate(header: dict, schema: type[Request]) -> Request:
    """``header`` converted to ``schema``; RequestError naming the field, the expectation and the value."""
    try:
        return msgspec.convert(header, schema, strict=True)
    except msgspec.ValidationError as e:
        raise RequestError(explain(str(e), header, schema)) from None


def buffer_specs(header: dict) -> list[BufferSpec]:
    """``header.buffers`` as BufferSpecs (the same checks and messages as :func:`validate`)."""
    value = header.get("buffers", [])
    try:
        return msgspec.convert(value, list[BufferSpec], strict=True)
    except msgspec.ValidationError as e:
        raise RequestError(explain(str(e), {"op": header.get("op"), "buffers": value}, None,
                                   prefix="buffers")) from None


_AT = re.compile(r"(?s)(.*?)(?: - at `\$(.*)`)?")
_STEP = re.compile(r"\.([A-Za-z_][A-Za-z_0-9]*)|\[(\d+)\]")


def explain(message: str, header: dict, schema: type[Request] | None, prefix: str = "") -> str:
    """msgspec's ``Expected `int`, got `str` - at `$.seed` `` as ``seed = "abc": expected int, got str (...)``.

    ``prefix`` is the path of the value msgspec checked within ``header`` (empty: the header itself).
    """
    what, path = _AT.fullmatch(message).groups()
    path = prefix + (path or "")
    path = path.lstrip(".")
    what = what.replace("`", "").replace("str | array", "str or array of str")  # language: one or a list
    op = header.get("op")
    op = op if isinstance(op, str) else "request"
    m = re.fullmatch(r"Object contains unknown field (.*)", what)
    if m:
        name = f"{path}.{m[1]}" if path else m[1]
        fields = _field_names(schema) if schema is not None and not path else None
        known = f"; a {op} request has {', '.join(fields)}" if fields else ""
        return f"unknown field {name!r}{known}"
    m = re.fullmatch(r"Object missing required field (.*)", what)
    if m:
        name = f"{path}.{m[1]}" if path else m[1]
        return f"{op} needs {name}: {_help(name) or 'see docs/robot.md'}"
    # the value is quoted as the client sent it
    value, found = _at(header, path)
    shown = f" = {show(value)}" if found else ""
    note = _help(path)
    return f"{path or 'header'}{shown}: {what[:1].lower() + what[1:]}" + (f"; {note}" if note else "")


def _field_names(schema: type[Request]) -> list[str]:
    return [f for f in schema.__struct_fields__ if f not in ("op", "token", "buffers")]


def _help(path: str) -> str | None:
    bare = re.sub(r"\[\d+\]", "", path)
    return HELP.get(bare) or HELP.get(re.split(r"[.\[]", path, maxsplit=1)[0])


def _at(obj: Any, path: str) -> tuple[Any, bool]:
    """The value at a msgspec path (``map.rows[3]``) of the decoded header, and whether it exists."""
    for name, index in _STEP.findall("." + path if path and not path.startswith("[") else path):
        try:
            obj = obj[name] if name else obj[int(index)]
        except (KeyError, IndexError, TypeError):
            return None, False
    return obj, True


def show(value: Any, limit: int = 60) -> str:
    """A short JSON rendering of a client's value (long strings and lists are cut, never fully encoded)."""
    if isinstance(value, str) and len(value) > limit:
        return json.dumps(value[:limit]) + f"... ({len(value)} characters)"
    if isinstance(value, (list, dict)) and len(value) > 8:
        return f"a {'list' if isinstance(value, list) else 'object'} of {len(value)} items"
    try:
        text = json.dumps(value)
    except (TypeError, ValueError, RecursionError):
        text = repr(value)
    return text if len(text) <= limit else text[:limit] + "..."
