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
Each op's fields are checked against its schema (:mod:`lcom.tools.server.schema`):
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

# The modules, each importing only those above it:
#   address   where it listens: loopback or not, --bind checked, bind errors in one line
#   schema    one msgspec schema per op, RequestError, the wording of a field's error
#   protocol  frames <-> (header, arrays), a request's checks, its matrices and cameras, a reply's numbers
#   session   SearchServer (the ops on client sessions, transport-free) and Session
#   loop      serve(): the ZeroMQ socket thread and the worker threads
#   client    Client, for a robot's Python stack
#   cli       main(): the command line; __main__ runs it
