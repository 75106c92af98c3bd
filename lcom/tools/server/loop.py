"""The server's socket loop: one thread owns a ZeroMQ ROUTER socket, worker threads run the sessions' work.

The socket thread parses and checks each request and answers ``ping`` and every
refusal itself. The work of a client session runs on worker threads (``start``
on its own, so that building a large map's fan table never delays another
client's ``act``), one request of a session at a time; replies come back to the
socket thread through a queue and a wake-up pipe. Received frames are read in
place (``copy=False``: the arrays of an ``observe`` are views of ZeroMQ's own
buffers).

Security: it listens on loopback by default. Another interface needs
``allow_remote`` and a shared token that every request must carry. Messages
over ``max_bytes`` are refused before they are parsed (over 4 × ``max_bytes``,
ZeroMQ drops the connection without buffering the message).

Shutdown: when ``stop()`` turns true it stops taking requests (new ones are
refused with a reason), lets the requests in flight finish for up to
``grace_seconds`` (none with ``hurry``), refuses what is left, logs, and returns.
"""

from __future__ import annotations

import logging
import os
import queue
import threading
import time
from typing import Callable

from lcom.tools.server.address import DEFAULT_BIND, bind_error, check_address, is_loopback
from lcom.tools.server.schema import RequestError
from lcom.tools.server.session import SearchServer, Session, release_memory

log = logging.getLogger(__name__)


def serve(server: SearchServer, bind: str = DEFAULT_BIND, allow_remote: bool = False,
          stop: Callable[[], bool] | None = None) -> None:
    """Serve on ``bind`` until ``stop()`` is true (checked every 100 ms) or forever, then shut down:
    requests in flight get up to ``grace_seconds`` to finish (none with ``hurry``), new ones are refused."""
    import zmq

    check_address(bind)
    if not is_loopback(bind):
        if not allow_remote:
            raise ValueError(f"{bind} is not a loopback address; listening on another interface needs "
                             "--allow-remote and a shared --token")
        if not server.token:
            raise ValueError("--allow-remote needs a shared --token that every request must carry")
    sock = zmq.Context.instance().socket(zmq.ROUTER)
    # a message over max_bytes gets a clear error; one over 4× that is dropped by zmq before it is buffered
    sock.setsockopt(zmq.MAXMSGSIZE, 4 * server.max_bytes)
    sock.setsockopt(zmq.LINGER, 0)
    try:
        sock.bind(bind)
    except zmq.ZMQError as e:
        sock.close()
        raise ValueError(bind_error(bind, e)) from None
    log.info("lcom search server on %s (%d workers, at most %d sessions, %d map cells, %.0f MB a session)",
             bind, server.workers, server.max_sessions, server.max_cells, server.max_session_mb)
    loop = _Loop(server, sock)
    try:
        loop.run(stop)
    finally:
        loop.close()


class _Loop:
    """The socket thread's state: the workers, their job queues, and the requests in flight."""

    def __init__(self, server: SearchServer, sock) -> None:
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
            if s.expire_idle():  # their memory is handed back on a worker (gc takes the GIL for a while)
                self.queues["op"].put((0, release_memory, False))  # job 0: no client waits for it
            if req.op == "ping":
                reply = s.execute(req, arrays)
            elif req.op == "start":
                s.admit(req)
                self._submit("start", prefix, lambda: self._start(req, arrays), release=True)
                return
            else:
                session = s.session_of(req)
                with s.lock:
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
            with self.server.lock:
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
                        # views of zmq's buffers, not copies: an observe's images are read in place
                        ident, *frames = [f.buffer for f in self.sock.recv_multipart(zmq.NOBLOCK, copy=False)]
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
            with s.lock:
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
