"""``python -m lcom.server``: the command line of the search server (its options, signals, and one-line errors).

A wrong value is one ``error:`` line and exit code 2; without the ``robot``
extra (pyzmq, msgspec) the command names the install command the same way.
SIGTERM or SIGINT stops taking requests and lets those in flight finish for up
to ``--grace-seconds`` (a second signal: at once), then it exits 0.
"""

from __future__ import annotations

import argparse
import logging
import signal
import threading

from lcom.run.cli import fail
from lcom.run.extras import MissingExtra, require
from lcom.tools.server.address import DEFAULT_BIND

try:  # the robot extra: without msgspec, main() stops with the install command
    from lcom.tools.server.loop import serve
    from lcom.tools.server.session import SearchServer
except ImportError as e:
    if e.name != "msgspec":
        raise
    serve = SearchServer = None
    _missing = str(e)

DESCRIPTION = "``python -m lcom.server``: the search agent served over ZeroMQ, for a robot's own stack in another process."


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m lcom.server", description=DESCRIPTION)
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
    if SearchServer is None:  # msgspec is there but does not import
        fail(MissingExtra(f"python -m lcom.server: {_missing}; reinstall the 'robot' extra: pip install -e \".[robot]\""))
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
        serve(server, a.bind, a.allow_remote, stop=stopping.is_set)
    except ValueError as e:
        fail(e)
    except KeyboardInterrupt:
        pass
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return 0
