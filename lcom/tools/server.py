"""``python -m lcom.server``: the search agent served over ZeroMQ, for a robot's own stack in another process.

A ROS 2 node or a Spot SDK script starts a search (map, expression, start
pose, the usual detector / planner / noise overrides), then asks for an
action, executes it, and reports back — the :class:`lcom.run.agent.SearchAgent`
protocol, one request per call (docs/robot.md has the message definitions):

    client → server   [header JSON, *binary buffers]
    server → client   [reply JSON,  *binary buffers]

Header: ``{"op": ..., "token": ..., "session": ..., <fields>, "buffers": [{"name", "dtype", "shape"}, ...]}``.
Ops: ``ping``, ``start``, ``act``, ``moved``, ``observe`` (buffers ``rgb``
uint8 H×W×3 and ``depth`` float32/float16 metres or uint16 millimetres), ``declared``,
``belief``, ``end``. Every reply has ``ok``; a refused request has
``"ok": false, "error": <what is wrong and how to fix it>`` and the server
goes on serving every client (a ROUTER socket: many robots, many sessions).

Security: it listens on loopback by default. Another interface needs
``--allow-remote`` and a shared ``--token`` that every request must carry.
Messages over ``max_bytes`` or images over ``max_side`` pixels a side are
refused before they are parsed (over 4 × ``max_bytes``, ZeroMQ drops the
connection without buffering the message). Sessions idle for ``idle_seconds`` are
dropped (a client that disconnected mid-episode), and logged.
"""

from __future__ import annotations

import argparse
import hmac
import json
import logging
import math
import sys
import time
import uuid
from dataclasses import dataclass
from typing import Any

import numpy as np

log = logging.getLogger(__name__)

DTYPES = {"uint8": np.uint8, "float32": np.float32, "float16": np.float16, "uint16": np.uint16, "float64": np.float64}
DEFAULT_BIND = "tcp://127.0.0.1:5555"


class RequestError(ValueError):
    """A request the server refuses (its message says what is wrong)."""


def _loopback(address: str) -> bool:
    host = address.split("://", 1)[-1].rsplit(":", 1)[0].strip("[]")
    return address.startswith(("ipc://", "inproc://")) or host in ("127.0.0.1", "localhost", "::1")


# ----------------------------------------------------------------------------- decoding
def decode(frames: list[bytes], max_side: int = 4096) -> tuple[dict, dict[str, np.ndarray]]:
    """(header, {name: array}) of a request; RequestError for anything malformed."""
    if not frames:
        raise RequestError("empty message: send [header JSON, *buffers]")
    try:
        header = json.loads(frames[0])
    except (UnicodeDecodeError, ValueError) as e:
        raise RequestError(f"the header is not JSON ({e.__class__.__name__}: {str(e)[:80]})") from None
    if not isinstance(header, dict):
        raise RequestError("the header must be a JSON object")
    specs = header.get("buffers", [])
    if not isinstance(specs, list) or len(specs) != len(frames) - 1:
        raise RequestError(f"header.buffers describes {len(specs) if isinstance(specs, list) else '?'} buffers but "
                           f"{len(frames) - 1} were sent")
    arrays = {}
    for spec, data in zip(specs, frames[1:]):
        if not isinstance(spec, dict) or not isinstance(spec.get("name"), str):
            raise RequestError("each header.buffers entry needs a name, dtype and shape")
        name, dtype, shape = spec["name"], spec.get("dtype"), spec.get("shape")
        if dtype not in DTYPES:
            raise RequestError(f"buffer {name!r}: dtype {dtype!r} is not one of {', '.join(DTYPES)}")
        if (not isinstance(shape, list) or not 1 <= len(shape) <= 3
                or not all(isinstance(n, int) and not isinstance(n, bool) and n > 0 for n in shape)):
            raise RequestError(f"buffer {name!r}: shape must be 1-3 positive integers, got {shape!r}")
        if max(shape[:2]) > max_side:
            raise RequestError(f"buffer {name!r}: {shape} exceeds the server's {max_side} pixels a side")
        expected = int(np.prod(shape)) * np.dtype(DTYPES[dtype]).itemsize
        if len(data) != expected:
            raise RequestError(f"buffer {name!r}: {len(data)} bytes but {dtype} {shape} needs {expected} "
                               "(truncated or mis-described)")
        arrays[name] = np.frombuffer(data, dtype=DTYPES[dtype]).reshape(shape)
    return header, arrays


def _matrix(header: dict, key: str, shape: tuple[int, int], required: bool = True) -> np.ndarray | None:
    v = header.get(key)
    if v is None:
        if required:
            raise RequestError(f"{key} is missing: a {shape[0]}x{shape[1]} matrix (list of rows)")
        return None
    try:
        m = np.asarray(v, dtype=np.float64)
    except (TypeError, ValueError):
        raise RequestError(f"{key} must be a {shape[0]}x{shape[1]} matrix of numbers") from None
    if m.shape != shape or not np.isfinite(m).all():
        raise RequestError(f"{key} must be a finite {shape[0]}x{shape[1]} matrix, got shape {m.shape}")
    return m


def _camera(K: np.ndarray, T: np.ndarray, h: int, w: int):
    from lcom.model.camera import Camera, Intrinsics

    if not (K[0, 0] > 0 and K[1, 1] > 0):
        raise RequestError(f"K's focal lengths must be > 0, got fx={K[0, 0]}, fy={K[1, 1]}")
    return Camera(Intrinsics(float(K[0, 0]), float(K[1, 1]), float(K[0, 2]), float(K[1, 2]), w, h), T)


# ----------------------------------------------------------------------------- sessions
@dataclass
class Session:
    agent: Any
    task: Any
    last: float


class SearchServer:
    """The request handler (transport-free, so it is testable without sockets) and its ZeroMQ loop."""

    def __init__(self, token: str | None = None, max_bytes: int = 64 << 20, max_side: int = 4096,
                 idle_seconds: float = 600.0, max_sessions: int = 64):
        self.token, self.max_bytes, self.max_side = token, int(max_bytes), int(max_side)
        self.idle_seconds, self.max_sessions = float(idle_seconds), int(max_sessions)
        self.sessions: dict[str, Session] = {}

    # -- one request
    def handle(self, frames: list[bytes]) -> list[bytes]:
        try:
            if sum(len(f) for f in frames) > self.max_bytes:
                raise RequestError(f"message of {sum(len(f) for f in frames)} bytes exceeds the server's "
                                   f"{self.max_bytes}-byte limit")
            header, arrays = decode(frames, self.max_side)
            if self.token is not None and not hmac.compare_digest(str(header.get("token", "")), self.token):
                raise RequestError("unauthorized: this server needs the shared token in header.token")
            self._expire()
            op = header.get("op")
            fn = getattr(self, f"op_{op}", None) if isinstance(op, str) and op.isidentifier() else None
            if fn is None:
                raise RequestError(f"unknown op {op!r}; ops: ping, start, act, moved, observe, declared, belief, end")
            reply, buffers = fn(header, arrays)
            return [json.dumps({"ok": True, **reply}).encode(), *buffers]
        except Exception as e:  # every failure is a reply; the server keeps serving
            from lcom.run.cli import user_errors

            if not isinstance(e, (RequestError, *user_errors())):
                log.exception("request failed")
            msg = " ".join(str(e).split()) or type(e).__name__
            return [json.dumps({"ok": False, "error": msg}).encode()]

    def _expire(self) -> None:
        now = time.monotonic()
        for sid in [s for s, v in self.sessions.items() if now - v.last > self.idle_seconds]:
            log.warning("session %s idle for more than %.0f s (client gone?): dropped", sid, self.idle_seconds)
            del self.sessions[sid]

    def _session(self, header: dict) -> Session:
        s = self.sessions.get(str(header.get("session")))
        if s is None:
            raise RequestError(f"unknown session {header.get('session')!r}; start one with op=start (sessions idle "
                               f"{self.idle_seconds:.0f} s are dropped)")
        s.last = time.monotonic()
        return s

    # -- ops
    def op_ping(self, header, arrays):
        return {"sessions": len(self.sessions)}, []

    def op_start(self, header, arrays):
        from lcom.model.grid import GridMap, Pose

        if len(self.sessions) >= self.max_sessions:
            raise RequestError(f"the server holds {self.max_sessions} sessions; end one first")
        language = header.get("language")
        if not isinstance(language, str) or not language.strip():
            raise RequestError("language must be the expression to find, e.g. 'the red mug'")
        grid_map = header.get("map")
        if not isinstance(grid_map, dict) or "rows" not in grid_map:
            raise RequestError("map must be {\"rows\": [\"..#.\", ...], \"resolution\": metres} (north at the top; "
                               "'.' free, '=' furniture, '#' wall)")
        rows = grid_map["rows"]
        if not isinstance(rows, list) or not rows or not all(isinstance(r, str) for r in rows):
            raise RequestError("map.rows must be a non-empty list of strings")
        if len(rows) * max(len(r) for r in rows) > self.max_side ** 2:
            raise RequestError("the map is larger than the server accepts")
        grid = GridMap.from_text("\n".join(rows), float(grid_map.get("resolution", 0.25)))
        overrides = header.get("overrides", [])
        if not isinstance(overrides, list) or not all(isinstance(o, str) for o in overrides):
            raise RequestError("overrides must be a list of key=value strings (detector=..., planner=..., noise=...)")
        from hydra.errors import HydraException
        from omegaconf.errors import OmegaConfBaseException

        from lcom.run.app import agent_from_config
        from lcom.run.cli import _composition_message

        start = header.get("start")
        if not (isinstance(start, list) and len(start) == 3 and all(isinstance(v, int) for v in start)):
            raise RequestError("start must be the robot's grid pose [x, y, heading 0-3]")
        target = header.get("target_cell")  # ground truth, for simulated robots only
        try:
            agent = agent_from_config(grid, language, Pose(*start), overrides, int(header.get("seed", 0)), target,
                                      str(header.get("task_id", "robot")))
        except (HydraException, OmegaConfBaseException) as e:
            raise RequestError(_composition_message(e)) from None
        sid = uuid.uuid4().hex
        self.sessions[sid] = Session(agent, agent.task, time.monotonic())
        return {"session": sid, **agent.names}, []

    def op_act(self, header, arrays):
        from lcom.model.actions import Find, Move

        a = self._session(header).agent.act()
        out: dict[str, Any] = {"action": str(a)}
        if isinstance(a, Move):
            out.update(kind="move", direction=int(a.direction))
        elif isinstance(a, Find):
            out.update(kind="find", cell=[a.x, a.y])
        else:
            out.update(kind="look")
        return out, []

    def op_moved(self, header, arrays):
        from lcom.run.agent import snap_pose
        from lcom.model.grid import Pose

        s = self._session(header)
        if "metric" in header:  # odometry: [x m, y m, yaw rad] in the map frame
            m = header["metric"]
            if not (isinstance(m, list) and len(m) == 3 and all(isinstance(v, (int, float)) for v in m)):
                raise RequestError("metric must be [x metres, y metres, yaw radians]")
            pose = snap_pose(s.agent.problem.grid, *(float(v) for v in m))
        else:
            p = header.get("pose")
            if not (isinstance(p, list) and len(p) == 3 and all(isinstance(v, int) for v in p)):
                raise RequestError("moved needs pose [x, y, heading 0-3] (or metric [x, y, yaw])")
            pose = Pose(*p)
        s.agent.moved(pose)
        return {"pose": list(s.agent.pose)}, []

    def op_observe(self, header, arrays):
        from lcom.run.interfaces import Frame

        s = self._session(header)
        rgb, depth = arrays.get("rgb"), arrays.get("depth")
        if rgb is None or depth is None:
            raise RequestError("observe needs buffers rgb (uint8 HxWx3) and depth (HxW metres, or uint16 mm)")
        if rgb.dtype != np.uint8 or rgb.ndim != 3 or rgb.shape[2] != 3:
            raise RequestError(f"rgb must be uint8 HxWx3, got {rgb.dtype} {list(rgb.shape)}")
        if depth.ndim != 2:
            raise RequestError(f"depth must be HxW, got shape {list(depth.shape)}")
        depth = depth.astype(np.float32) / 1000.0 if depth.dtype == np.uint16 else depth.astype(np.float32)
        cam = _camera(_matrix(header, "K", (3, 3)), _matrix(header, "T_world_cam", (4, 4)), *rgb.shape[:2])
        dK, dT = _matrix(header, "depth_K", (3, 3), False), _matrix(header, "depth_T_world_cam", (4, 4), False)
        dcam = _camera(dK, dT, *depth.shape) if dK is not None and dT is not None else None
        frame = Frame(pose=s.agent.pose, rgb=rgb, depth=depth, camera=cam, depth_camera=dcam,
                      target_cell=s.task.target_cell)
        rec = s.agent.observe(frame)
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in rec.items()}, []

    def op_declared(self, header, arrays):
        s = self._session(header)
        if not isinstance(header.get("success"), bool):
            raise RequestError("declared needs success: true or false (was the object at the Find's cell?)")
        s.agent.declared(header["success"])
        return {"done": s.agent.done}, []

    def op_belief(self, header, arrays):
        s = self._session(header)
        b = np.ascontiguousarray(s.agent.belief.probs, dtype=np.float64)
        g = s.agent.problem.grid
        return {"buffers": [{"name": "belief", "dtype": "float64", "shape": [g.height, g.width]}]}, [b.tobytes()]

    def op_end(self, header, arrays):
        s = self._session(header)
        del self.sessions[str(header["session"])]
        return {"done": s.agent.done}, []

    # -- the socket loop
    def serve(self, bind: str = DEFAULT_BIND, allow_remote: bool = False, stop=None) -> None:
        """Serve on ``bind`` until ``stop()`` is true (checked every 100 ms) or forever."""
        import zmq

        if not _loopback(bind):
            if not allow_remote:
                raise ValueError(f"{bind} is not a loopback address; listening on another interface needs "
                                 "--allow-remote and a shared --token")
            if not self.token:
                raise ValueError("--allow-remote needs a shared --token that every request must carry")
        ctx = zmq.Context.instance()
        sock = ctx.socket(zmq.ROUTER)
        # a message over max_bytes gets a clear error; one over 4× that is dropped by zmq before it is buffered
        sock.setsockopt(zmq.MAXMSGSIZE, 4 * self.max_bytes)
        sock.setsockopt(zmq.LINGER, 0)
        sock.bind(bind)
        log.info("lcom search server on %s", bind)
        try:
            while stop is None or not stop():
                if not sock.poll(100):
                    continue
                ident, *frames = sock.recv_multipart(copy=True)
                if len(frames) > 1 and frames[0] == b"":  # a REQ client's empty delimiter
                    reply = [b"", *self.handle(frames[1:])]
                else:
                    reply = self.handle(frames)
                sock.send_multipart([ident, *reply])
        finally:
            sock.close()


# ----------------------------------------------------------------------------- client
class Client:
    """A robot-side client: ``Client(address, token).start(...)`` then ``act`` / ``moved`` / ``observe`` / ``declared``."""

    def __init__(self, address: str = DEFAULT_BIND, token: str | None = None, timeout_ms: int = 60000):
        import zmq

        self._sock = zmq.Context.instance().socket(zmq.DEALER)
        self._sock.setsockopt(zmq.LINGER, 0)
        self._sock.setsockopt(zmq.RCVTIMEO, timeout_ms)
        self._sock.connect(address)
        self.token, self.session = token, None

    def call(self, op: str, buffers: dict[str, np.ndarray] | None = None, **fields) -> dict:
        specs, data = [], []
        for name, a in (buffers or {}).items():
            a = np.ascontiguousarray(a)
            specs.append({"name": name, "dtype": str(a.dtype), "shape": list(a.shape)})
            data.append(a.tobytes())
        header = {"op": op, "token": self.token, "session": self.session, **fields, "buffers": specs}
        self._sock.send_multipart([json.dumps(header).encode(), *data])
        reply, *bufs = self._sock.recv_multipart()
        out = json.loads(reply)
        if not out.get("ok"):
            raise RequestError(out.get("error", "refused"))
        for spec, b in zip(out.get("buffers", []), bufs):
            out[spec["name"]] = np.frombuffer(b, dtype=DTYPES[spec["dtype"]]).reshape(spec["shape"])
        return out

    def start(self, rows: list[str], language: str, start, resolution: float = 0.25, overrides=(), seed: int = 0,
              **extra) -> dict:
        r = self.call("start", map={"rows": list(rows), "resolution": resolution}, language=language,
                      start=[int(v) for v in start], overrides=list(overrides), seed=int(seed), **extra)
        self.session = r["session"]
        return r

    def act(self) -> dict:
        return self.call("act")

    def moved(self, pose) -> dict:
        return self.call("moved", pose=[int(v) for v in pose])

    def observe(self, rgb, depth, camera, depth_camera=None) -> dict:
        fields = {"K": camera.intrinsics.K.tolist(), "T_world_cam": np.asarray(camera.T_world_cam).tolist()}
        if depth_camera is not None:
            fields.update(depth_K=depth_camera.intrinsics.K.tolist(),
                          depth_T_world_cam=np.asarray(depth_camera.T_world_cam).tolist())
        return self.call("observe", {"rgb": rgb, "depth": np.asarray(depth, np.float32)}, **fields)

    def declared(self, success: bool) -> dict:
        return self.call("declared", success=bool(success))

    def end(self) -> dict:
        return self.call("end")

    def close(self) -> None:
        self._sock.close()


def main(argv: list[str] | None = None) -> int:
    from lcom.run.cli import fail

    p = argparse.ArgumentParser(prog="python -m lcom.server", description=__doc__.split("\n\n")[0])
    p.add_argument("--bind", default=DEFAULT_BIND, help=f"ZeroMQ address (default {DEFAULT_BIND}: loopback only)")
    p.add_argument("--token", default=None, help="shared secret every request must carry (needed with --allow-remote)")
    p.add_argument("--allow-remote", action="store_true", help="listen on a non-loopback interface")
    p.add_argument("--max-bytes", type=int, default=64 << 20)
    p.add_argument("--idle-seconds", type=float, default=600.0)
    a = p.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(message)s")
    try:
        SearchServer(a.token, a.max_bytes, idle_seconds=a.idle_seconds).serve(a.bind, a.allow_remote)
    except ValueError as e:
        fail(e)
    except KeyboardInterrupt:
        pass
    return 0


if __name__ == "__main__":
    sys.exit(main())
