"""The server's wire protocol: a message's frames to and from (header, arrays), and the checks of a request.

A message is ``[header JSON, *binary buffers]``; the header's ``buffers`` lists
``{"name", "dtype", "shape"}`` for each binary frame, in order (C-ordered
arrays). A request is checked here before any session sees it: its size, its
JSON, the token, the op and the op's schema (:mod:`lcom.tools.server.schema`),
then each buffer's bytes against its description. Buffers are read in place
(``np.frombuffer``) and sent without a copy; arrays never go through JSON.
"""

from __future__ import annotations

import hmac
import json
import math
from typing import Any, Iterable

import numpy as np

from lcom.model.camera import Camera, Intrinsics
from lcom.tools.server.schema import OPS, Request, RequestError, buffer_specs, parse_header, validate

DTYPES = {"uint8": np.uint8, "float32": np.float32, "float16": np.float16, "uint16": np.uint16, "float64": np.float64}

#: what a frame may be: bytes, or a zero-copy view of a received frame
Buffer = Any


# ----------------------------------------------------------------------------- frames
def encode(fields: dict, arrays: dict[str, np.ndarray] | None = None) -> list[Buffer]:
    """A message's frames: ``fields`` as the JSON header, with ``buffers`` describing ``arrays``, then each array's
    bytes (a view of a C-contiguous array, not a copy)."""
    specs, data = [], []
    for name, a in (arrays or {}).items():
        a = np.ascontiguousarray(a)
        specs.append({"name": name, "dtype": str(a.dtype), "shape": list(a.shape)})
        data.append(memoryview(a).cast("B") if a.size else b"")
    header = {**fields, "buffers": specs} if arrays is not None else fields
    return [json.dumps(header).encode(), *data]


def decode(frames: list[Buffer], max_side: int = 4096) -> tuple[dict, dict[str, np.ndarray]]:
    """(header, {name: array}) of a request; RequestError for anything malformed. The arrays are read-only views
    of the frames' bytes."""
    if not frames:
        raise RequestError("empty message: send [header JSON, *buffers]")
    header = parse_header(frames[0])
    specs = buffer_specs(header)
    if len(specs) != len(frames) - 1:
        raise RequestError(f"header.buffers describes {len(specs)} buffers but {len(frames) - 1} were sent")
    arrays = {}
    for spec, data in zip(specs, frames[1:]):
        name, shape = spec.name, spec.shape
        if max(shape[:2]) > max_side:
            raise RequestError(f"buffer {name!r}: {shape} exceeds the server's {max_side} pixels a side")
        expected = int(np.prod(shape)) * np.dtype(DTYPES[spec.dtype]).itemsize
        if nbytes(data) != expected:
            raise RequestError(f"buffer {name!r}: {nbytes(data)} bytes but {spec.dtype} {shape} needs {expected} "
                               "(truncated or mis-described)")
        arrays[name] = np.frombuffer(data, dtype=DTYPES[spec.dtype]).reshape(shape)
    return header, arrays


def decode_reply(frames: list[Buffer]) -> dict:
    """A reply's fields, with each of its buffers as an array under its name; RequestError if it was refused."""
    reply, *bufs = frames
    out = json.loads(bytes(reply))
    if not out.get("ok"):
        raise RequestError(out.get("error", "refused"))
    for spec, b in zip(out.get("buffers", []), bufs):
        out[spec["name"]] = np.frombuffer(b, dtype=DTYPES[spec["dtype"]]).reshape(spec["shape"])
    return out


def nbytes(frame: Buffer) -> int:
    return frame.nbytes if isinstance(frame, memoryview) else len(frame)


def parse_request(frames: list[Buffer], max_bytes: int, max_side: int, token: str | None) -> tuple[Request, dict]:
    """The typed request and its buffers, checked in order: size, JSON, token, op, then the op's schema;
    RequestError naming what is wrong."""
    size = sum(nbytes(f) for f in frames)
    if size > max_bytes:
        raise RequestError(f"message of {size} bytes exceeds the server's {max_bytes}-byte limit")
    header, arrays = decode(frames, max_side)
    if token is not None and not hmac.compare_digest(str(header.get("token", "")), token):
        raise RequestError("unauthorized: this server needs the shared token in header.token")
    op = header.get("op")
    if not isinstance(op, str) or op not in OPS:
        raise RequestError(f"unknown op {op!r}; ops: {', '.join(OPS)}")
    return validate(header, OPS[op]), arrays


def refusal_frames(message: str) -> list[bytes]:
    return [json.dumps({"ok": False, "error": message}).encode()]


# ----------------------------------------------------------------------------- fields
def matrix(value: Iterable | None, key: str) -> np.ndarray | None:
    """A schema-checked matrix (rows of numbers) as float64; RequestError if it is not finite."""
    if value is None:
        return None
    m = np.asarray(value, dtype=np.float64)
    if not np.isfinite(m).all():
        raise RequestError(f"{key} must be a finite {m.shape[0]}x{m.shape[1]} matrix, got {m.tolist()}")
    return m


def camera(K: np.ndarray, T: np.ndarray, h: int, w: int) -> Camera:
    """The camera of a request's ``K`` and pose for an image of h×w pixels; RequestError for a focal length <= 0."""
    if not (K[0, 0] > 0 and K[1, 1] > 0):
        raise RequestError(f"K's focal lengths must be > 0, got fx={K[0, 0]}, fy={K[1, 1]}")
    return Camera(Intrinsics(float(K[0, 0]), float(K[1, 1]), float(K[0, 2]), float(K[1, 2]), w, h), T)


def finite(v):
    """A reply value with NaN and ±inf as null (JSON has neither), in lists too (a Look of several targets)."""
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, list):
        return [finite(x) for x in v]
    return v
