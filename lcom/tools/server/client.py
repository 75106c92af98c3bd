"""A robot-side client of ``python -m lcom.server`` in Python: ``Client(address, token).start(...)``, then
``act`` / ``moved`` / ``observe`` / ``declared`` / ``end``, one request and one reply each (docs/robot.md)."""

from __future__ import annotations

import numpy as np

from lcom.model.camera import Camera
from lcom.tools.server.address import DEFAULT_BIND
from lcom.tools.server.protocol import decode_reply, encode


class Client:
    """A DEALER socket to a server; each method sends one request and returns its reply's fields (its buffers as
    arrays), or raises RequestError with the server's reason."""

    def __init__(self, address: str = DEFAULT_BIND, token: str | None = None, timeout_ms: int = 60000):
        import zmq

        self._sock = zmq.Context.instance().socket(zmq.DEALER)
        self._sock.setsockopt(zmq.LINGER, 0)
        self._sock.setsockopt(zmq.RCVTIMEO, timeout_ms)
        self._sock.connect(address)
        self.token, self.session = token, None

    def call(self, op: str, buffers: dict[str, np.ndarray] | None = None, **fields) -> dict:
        header = {"op": op, "token": self.token, "session": self.session, **fields}
        self._sock.send_multipart(encode(header, buffers or {}))
        return decode_reply(self._sock.recv_multipart())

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

    def observe(self, rgb, depth, camera: Camera, depth_camera: Camera | None = None) -> dict:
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
