"""The server's sessions: :class:`SearchServer` checks a request and runs its op on a client's session.

Transport-free (frames in, frames out: :meth:`SearchServer.handle`), so it is
testable without sockets; :mod:`lcom.tools.server.loop` serves it over ZeroMQ.
Each session is one :class:`lcom.run.agent.SearchAgent`, started by op
``start`` (map, expression(s), pose, overrides) and stepped by ``act``,
``moved``, ``observe``, ``declared``; ``belief`` reads it, ``end`` drops it.

Limits: ``max_sessions`` client sessions at once (starts in progress count);
``max_cells`` map cells; ``max_session_mb``, a bound on the memory one
session's start may take (estimated from the map and the fan before anything
is built, docs/robot.md). Sessions idle for ``idle_seconds`` are dropped (a
client that disconnected mid-episode), and logged; an ended session's memory is
handed back to the system (:func:`release_memory`).
"""

from __future__ import annotations

import ctypes
import gc
import logging
import math
import threading
import time
import uuid
from dataclasses import dataclass
from typing import Any

import numpy as np
from hydra.errors import HydraException
from omegaconf.errors import OmegaConfBaseException

from lcom.model.actions import Find, Move
from lcom.model.fan import FanParams, _offsets_and_rays, _sector_mask
from lcom.model.grid import GridMap, Pose
from lcom.plugin.interfaces import Frame
from lcom.run.agent import snap_pose
from lcom.run.app import agent_from_config
from lcom.run.cli import composition_message, user_errors
from lcom.run.config import compose
from lcom.tools.server.protocol import camera, encode, finite, matrix, parse_request, refusal_frames
from lcom.tools.server.schema import Request, RequestError, show

log = logging.getLogger(__name__)

#: bytes a FanTable build takes per (pose, visible cell) entry at its peak: int64 pose and cell ids, their
#: concatenation, the lexsort order and the sorted copy (measured: 291 M entries of a 600×600 map, 16 GB peak)
FAN_BUILD_BYTES = 56
#: bytes a session holds per entry once built (int32 cell ids) and per cell (CSR offsets, belief, masks)
FAN_HELD_BYTES, CELL_HELD_BYTES = 4, 96
#: the farthest a fan may reach, in cells: its offsets and rays are listed one by one (lcom/model/fan.py)
MAX_FAN_REACH = 200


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


def fan_entries_bound(n_free: int, fan: Any, resolution: float) -> int:
    """An upper bound on a map's FanTable entries: every free cell's 4 sectors, unclipped by walls or edges."""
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
    """The request handler: frames in, frames out (transport-free; :func:`lcom.tools.server.loop.serve` serves it)."""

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
        self.lock = threading.RLock()

    # -- one request, in process: check it, then run it
    def handle(self, frames: list[bytes]) -> list[bytes]:
        try:
            req, arrays = self.check(frames)
            if self.expire_idle():
                release_memory()
            if req.op == "start":
                self.admit(req)
                try:
                    return self.execute(req, arrays)
                finally:
                    with self.lock:
                        self.starting -= 1
                    release_memory()
            reply = self.execute(req, arrays)
            if req.op == "end":
                release_memory()
            return reply
        except Exception as e:  # every failure is a reply; the server keeps serving
            return self.refusal(e)

    def check(self, frames: list[bytes]) -> tuple[Request, dict[str, np.ndarray]]:
        """The typed request and its buffers (size, JSON, token, op, then the op's schema); RequestError if not."""
        return parse_request(frames, self.max_bytes, self.max_side, self.token)

    def execute(self, req, arrays) -> list[bytes]:
        """Run a checked request; its reply frames (exceptions propagate)."""
        reply, buffers = getattr(self, f"op_{req.op}")(req, arrays)
        return encode({"ok": True, **reply}, buffers or None)

    @staticmethod
    def refusal(e: BaseException) -> list[bytes]:
        """A failure as a reply: a client's mistake is not logged, a server bug is logged with its traceback."""
        if not isinstance(e, (RequestError, *user_errors())):
            log.error("request failed", exc_info=e)
        msg = " ".join(str(e).split()) or type(e).__name__
        return refusal_frames(msg)

    def expire_idle(self) -> bool:
        """Drop the sessions idle for more than ``idle_seconds`` (none with a request in flight); any dropped?"""
        now = time.monotonic()
        with self.lock:
            gone = [s for s, v in self.sessions.items() if not v.busy and now - v.last > self.idle_seconds]
            for sid in gone:
                log.warning("session %s idle for more than %.0f s (client gone?): dropped", sid, self.idle_seconds)
                del self.sessions[sid]
        return bool(gone)

    def session_of(self, req) -> Session:
        with self.lock:
            s = self.sessions.get(req.session)
        if s is None:
            raise RequestError(f"unknown session {req.session!r}; start one with op=start (sessions idle "
                               f"{self.idle_seconds:.0f} s are dropped)")
        s.last = time.monotonic()
        return s

    def admit(self, req) -> None:
        """Reserve a session slot for a start (cheap checks, on the socket thread); RequestError if full or too big."""
        rows = req.map.rows
        h, w = len(rows), max(len(r) for r in rows)
        if h * w > self.max_cells:
            raise RequestError(f"map: {w}x{h} = {h * w} cells exceeds the server's {self.max_cells}-cell limit "
                               "(--max-cells); send a smaller map or a coarser resolution")
        with self.lock:
            if len(self.sessions) + self.starting >= self.max_sessions:
                raise RequestError(f"the server holds {self.max_sessions} sessions (--max-sessions); end one first "
                                   f"(op=end), or wait for idle ones to be dropped after {self.idle_seconds:.0f} s")
            self.starting += 1

    # -- ops
    def op_ping(self, req, arrays):
        return {"sessions": len(self.sessions)}, {}

    def op_start(self, req, arrays):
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
            raise RequestError(composition_message(e)) from None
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
            raise RequestError(composition_message(e)) from None
        sid = uuid.uuid4().hex
        held = (entries * FAN_HELD_BYTES + grid.n_cells * CELL_HELD_BYTES) / 2**20
        with self.lock:
            self.sessions[sid] = Session(agent, agent.task, time.monotonic())
        log.info("session %s started: %dx%d map, %s / %s, about %.0f MB", sid, grid.width, grid.height,
                 agent.names["detector"], agent.names["planner"], held)
        several = {"targets": list(agent.expressions)} if _several(agent) else {}
        return {"session": sid, **agent.names, **several}, {}

    def op_act(self, req, arrays):
        agent = self.session_of(req).agent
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
        return out, {}

    def op_moved(self, req, arrays):
        s = self.session_of(req)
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
        return {"pose": list(s.agent.pose)}, {}

    def op_observe(self, req, arrays):
        s = self.session_of(req)
        rgb, depth = arrays.get("rgb"), arrays.get("depth")
        if rgb is None or depth is None:
            raise RequestError("observe needs buffers rgb (uint8 HxWx3) and depth (HxW metres, or uint16 mm)")
        if rgb.dtype != np.uint8 or rgb.ndim != 3 or rgb.shape[2] != 3:
            raise RequestError(f"rgb must be uint8 HxWx3, got {rgb.dtype} {list(rgb.shape)}")
        if depth.ndim != 2:
            raise RequestError(f"depth must be HxW, got shape {list(depth.shape)}")
        depth = depth.astype(np.float32) / 1000.0 if depth.dtype == np.uint16 else depth.astype(np.float32)
        cam = camera(matrix(req.K, "K"), matrix(req.T_world_cam, "T_world_cam"), *rgb.shape[:2])
        dK, dT = matrix(req.depth_K, "depth_K"), matrix(req.depth_T_world_cam, "depth_T_world_cam")
        dcam = camera(dK, dT, *depth.shape) if dK is not None and dT is not None else None
        frame = Frame(pose=s.agent.pose, rgb=rgb, depth=depth, camera=cam, depth_camera=dcam,
                      target_cell=s.task.target_cell)
        rec = s.agent.observe(frame)
        s.agent.last_detection = None  # its mask is frame-sized: a session keeps no frame between requests
        return {k: finite(v) for k, v in rec.items()}, {}

    def op_declared(self, req, arrays):
        s = self.session_of(req)
        target = s.agent.pending_target
        s.agent.declared(req.success)
        several = {"target": target, **_found(s.agent)} if _several(s.agent) else {}
        return {"done": s.agent.done, **several}, {}

    def op_belief(self, req, arrays):
        s = self.session_of(req)
        g = s.agent.problem.grid
        # copies: the reply is sent after the op returns; row y, column x
        b = np.array(s.agent.belief.probs, dtype=np.float64).reshape(g.height, g.width)
        if not _several(s.agent):
            return {}, {"belief": b}
        # several targets: ``belief`` is the unfound targets' mean, ``beliefs`` each target's own
        each = np.array([x.probs for x in s.agent.beliefs.beliefs], dtype=np.float64).reshape(-1, g.height, g.width)
        return _found(s.agent), {"belief": b, "beliefs": each}

    def op_end(self, req, arrays):
        s = self.session_of(req)
        with self.lock:
            self.sessions.pop(req.session, None)
        return {"done": s.agent.done, **(_found(s.agent) if _several(s.agent) else {})}, {}

