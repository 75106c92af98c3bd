"""Where the server listens: ZeroMQ addresses, checked before binding, and bind errors as one line.

Loopback (tcp on 127.0.0.1 / localhost / ::1, ipc, inproc) is the default; any
other interface needs ``--allow-remote`` and a shared ``--token``
(:func:`lcom.tools.server.loop.serve`). Needs neither pyzmq nor msgspec to import.
"""

from __future__ import annotations

DEFAULT_BIND = "tcp://127.0.0.1:5555"
SCHEMES = ("tcp://", "ipc://", "inproc://")


def is_loopback(address: str) -> bool:
    """Whether a ZeroMQ address listens on this machine only (loopback tcp, ipc, inproc)."""
    host = address.split("://", 1)[-1].rsplit(":", 1)[0].strip("[]")
    return address.startswith(("ipc://", "inproc://")) or host in ("127.0.0.1", "localhost", "::1")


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


def bind_error(bind: str, e: Exception) -> str:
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
