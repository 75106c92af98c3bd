"""Episode logs in MCAP: every frame, camera model, pose, action, detection, g_L's noise and belief.

MCAP is the log container Foxglove Studio and the ROS 2 tools read (the
``mcap`` package). One file holds one episode, on these topics:

=====================  ==========================  ===========================================================
topic                  encoding                    content
=====================  ==========================  ===========================================================
``/lcom/episode``      json                        format/version, task, language, map (cells, resolution),
                                                   fan, start pose, target cell (null on a robot), the run's
                                                   config, the initial belief (float64, base64)
``/lcom/frame``        ``lcom-npz``                per Look: rgb, depth, camera K and T_world_cam (and the
                                                   depth camera's), pose, step (``np.savez`` bytes)
``/lcom/step``         json                        per action: t, pose, action, z, c, σ, ε_TPR, ε_TNR, reward,
                                                   entropy, the belief after it (float64, base64)
``/camera/rgb``        json (foxglove              the Look's image as JPEG, for viewing in Foxglove
                       CompressedImage)
=====================  ==========================  ===========================================================

Messages are written unchunked and flushed as they come, so a process
killed mid-episode leaves a log that :func:`read_log` reads up to its last
complete message (reported as ``truncated``). A log written by another
format version is refused by name. ``python -m lcom.replay`` replays logs
through any detector and g_L (:mod:`lcom.tools.replay`).
"""

from __future__ import annotations

import base64
import io
import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lcom.model.camera import Camera, Intrinsics
from lcom.model.grid import GridMap, Pose
from lcom.plugin.interfaces import Frame

FORMAT, VERSION = "lcom-recording", 1
TOPICS = ("/lcom/episode", "/lcom/frame", "/lcom/step", "/camera/rgb")


class LogError(ValueError):
    """A log that cannot be read: not MCAP, not an lcom recording, or another format version."""


def _b64(a: np.ndarray) -> str:
    """A belief as base64 float64 (exact: a replay through the same detector reproduces it bit for bit)."""
    return base64.b64encode(np.ascontiguousarray(a, dtype=np.float64).tobytes()).decode("ascii")


def _unb64(s: str) -> np.ndarray:
    return np.frombuffer(base64.b64decode(s), dtype=np.float64).copy()


def _npz(**arrays) -> bytes:
    buf = io.BytesIO()
    np.savez(buf, **{k: v for k, v in arrays.items() if v is not None})
    return buf.getvalue()


_COMPRESSED_IMAGE_SCHEMA = json.dumps({
    "title": "foxglove.CompressedImage", "type": "object",
    "properties": {"timestamp": {"type": "object", "properties": {"sec": {"type": "integer"},
                                                                  "nsec": {"type": "integer"}}},
                   "frame_id": {"type": "string"}, "format": {"type": "string"},
                   "data": {"type": "string", "contentEncoding": "base64"}},
}).encode()


class Recorder:
    """Writes one episode to ``path`` (a context manager; the file is complete when it closes)."""

    def __init__(self, path: str | os.PathLike, config: dict | None = None, repeat: int = 0, jpeg_quality: int = 85):
        from mcap.writer import CompressionType, Writer

        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._f = open(self.path, "wb")
        self._w = Writer(self._f, use_chunking=False, compression=CompressionType.NONE)
        self._w.start(profile="", library=f"lcom {_version()}")
        js = self._w.register_schema(name="lcom.json", encoding="jsonschema", data=b"{}")
        npz = self._w.register_schema(name="lcom.Frame", encoding="", data=b"")
        img = self._w.register_schema(name="foxglove.CompressedImage", encoding="jsonschema",
                                      data=_COMPRESSED_IMAGE_SCHEMA)
        self._ch = {
            "/lcom/episode": self._w.register_channel("/lcom/episode", "json", js),
            "/lcom/step": self._w.register_channel("/lcom/step", "json", js),
            "/lcom/frame": self._w.register_channel("/lcom/frame", "lcom-npz", npz),
            "/camera/rgb": self._w.register_channel("/camera/rgb", "json", img),
        }
        self.jpeg_quality = int(jpeg_quality)
        self.config, self.repeat = dict(config or {}), int(repeat)
        self._t = 0

    def _put(self, topic: str, data: bytes) -> None:
        self._t += 1  # log time: a counter in ns keeps the order; wall time lives in the messages
        self._w.add_message(self._ch[topic], log_time=self._t, publish_time=self._t, data=data)
        self._f.flush()

    def episode(self, task, problem, seed: int, belief: np.ndarray, prior: np.ndarray | None = None) -> None:
        grid, fan = problem.grid, problem.fan.params
        meta = {
            "format": FORMAT, "version": VERSION, "lcom": _version(), "task_id": task.task_id, "repeat": self.repeat,
            "seed": int(seed), "language": task.language, "start": list(task.start),
            "target_cell": list(task.target_cell) if task.target_cell is not None else None,
            "map": {"cells": np.asarray(grid.cells).astype(int).tolist(), "resolution": float(grid.resolution)},
            "fan": {"fov_deg": fan.fov_deg, "min_range": fan.min_range, "max_range": fan.max_range},
            "config": self.config, "belief": _b64(belief),
            "prior": None if prior is None else _b64(prior),  # as given to the belief (None: uniform)
        }
        self._put("/lcom/episode", json.dumps(meta).encode())

    def frame(self, t: int, frame) -> None:
        """A Look's frame (a frame without images, e.g. env=grid's, keeps its pose only)."""
        cam, dc = frame.camera, frame.depth_camera
        data = _npz(t=np.int64(t), pose=np.asarray(frame.pose, np.int64), rgb=frame.rgb,
                    depth=None if frame.depth is None else np.asarray(frame.depth, np.float32),
                    K=None if cam is None else cam.intrinsics.K, T_world_cam=None if cam is None else cam.T_world_cam,
                    depth_K=None if dc is None else dc.intrinsics.K,
                    depth_T_world_cam=None if dc is None else dc.T_world_cam)
        self._put("/lcom/frame", data)
        if frame.rgb is not None:
            import cv2

            ok, jpg = cv2.imencode(".jpg", np.ascontiguousarray(frame.rgb[..., ::-1]),
                                   [cv2.IMWRITE_JPEG_QUALITY, self.jpeg_quality])
            if ok:
                msg = {"timestamp": {"sec": int(t), "nsec": 0}, "frame_id": "rgb", "format": "jpeg",
                       "data": base64.b64encode(jpg.tobytes()).decode("ascii")}
                self._put("/camera/rgb", json.dumps(msg).encode())

    def step(self, record: dict, belief: np.ndarray, detection=None) -> None:
        self._put("/lcom/step", json.dumps({**record, "belief": _b64(belief)}).encode())

    def close(self) -> None:
        if self._f.closed:
            return
        try:
            self._w.finish()
        finally:
            self._f.close()

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


@dataclass
class Log:
    """One recorded episode, as :func:`read_log` returns it."""

    path: Path
    meta: dict
    steps: list[dict] = field(default_factory=list)
    frames: dict[int, dict] = field(default_factory=dict)  # step t → arrays
    truncated: bool = False

    @property
    def initial_belief(self) -> np.ndarray:
        return _unb64(self.meta["belief"])

    @property
    def prior(self) -> np.ndarray | None:
        """The prior the search started from, as it was given (None: uniform)."""
        p = self.meta.get("prior")
        return None if p is None else _unb64(p)

    def belief(self, i: int) -> np.ndarray:
        """The recorded belief after step ``i``."""
        return _unb64(self.steps[i]["belief"])

    def grid(self):
        m = self.meta["map"]
        return GridMap(np.asarray(m["cells"], dtype=np.int8), float(m["resolution"]))

    def frame(self, t: int, target_cell=None):
        """The Look at step ``t`` as an :class:`lcom.plugin.interfaces.Frame`."""
        z = self.frames[t]

        def camera(K, T, shape):
            h, w = shape[:2]
            return Camera(Intrinsics(float(K[0, 0]), float(K[1, 1]), float(K[0, 2]), float(K[1, 2]), w, h), T)

        rgb, depth = z.get("rgb"), z.get("depth")
        cam = camera(z["K"], z["T_world_cam"], rgb.shape if rgb is not None else depth.shape) if "K" in z else None
        dcam = camera(z["depth_K"], z["depth_T_world_cam"], depth.shape) if "depth_K" in z else None
        return Frame(pose=Pose(*(int(v) for v in z["pose"])), rgb=rgb, depth=depth, camera=cam,
                     depth_camera=dcam, target_cell=target_cell)


def read_log(path: str | os.PathLike) -> Log:
    """Read one episode log; a log cut short (the writer was killed) is read up to its last complete message."""
    from mcap.exceptions import McapError
    from mcap.records import Channel, Message
    from mcap.stream_reader import StreamReader

    path = Path(path)
    try:
        f = open(path, "rb")
    except OSError as e:
        raise LogError(f"cannot open the log {str(path)!r}: {e.strerror}") from None
    log = None
    truncated = False
    with f:
        try:
            channels: dict[int, str] = {}
            for record in StreamReader(f, skip_magic=False).records:  # in file order, as written
                if isinstance(record, Channel):
                    channels[record.id] = record.topic
                    continue
                if not isinstance(record, Message):
                    continue
                msg, topic = record, channels.get(record.channel_id)
                if topic == "/lcom/episode":
                    meta = json.loads(msg.data)
                    _check_version(path, meta)
                    log = Log(path, meta)
                elif log is None:
                    raise LogError(f"{path}: the first message is not /lcom/episode; not an lcom recording")
                elif topic == "/lcom/step":
                    log.steps.append(json.loads(msg.data))
                elif topic == "/lcom/frame":
                    with np.load(io.BytesIO(msg.data), allow_pickle=False) as z:
                        arrays = {k: z[k] for k in z.files}
                    log.frames[int(arrays["t"])] = arrays
        except LogError:
            raise
        except (McapError, EOFError, ValueError, OSError) as e:
            if log is None:
                raise LogError(f"{str(path)!r} is not a readable MCAP lcom recording ({type(e).__name__}: {e})") from None
            truncated = True  # a killed writer: keep what is complete
    if log is None:
        raise LogError(f"{str(path)!r} holds no /lcom/episode message; not an lcom recording")
    log.truncated = truncated
    return log


def _check_version(path: Path, meta: dict) -> None:
    if meta.get("format") != FORMAT:
        raise LogError(f"{path}: not an lcom recording (format {meta.get('format')!r})")
    if meta.get("version") != VERSION:
        raise LogError(f"{path} was written by lcom {meta.get('lcom', '?')} in recording format v{meta.get('version')}; "
                       f"this lcom reads v{VERSION}: replay it with that version, or re-record")


def _version() -> str:
    try:
        from importlib.metadata import version

        return version("lcom")
    except Exception:
        return "unknown"


def log_paths(args: list[str]) -> list[Path]:
    """Every ``.mcap`` file named, or found under a named folder."""
    out: list[Path] = []
    for a in args:
        p = Path(a)
        if p.is_dir():
            out += sorted(p.rglob("*.mcap"))
        else:
            out.append(p)
    return out
