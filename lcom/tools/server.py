"""``python -m lcom.server``: the search agent served over ZeroMQ, for a robot's own stack in another process.

A ROS 2 node or a Spot SDK script starts a search (map, expression, or a
list of up to 4 expressions for a search of several targets, start pose,
the usual detector / planner / noise overrides), then asks for an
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
Each op's fields are checked against its schema (:mod:`lcom.tools.server_schema`):
an error names the field, what was expected and the value sent.

Threads: one thread owns the socket; it parses and checks each request and
answers ``ping`` and every refusal itself. The work of a client session runs
on worker threads (``start`` on its own, so that building a large map's fan
table never delays another client's ``act``), one request of a session at a
time; replies come back to the socket thread through a queue and a wake-up pipe.

Limits: ``max_sessions`` client sessions at once (starts in progress count);
``max_cells`` map cells; ``max_session_mb``, a bound on the memory one
session's start may take (estimated from the map and the fan before anything
is built, docs/robot.md); one request in flight per session. Sessions idle for
``idle_seconds`` are dropped (a client that disconnected mid-episode), and
logged; an ended session's memory is handed back to the system.

Security: it listens on loopback by default. Another interface needs
``--allow-remote`` and a shared ``--token`` that every request must carry.
Messages over ``max_bytes`` or images over ``max_side`` pixels a side are
refused before they are parsed (over 4 × ``max_bytes``, ZeroMQ drops the
connection without buffering the message).

Shutdown: SIGTERM or SIGINT stops taking requests (new ones are refused with
a reason), lets the requests in flight finish for up to ``grace_seconds``
(a second signal: at once), refuses what is left, logs, and exits 0.
"""

from __future__ import annotations

import argparse
import ctypes
import gc
import hmac
import json
import logging
import math
import os
import queue
import signal
import sys
import threading
import time
import uuid
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

try:  # the robot extra: without msgspec only main() runs, and it stops with the install command
    from lcom.tools.server_schema import RequestError
except ImportError:
    RequestError = ValueError

log = logging.getLogger(__name__)

DTYPES = {"uint8": np.uint8, "float32": np.float32, "float16": np.float16, "uint16": np.uint16, "float64": np.float64}
DEFAULT_BIND = "tcp://127.0.0.1:5555"
#: bytes a FanTable build takes per (pose, visible cell) entry at its peak: int64 pose and cell ids, their
#: concatenation, the lexsort order and the sorted copy (measured: 291 M entries of a 600×600 map, 16 GB peak)
FAN_BUILD_BYTES = 56
#: bytes a session holds per entry once built (int32 cell ids) and per cell (CSR offsets, belief, masks)
FAN_HELD_BYTES, CELL_HELD_BYTES = 4, 96
SCHEMES = ("tcp://", "ipc://", "inproc://")
#: the farthest a fan may reach, in cells: its offsets and rays are listed one by one (lcom/model/fan.py)
MAX_FAN_REACH = 200

__all__ = ["Client", "RequestError", "SearchServer", "decode", "main"]


def _loopback(address: str) -> bool:
    host = address.split("://", 1)[-1].rsplit(":", 1)[0].strip("[]")
    return address.startswith(("ipc://", "inproc://")) or host in ("127.0.0.1", "localhost", "::1")


def _bind_error(bind: str, e: Exception) -> str:
    """A ZMQError of ``bind()`` as one line naming the problem and the fix."""
    import zmq

    fix = "e.g. --bind tcp://127.0.0.1:5555 or --bind ipc:///tmp/lcom.sock"
    if getattr(e, "errno", None) == zmq.EADDRINUSE:
        return (f"cannot listen on {bind}: the address is already in use (another server on that port?); "
                f"stop that process or choose a free port, {fix}")
    if getattr(e, "errno", None) == getattr(zmq, "EACCES", 13):
        return f"cannot listen on {bind}: permission denied (ports below 1024 need root; an ipc path needs a " \
               f"writable folder); {fix}"
    reason = zmq.strerror(e.errno) if getattr(e, "errno", None) else str(e)
    return f"cannot listen on {bind}: {reason} (an address is tcp://HOST:PORT, PORT 1-65535, or ipc://PATH); {fix}"


def check_address(bind: str) -> None:
    """ValueError unless ``bind`` is a ZeroMQ address with a port in range (zmq itself wraps tcp://h:99999)."""
    fix = f"use tcp://HOST:PORT (e.g. {DEFAULT_BIND}) or ipc://PATH"
    if not bind.startswith(SCHEMES):
        raise ValueError(f"--bind {bind!r} is not a ZeroMQ address; {fix}")
    if bind.startswith("tcp://"):
        host, sep, port = bind[len("tcp://"):].rpartition(":")
        if not sep or not host:
            raise ValueError(f"--bind {bind!r} needs HOST:PORT after tcp://; {fix}")
        if port != "*" and not (port.isdigit() and 1 <= int(port) <= 65535):
            raise ValueError(f"--bind {bind!r}: the port {port!r} is not a number 1-65535 (or * for any); {fix}")


def release_memory() -> None:
    """Collect cycles and hand freed heap pages back to the system (glibc ``malloc_trim``).

    numpy arrays of a few MB come from glibc's arenas once its mmap threshold has
    risen (it does after the first large array is freed); without the trim an
    ended session's FanTable stays in the process's RSS.
    """
    gc.collect()
    try:
        ctypes.CDLL("libc.so.6").malloc_trim(0)
    except (OSError, AttributeError):  # not glibc: nothing to trim
        pass


def rss_mb() -> float:
    """This process's resident memory, MB (Linux /proc; 0 elsewhere)."""
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20
    except (OSError, ValueError, IndexError):
        return 0.0


# ----------------------------------------------------------------------------- decoding
def decode(frames: list[bytes], max_side: int = 4096) -> tuple[dict, dict[str, np.ndarray]]:
    """(header, {name: array}) of a request; RequestError for anything malformed."""
    from lcom.tools.server_schema import buffer_specs, parse_header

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
        if len(data) != expected:
            raise RequestError(f"buffer {name!r}: {len(data)} bytes but {spec.dtype} {shape} needs {expected} "
                               "(truncated or mis-described)")
        arrays[name] = np.frombuffer(data, dtype=DTYPES[spec.dtype]).reshape(shape)
    return header, arrays


def _matrix(value, key: str) -> np.ndarray | None:
    """A schema-checked matrix (rows of numbers) as float64; RequestError if it is not finite."""
    if value is None:
        return None
    m = np.asarray(value, dtype=np.float64)
    if not np.isfinite(m).all():
        raise RequestError(f"{key} must be a finite {m.shape[0]}x{m.shape[1]} matrix, got {m.tolist()}")
    return m


def _camera(K: np.ndarray, T: np.ndarray, h: int, w: int):
    from lcom.model.camera import Camera, Intrinsics

    if not (K[0, 0] > 0 and K[1, 1] > 0):
        raise RequestError(f"K's focal lengths must be > 0, got fx={K[0, 0]}, fy={K[1, 1]}")
    return Camera(Intrinsics(float(K[0, 0]), float(K[1, 1]), float(K[0, 2]), float(K[1, 2]), w, h), T)


def fan_entries_bound(n_free: int, fan: Any, resolution: float) -> int:
    """An upper bound on a map's FanTable entries: every free cell's 4 sectors, unclipped by walls or edges."""
    from lcom.model.fan import FanParams, _offsets_and_rays, _sector_mask

    params = FanParams(float(fan.fov_deg), float(fan.min_range), float(fan.max_range))
    reach = math.ceil(params.max_range / float(resolution))
    if reach > MAX_FAN_REACH:
        raise RequestError(f"map.resolution = {resolution}: a {params.max_range} m fan would reach {reach} cells, "
                           f"more than the server's {MAX_FAN_REACH}; use a coarser resolution or a shorter "
                           "fan.max_range")
    _, angles, _ = _offsets_and_rays(params, float(resolution))
    return int(n_free) * sum(int(_sector_mask(angles, t, params.fov_deg).sum()) for t in range(4))


def targets_of(req) -> tuple[str | list[str], Any]:
    """A start's expressions (one string, or a list of one per target) and its true cells, checked; RequestError
    naming the field. Two expressions that differ only in case, spacing or a full stop are one target twice."""
    from lcom.tools.server_schema import show

    several = not isinstance(req.language, str)
    exprs = list(req.language) if several else [req.language]
    seen: dict[str, int] = {}
    for k, e in enumerate(exprs):
        name = f"language[{k}]" if several else "language"
        if not e.strip():
            raise RequestError(f"{name} = {show(e)}: expected the expression to find, e.g. \"the red mug\"")
        key = " ".join(e.lower().split()).rstrip(".")
        if key in seen:
            raise RequestError(f"{name} = {show(e)} repeats language[{seen[key]}]: each target needs its own "
                               "expression; send each object once")
        seen[key] = k
    if req.target_cells is not None:
        if not several:
            raise RequestError("target_cells goes with a list of expressions in language; for one expression "
                               "send target_cell")
        if req.target_cell is not None:
            raise RequestError("start has target_cell and target_cells; send one of the two (target_cells: one "
                               "[x, y] per expression)")
        n = len(req.target_cells)
        if n != len(exprs):
            raise RequestError(f"target_cells = {show([list(c) for c in req.target_cells])}: {n} cell{'s' * (n > 1)} "
                               f"for {len(exprs)} expressions; send one [x, y] per expression, in their order")
        cells = [tuple(c) for c in req.target_cells]
        return exprs, (cells if len(cells) > 1 else cells[0])
    if several and len(exprs) > 1 and req.target_cell is not None:
        raise RequestError(f"target_cell = {show(list(req.target_cell))} is one target's cell, but language "
                           f"lists {len(exprs)}; send target_cells, one [x, y] per expression")
    return (exprs if several else req.language), req.target_cell


def _finite(v):
    """A reply value with NaN and ±inf as null (JSON has neither), in lists too (a Look of several targets)."""
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, list):
        return [_finite(x) for x in v]
    return v


def _several(agent) -> bool:
    """Whether a session searches for several targets (its replies then carry per-target fields)."""
    return int(getattr(agent, "n_targets", 1)) > 1


def _found(agent) -> dict:
    """A session of several targets: which are found, in the order of its expressions."""
    return {"found": list(agent.beliefs.found)}


# ----------------------------------------------------------------------------- sessions
@dataclass
class Session:
    agent: Any
    task: Any
    last: float
    busy: bool = False  # one of the session's requests is on a worker


class SearchServer:
    """The request handler (transport-free, so it is testable without sockets) and its ZeroMQ loop."""

    def __init__(self, token: str | None = None, max_bytes: int = 64 << 20, max_side: int = 4096,
                 idle_seconds: float = 600.0, max_sessions: int = 16, max_cells: int = 1 << 20,
                 max_session_mb: float = 2048.0, workers: int = 4, grace_seconds: float = 10.0):
        self.token, self.max_bytes, self.max_side = token, int(max_bytes), int(max_side)
        self.idle_seconds, self.max_sessions = float(idle_seconds), int(max_sessions)
        self.max_cells, self.max_session_mb = int(max_cells), float(max_session_mb)
        self.workers, self.grace_seconds = max(1, int(workers)), float(grace_seconds)
        self.sessions: dict[str, Session] = {}
        self.starting = 0  # starts accepted and not finished (they count against max_sessions)
        self.stop_reason: str | None = None  # set by whoever stops serve(): logged
        self.hurry = False  # stop without waiting for requests in flight
        self._lock = threading.RLock()

    # -- one request, in process: check it, then run it
    def handle(self, frames: list[bytes]) -> list[bytes]:
        try:
            req, arrays = self.check(frames)
            if self._expire():
                release_memory()
            if req.op == "start":
                self._admit(req)
                try:
                    return self.execute(req, arrays)
                finally:
                    with self._lock:
                        self.starting -= 1
                    release_memory()
            reply = self.execute(req, arrays)
            if req.op == "end":
                release_memory()
            return reply
        except Exception as e:  # every failure is a reply; the server keeps serving
            return self.refusal(e)

    def check(self, frames: list[bytes]):
        """The typed request and its buffers (size, JSON, token, op, then the op's schema); RequestError if not."""
        from lcom.tools.server_schema import OPS, validate

        size = sum(len(f) for f in frames)
        if size > self.max_bytes:
            raise RequestError(f"message of {size} bytes exceeds the server's {self.max_bytes}-byte limit")
        header, arrays = decode(frames, self.max_side)
        if self.token is not None and not hmac.compare_digest(str(header.get("token", "")), self.token):
            raise RequestError("unauthorized: this server needs the shared token in header.token")
        op = header.get("op")
        if not isinstance(op, str) or op not in OPS:
            raise RequestError(f"unknown op {op!r}; ops: {', '.join(OPS)}")
        return validate(header, OPS[op]), arrays

    def execute(self, req, arrays) -> list[bytes]:
        """Run a checked request; its reply frames (exceptions propagate)."""
        reply, buffers = getattr(self, f"op_{req.op}")(req, arrays)
        return [json.dumps({"ok": True, **reply}).encode(), *buffers]

    @staticmethod
    def refusal(e: BaseException) -> list[bytes]:
        """A failure as a reply: a client's mistake is not logged, a server bug is logged with its traceback."""
        from lcom.run.cli import user_errors

        if not isinstance(e, (RequestError, *user_errors())):
            log.error("request failed", exc_info=e)
        msg = " ".join(str(e).split()) or type(e).__name__
        return [json.dumps({"ok": False, "error": msg}).encode()]

    def _expire(self) -> bool:
        """Drop the sessions idle for more than ``idle_seconds`` (none with a request in flight); any dropped?"""
        now = time.monotonic()
        with self._lock:
            gone = [s for s, v in self.sessions.items() if not v.busy and now - v.last > self.idle_seconds]
            for sid in gone:
                log.warning("session %s idle for more than %.0f s (client gone?): dropped", sid, self.idle_seconds)
                del self.sessions[sid]
        return bool(gone)

    def _session(self, req) -> Session:
        with self._lock:
            s = self.sessions.get(req.session)
        if s is None:
            raise RequestError(f"unknown session {req.session!r}; start one with op=start (sessions idle "
                               f"{self.idle_seconds:.0f} s are dropped)")
        s.last = time.monotonic()
        return s

    def _admit(self, req) -> None:
        """Reserve a session slot for a start (cheap checks, on the socket thread); RequestError if full or too big."""
        rows = req.map.rows
        h, w = len(rows), max(len(r) for r in rows)
        if h * w > self.max_cells:
            raise RequestError(f"map: {w}x{h} = {h * w} cells exceeds the server's {self.max_cells}-cell limit "
                               "(--max-cells); send a smaller map or a coarser resolution")
        with self._lock:
            if len(self.sessions) + self.starting >= self.max_sessions:
                raise RequestError(f"the server holds {self.max_sessions} sessions (--max-sessions); end one first "
                                   f"(op=end), or wait for idle ones to be dropped after {self.idle_seconds:.0f} s")
            self.starting += 1

    # -- ops
    def op_ping(self, req, arrays):
        return {"sessions": len(self.sessions)}, []

    def op_start(self, req, arrays):
        from hydra.errors import HydraException
        from omegaconf.errors import OmegaConfBaseException

        from lcom.model.grid import GridMap, Pose
        from lcom.run.app import agent_from_config
        from lcom.run.cli import _composition_message
        from lcom.run.config import compose
        from lcom.tools.server_schema import show

        language, target_cell = targets_of(req)
        grid = GridMap.from_text("\n".join(req.map.rows), req.map.resolution)
        cells = [(f"target_cells[{k}]", c) for k, c in enumerate(req.target_cells or [])]
        for name, value in (("start", req.start), ("target_cell", req.target_cell), *cells):
            if value is not None and not (value[0] < grid.width and value[1] < grid.height):
                raise RequestError(f"{name} = {show(list(value))}: outside the {grid.width}x{grid.height} map "
                                   f"(x 0-{grid.width - 1}, y 0-{grid.height - 1}, y = 0 at the bottom row)")
        try:
            cfg = compose(["env=grid", *req.overrides])
        except (HydraException, OmegaConfBaseException) as e:
            raise RequestError(_composition_message(e)) from None
        entries = fan_entries_bound(int((grid.cells == 0).sum()), cfg.fan, grid.resolution)
        peak_mb = entries * FAN_BUILD_BYTES / 2**20
        if peak_mb > self.max_session_mb:
            raise RequestError(
                f"map: a {grid.width}x{grid.height} map at {grid.resolution} m with a {cfg.fan.max_range} m fan "
                f"needs up to {peak_mb:.0f} MB to start, over the server's {self.max_session_mb:.0f} MB a session "
                "(--max-session-mb); send a smaller map, a coarser resolution or a shorter fan.max_range")
        try:
            agent = agent_from_config(grid, language, Pose(*req.start), req.overrides, req.seed,
                                      target_cell, req.task_id)
        except (HydraException, OmegaConfBaseException) as e:
            raise RequestError(_composition_message(e)) from None
        sid = uuid.uuid4().hex
        held = (entries * FAN_HELD_BYTES + grid.n_cells * CELL_HELD_BYTES) / 2**20
        with self._lock:
            self.sessions[sid] = Session(agent, agent.task, time.monotonic())
        log.info("session %s started: %dx%d map, %s / %s, about %.0f MB", sid, grid.width, grid.height,
                 agent.names["detector"], agent.names["planner"], held)
        several = {"targets": list(agent.expressions)} if _several(agent) else {}
        return {"session": sid, **agent.names, **several}, []

    def op_act(self, req, arrays):
        from lcom.model.actions import Find, Move

        agent = self._session(req).agent
        a = agent.act()
        out: dict[str, Any] = {"action": str(a)}
        if isinstance(a, Move):
            out.update(kind="move", direction=int(a.direction))
        elif isinstance(a, Find):
            out.update(kind="find", cell=[a.x, a.y])
            if _several(agent):  # the target the Find is declared for (docs/design.md §9)
                out.update(target=agent.pending_target, expression=agent.expressions[agent.pending_target])
        else:
            out.update(kind="look")
        return out, []

    def op_moved(self, req, arrays):
        from lcom.model.grid import Pose
        from lcom.run.agent import snap_pose

        s = self._session(req)
        if (req.metric is None) == (req.pose is None):
            raise RequestError("moved needs pose [x, y, heading 0-3] or metric [x metres, y metres, yaw radians], "
                               "one of the two")
        if req.metric is not None:  # odometry: [x m, y m, yaw rad] in the map frame
            if not all(math.isfinite(v) for v in req.metric):
                raise RequestError(f"metric = {list(req.metric)}: expected finite [x metres, y metres, yaw radians]")
            pose = snap_pose(s.agent.problem.grid, *req.metric)
        else:
            pose = Pose(*req.pose)
        s.agent.moved(pose)
        return {"pose": list(s.agent.pose)}, []

    def op_observe(self, req, arrays):
        from lcom.plugin.interfaces import Frame

        s = self._session(req)
        rgb, depth = arrays.get("rgb"), arrays.get("depth")
        if rgb is None or depth is None:
            raise RequestError("observe needs buffers rgb (uint8 HxWx3) and depth (HxW metres, or uint16 mm)")
        if rgb.dtype != np.uint8 or rgb.ndim != 3 or rgb.shape[2] != 3:
            raise RequestError(f"rgb must be uint8 HxWx3, got {rgb.dtype} {list(rgb.shape)}")
        if depth.ndim != 2:
            raise RequestError(f"depth must be HxW, got shape {list(depth.shape)}")
        depth = depth.astype(np.float32) / 1000.0 if depth.dtype == np.uint16 else depth.astype(np.float32)
        cam = _camera(_matrix(req.K, "K"), _matrix(req.T_world_cam, "T_world_cam"), *rgb.shape[:2])
        dK, dT = _matrix(req.depth_K, "depth_K"), _matrix(req.depth_T_world_cam, "depth_T_world_cam")
        dcam = _camera(dK, dT, *depth.shape) if dK is not None and dT is not None else None
        frame = Frame(pose=s.agent.pose, rgb=rgb, depth=depth, camera=cam, depth_camera=dcam,
                      target_cell=s.task.target_cell)
        rec = s.agent.observe(frame)
        s.agent.last_detection = None  # its mask is frame-sized: a session keeps no frame between requests
        return {k: _finite(v) for k, v in rec.items()}, []

    def op_declared(self, req, arrays):
        s = self._session(req)
        target = s.agent.pending_target
        s.agent.declared(req.success)
        several = {"target": target, **_found(s.agent)} if _several(s.agent) else {}
        return {"done": s.agent.done, **several}, []

    def op_belief(self, req, arrays):
        s = self._session(req)
        b = np.ascontiguousarray(s.agent.belief.probs, dtype=np.float64)
        g = s.agent.problem.grid
        specs = [{"name": "belief", "dtype": "float64", "shape": [g.height, g.width]}]
        if not _several(s.agent):
            return {"buffers": specs}, [b.tobytes()]
        # several targets: ``belief`` is the unfound targets' mean, ``beliefs`` each target's own
        each = np.ascontiguousarray([x.probs for x in s.agent.beliefs.beliefs], dtype=np.float64)
        specs.append({"name": "beliefs", "dtype": "float64", "shape": [len(each), g.height, g.width]})
        return {"buffers": specs, **_found(s.agent)}, [b.tobytes(), each.tobytes()]

    def op_end(self, req, arrays):
        s = self._session(req)
        with self._lock:
            self.sessions.pop(req.session, None)
        return {"done": s.agent.done, **(_found(s.agent) if _several(s.agent) else {})}, []

    # -- the socket loop
    def serve(self, bind: str = DEFAULT_BIND, allow_remote: bool = False, stop: Callable[[], bool] | None = None) -> None:
        """Serve on ``bind`` until ``stop()`` is true (checked every 100 ms) or forever, then shut down:
        requests in flight get up to ``grace_seconds`` to finish (none with ``hurry``), new ones are refused."""
        import zmq

        check_address(bind)
        if not _loopback(bind):
            if not allow_remote:
                raise ValueError(f"{bind} is not a loopback address; listening on another interface needs "
                                 "--allow-remote and a shared --token")
            if not self.token:
                raise ValueError("--allow-remote needs a shared --token that every request must carry")
        sock = zmq.Context.instance().socket(zmq.ROUTER)
        # a message over max_bytes gets a clear error; one over 4× that is dropped by zmq before it is buffered
        sock.setsockopt(zmq.MAXMSGSIZE, 4 * self.max_bytes)
        sock.setsockopt(zmq.LINGER, 0)
        try:
            sock.bind(bind)
        except zmq.ZMQError as e:
            sock.close()
            raise ValueError(_bind_error(bind, e)) from None
        log.info("lcom search server on %s (%d workers, at most %d sessions, %d map cells, %.0f MB a session)",
                 bind, self.workers, self.max_sessions, self.max_cells, self.max_session_mb)
        loop = _Loop(self, sock)
        try:
            loop.run(stop)
        finally:
            loop.close()


class _Loop:
    """The socket thread's state: the workers, their job queues, and the requests in flight."""

    def __init__(self, server: SearchServer, sock):
        self.server, self.sock = server, sock
        self.done: queue.SimpleQueue = queue.SimpleQueue()  # (job id, reply frames) from the workers
        self.wake_r, self.wake_w = os.pipe()  # a worker writes a byte after each reply: wakes the poll
        os.set_blocking(self.wake_r, False)
        self.wake_lock, self.closed = threading.Lock(), False  # no write to a closed (or reused) descriptor
        self.inflight: dict[int, list[bytes]] = {}  # job id → the client's routing frames
        self.next_id = 0
        # starts on their own worker: a large map's fan table never holds up other sessions' act/observe,
        # and two starts never build their tables (the peak memory) at once
        self.queues = {"start": queue.SimpleQueue(), "op": queue.SimpleQueue()}
        self.threads = [threading.Thread(target=self._work, args=(self.queues[kind],), name=f"lcom-{kind}-{i}",
                                         daemon=True)
                        for kind, n in (("start", 1), ("op", server.workers)) for i in range(n)]
        for t in self.threads:
            t.start()
        self.stopping_since: float | None = None

    def _work(self, jobs: queue.SimpleQueue) -> None:
        while True:
            item = jobs.get()
            if item is None:
                return
            jid, fn, release = item
            try:
                frames = fn()
            except Exception as e:
                frames = self.server.refusal(e)
            item = fn = None  # the job's closure holds its session: an ended one is freed only without it
            if release:  # after a start (its build's temporaries) and an end (the session)
                release_memory()
            self.done.put((jid, frames))
            with self.wake_lock:
                if self.closed:  # the loop has shut down: the reply has no one to go to
                    return
                os.write(self.wake_w, b"\0")

    def _submit(self, kind: str, prefix: list[bytes], fn: Callable[[], list[bytes]], release: bool) -> None:
        self.next_id += 1
        self.inflight[self.next_id] = prefix
        self.queues[kind].put((self.next_id, fn, release))

    def _dispatch(self, prefix: list[bytes], frames: list[bytes]) -> None:
        s = self.server
        if self.stopping_since is not None:
            self.sock.send_multipart([*prefix, *s.refusal(RequestError(
                f"the server is shutting down ({s.stop_reason or 'stopped'}) and takes no new requests"))])
            return
        try:
            req, arrays = s.check(frames)
            if s._expire():  # their memory is handed back on a worker (gc takes the GIL for a while)
                self.queues["op"].put((0, release_memory, False))  # job 0: no client waits for it
            if req.op == "ping":
                reply = s.execute(req, arrays)
            elif req.op == "start":
                s._admit(req)
                self._submit("start", prefix, lambda: self._start(req, arrays), release=True)
                return
            else:
                session = s._session(req)
                with s._lock:
                    if session.busy:
                        raise RequestError(f"session {req.session} is still working on its previous request; "
                                           "wait for that reply before sending the next")
                    session.busy = True
                self._submit("op", prefix, lambda: self._op(session, req, arrays), release=req.op == "end")
                return
        except Exception as e:
            reply = s.refusal(e)
        self.sock.send_multipart([*prefix, *reply])

    def _start(self, req, arrays) -> list[bytes]:
        try:
            return self.server.execute(req, arrays)
        finally:
            with self.server._lock:
                self.server.starting -= 1

    def _op(self, session: Session, req, arrays) -> list[bytes]:
        try:
            return self.server.execute(req, arrays)
        finally:
            session.busy = False
            session.last = time.monotonic()

    def run(self, stop: Callable[[], bool] | None) -> None:
        import zmq

        s = self.server
        poller = zmq.Poller()
        poller.register(self.sock, zmq.POLLIN)
        poller.register(self.wake_r, zmq.POLLIN)
        while True:
            if self.stopping_since is None and stop is not None and stop():
                self.stopping_since = time.monotonic()
                log.info("lcom search server stopping (%s): %d requests in flight, up to %.0f s to finish them",
                         s.stop_reason or "stop requested", len(self.inflight), s.grace_seconds)
            if self.stopping_since is not None and (
                    not self.inflight or s.hurry or time.monotonic() - self.stopping_since > s.grace_seconds):
                break
            events = dict(poller.poll(100))
            if self.wake_r in events:
                try:
                    os.read(self.wake_r, 1 << 16)
                except BlockingIOError:
                    pass
            while True:
                try:
                    jid, frames = self.done.get_nowait()
                except queue.Empty:
                    break
                prefix = self.inflight.pop(jid, None)
                if prefix is not None and frames is not None:
                    self.sock.send_multipart([*prefix, *frames])
            if events.get(self.sock):
                for _ in range(64):  # then look at the workers' replies again
                    try:
                        ident, *frames = self.sock.recv_multipart(zmq.NOBLOCK)
                    except zmq.Again:
                        break
                    prefix = [ident]
                    if len(frames) > 1 and frames[0] == b"":  # a REQ client's empty delimiter
                        prefix, frames = [ident, b""], frames[1:]
                    self._dispatch(prefix, frames)
        if self.stopping_since is not None:
            left = len(self.inflight)
            for prefix in self.inflight.values():
                self.sock.send_multipart([*prefix, *s.refusal(RequestError(
                    f"the server stopped ({s.stop_reason or 'stopped'}) before this request finished; "
                    "send it again to a running server"))])
            self.inflight.clear()
            with s._lock:
                ended = len(s.sessions)
                s.sessions.clear()
            log.info("lcom search server stopped (%s): %d unfinished requests refused, %d sessions ended",
                     s.stop_reason or "stop requested", left, ended)

    def close(self) -> None:
        import zmq

        for kind, q in self.queues.items():
            for t in self.threads:
                if t.name.startswith(f"lcom-{kind}-"):
                    q.put(None)
        with self.wake_lock:
            self.closed = True
            os.close(self.wake_r)
            os.close(self.wake_w)
        self.sock.setsockopt(zmq.LINGER, 1000)  # the last replies and refusals still go out
        self.sock.close()
        release_memory()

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
    from lcom.run.extras import MissingExtra, require

    p = argparse.ArgumentParser(prog="python -m lcom.server", description=__doc__.split("\n\n")[0])
    p.add_argument("--bind", default=DEFAULT_BIND, help=f"ZeroMQ address (default {DEFAULT_BIND}: loopback only)")
    p.add_argument("--token", default=None, help="shared secret every request must carry (needed with --allow-remote)")
    p.add_argument("--allow-remote", action="store_true", help="listen on a non-loopback interface")
    p.add_argument("--max-bytes", type=int, default=64 << 20, help="largest request, bytes (64 MB)")
    p.add_argument("--idle-seconds", type=float, default=600.0, help="drop sessions idle this long (600)")
    p.add_argument("--max-sessions", type=int, default=16, help="client sessions at once (16)")
    p.add_argument("--max-cells", type=int, default=1 << 20, help="largest map, cells (1048576)")
    p.add_argument("--max-session-mb", type=float, default=2048.0,
                   help="memory one session's start may take, MB (2048; estimated from the map and the fan)")
    p.add_argument("--workers", type=int, default=4, help="threads that run sessions' act/observe (4)")
    p.add_argument("--grace-seconds", type=float, default=10.0,
                   help="on SIGTERM/SIGINT, how long requests in flight may take to finish (10)")
    a = p.parse_args(argv)
    for name, value, low in (("--max-bytes", a.max_bytes, 1), ("--max-sessions", a.max_sessions, 1),
                             ("--max-cells", a.max_cells, 1), ("--max-session-mb", a.max_session_mb, 1),
                             ("--workers", a.workers, 1), ("--idle-seconds", a.idle_seconds, 0),
                             ("--grace-seconds", a.grace_seconds, 0)):
        if not value >= low:
            fail(ValueError(f"{name} {value} is out of range: give a value >= {low}"))
    try:  # before any work: one line naming the install command
        require("zmq", "robot", "python -m lcom.server")
        require("msgspec", "robot", "python -m lcom.server")
    except MissingExtra as e:
        fail(e)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(message)s")
    server = SearchServer(a.token, a.max_bytes, idle_seconds=a.idle_seconds, max_sessions=a.max_sessions,
                          max_cells=a.max_cells, max_session_mb=a.max_session_mb, workers=a.workers,
                          grace_seconds=a.grace_seconds)
    stopping = threading.Event()

    def on_signal(signum, frame):  # runs on the main thread, between two polls of the socket loop
        if stopping.is_set():
            server.hurry = True  # a second signal: refuse what is in flight now
        server.stop_reason = signal.Signals(signum).name
        stopping.set()

    previous = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGTERM, signal.SIGINT)}
    try:
        server.serve(a.bind, a.allow_remote, stop=stopping.is_set)
    except ValueError as e:
        fail(e)
    except KeyboardInterrupt:
        pass
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return 0


if __name__ == "__main__":
    sys.exit(main())
