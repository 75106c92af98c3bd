"""The search server on loopback (ZeroMQ, lcom.tools.server): round-trip time, and memory after sessions end.

    python benchmarks/bench_server.py [--part latency|memory|all] [--steps 300] [--per-kind N]

latency: two identical sessions (grid map, simulated detector, greedy planner,
same seed) are driven in lockstep: one through the socket, one on the
server's own in-process agent (the baseline, measured in the same run).
Printed, p50 / p95 in ms: an empty ``ping``; ``act``; ``observe`` with a
320x240 RGB + float32 depth frame (537 kB, the simulated detector ignores the
pixels); a step's round trip minus its in-process work; and the hand-off to a
worker thread and back (``belief`` of a 16x16 map against ``ping``, which the
socket thread answers itself, interleaved). Target: the round trip for one step
<= 5 ms on loopback.

memory: ``python -m lcom.server`` in a subprocess; its resident memory
(/proc/PID/status VmRSS) after a warm-up session, then after each of
``--per-kind`` client sessions of each kind has ended: a small grid search
with 320x240 frames, a search sent 1280x960 frames, a 150x150 map, and
sessions abandoned mid-search (dropped after --idle-seconds). The baseline,
in the same run: the same server with its release of ended sessions' memory
(lcom.tools.server.session.release_memory) switched off. Also printed: a live
150x150 session's RSS against the server's estimate of what it holds.
"""

from __future__ import annotations

import argparse
import json
import socket
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np

GRID = ["." * 16] * 16


def pct(x, q):
    return float(np.percentile(np.asarray(x) * 1000, q))


def latency(steps: int) -> None:
    from lcom.model.camera import Camera, Intrinsics
    from lcom.model.grid import Pose
    from lcom.plugin.interfaces import Frame
    from lcom.tools.server.client import Client
    from lcom.tools.server.loop import serve
    from lcom.tools.server.session import SearchServer

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    server, stop = SearchServer(), threading.Event()
    addr = f"tcp://127.0.0.1:{port}"
    th = threading.Thread(target=serve, args=(server, addr), kwargs={"stop": stop.is_set}, daemon=True)
    th.start()
    c = Client(addr)
    ping = []
    for _ in range(steps):
        t0 = time.perf_counter()
        c.call("ping")
        ping.append(time.perf_counter() - t0)
    cam = Camera(Intrinsics.from_fov(320, 240, 90), np.eye(4))
    rgb, depth = np.zeros((240, 320, 3), np.uint8), np.ones((240, 320), np.float32)
    t = {"act_srv": [], "act_loc": [], "obs_srv": [], "obs_loc": []}
    start = {"map": {"rows": GRID, "resolution": 0.25}, "language": "the red mug", "start": [0, 0, 0],
             "overrides": ["detector=simulated", "planner=greedy"], "target_cell": [12, 12]}
    seed = 0
    while len(t["act_srv"]) < steps:
        c.start(GRID, "the red mug", [0, 0, 0], overrides=start["overrides"], seed=seed, target_cell=[12, 12])
        local = json.loads(server.handle([json.dumps({"op": "start", "seed": seed, **start}).encode()])[0])
        agent = server.sessions[local["session"]].agent
        seed += 1
        for _ in range(100):
            t0 = time.perf_counter()
            r = c.act()
            t["act_srv"].append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            la = agent.act()
            t["act_loc"].append(time.perf_counter() - t0)
            assert str(la) == r["action"]
            if r["kind"] == "move":
                pose = agent.problem.grid.move(agent.pose, r["direction"])
                c.moved(list(pose))
                agent.moved(pose)
            elif r["kind"] == "look":
                t0 = time.perf_counter()
                c.observe(rgb, depth, cam)
                t["obs_srv"].append(time.perf_counter() - t0)
                t0 = time.perf_counter()
                agent.observe(Frame(pose=Pose(*agent.pose), rgb=rgb, depth=depth, camera=cam, target_cell=(12, 12)))
                t["obs_loc"].append(time.perf_counter() - t0)
            else:
                ok = r["cell"] == [12, 12]
                c.declared(ok)
                agent.declared(ok)
                if ok:
                    break
        c.end()
        server.sessions.pop(local["session"], None)
    # the hand-off to a worker and back: belief of a 16x16 map (microseconds of work) against ping (answered on
    # the socket thread), interleaved
    c.start(GRID, "the red mug", [0, 0, 0], overrides=start["overrides"], target_cell=[12, 12])
    ping2, belief = [], []
    for _ in range(steps):
        t0 = time.perf_counter()
        c.call("ping")
        ping2.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        c.call("belief")
        belief.append(time.perf_counter() - t0)
    c.end()
    stop.set()
    th.join(timeout=5)
    print(f"loopback ZeroMQ: {len(ping)} pings, {len(t['act_srv'])} acts, {len(t['obs_srv'])} observes")
    print(f"  ping                 p50 {pct(ping, 50):6.2f}  p95 {pct(ping, 95):6.2f} ms")
    print(f"  belief 16x16 (a worker's round trip) p50 {pct(belief, 50):6.2f}  p95 {pct(belief, 95):6.2f} ms; "
          f"ping beside it p50 {pct(ping2, 50):6.2f}  p95 {pct(ping2, 95):6.2f} ms")
    for k, name in (("act", "act"), ("obs", "observe 320x240")):
        srv, loc = t[k + "_srv"], t[k + "_loc"]
        print(f"  {name:<16} server p50 {pct(srv, 50):6.2f}  p95 {pct(srv, 95):6.2f} ms;  in process "
              f"p50 {pct(loc, 50):6.2f}  p95 {pct(loc, 95):6.2f} ms")
    over = pct(t["obs_srv"], 95) - pct(t["obs_loc"], 95)
    print(f"  a Look's round trip beyond its in-process work: {over:.2f} ms at p95 (target <= 5 ms)")


def _status(pid: int) -> dict[str, float]:
    """VmRSS and VmHWM (peak) of a process, MB."""
    out = {}
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            key, _, value = line.partition(":")
            if key in ("VmRSS", "VmHWM"):
                out[key] = int(value.split()[0]) / 1024
    return out


def _serve(release: bool, idle: float, log):
    """A server subprocess on a free loopback port (release_memory a no-op unless ``release``); (proc, address)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    addr = f"tcp://127.0.0.1:{port}"
    code = ("import sys\nfrom lcom.tools.server import cli, loop, session\n"
            + ("" if release else "session.release_memory = loop.release_memory = lambda: None\n")
            + "sys.exit(cli.main(sys.argv[1:]))")
    proc = subprocess.Popen([sys.executable, "-c", code, "--bind", addr, "--idle-seconds", str(idle)],
                            stdout=log, stderr=log)
    from lcom.tools.server.client import Client

    c = Client(addr, timeout_ms=500)
    for _ in range(120):  # bounded: up to a minute for the server to start
        try:
            c.call("ping")
            break
        except Exception:  # noqa: BLE001 - not up yet (zmq.Again)
            c.close()
            c = Client(addr, timeout_ms=500)
            time.sleep(0.5)
    c.close()
    return proc, addr


def _search(addr: str, rows: list[str], frame_hw: tuple[int, int], steps: int, end: bool = True,
            on_start=None) -> None:
    """One client session: start, ``on_start()``, ``steps`` actions (Looks get a frame of ``frame_hw``), then end
    (or not: the client leaves)."""
    from lcom.model.camera import Camera, Intrinsics
    from lcom.tools.server.client import Client

    h, w = frame_hw
    cam = Camera(Intrinsics.from_fov(w, h, 90), np.eye(4))
    rgb, depth = np.zeros((h, w, 3), np.uint8), np.ones((h, w), np.float32)
    c = Client(addr, timeout_ms=600_000)
    n = len(rows)
    c.start(rows, "the red mug", [0, 0, 0], overrides=["detector=simulated", "planner=greedy"],
            target_cell=[n - 1, n - 1])
    if on_start is not None:
        on_start()
    for _ in range(steps):
        a = c.act()
        if a["kind"] == "move":
            c.moved([0, 0, a["direction"]])  # turned in place: the search goes on without finding
        elif a["kind"] == "look":
            c.observe(rgb, depth, cam)
        else:
            c.declared(False)
    if end:
        c.end()
    c.close()


def memory(sessions: int) -> None:
    from lcom.model.fan import FanParams
    from lcom.tools.server.client import Client
    from lcom.tools.server.session import CELL_HELD_BYTES, FAN_BUILD_BYTES, FAN_HELD_BYTES, fan_entries_bound

    small, big = ["." * 16] * 16, ["." * 150] * 150
    idle = 2.0
    kinds = [
        ("grid 16x16, 40 steps, 320x240 frames", lambda a: _search(a, small, (240, 320), 40)),
        ("grid 16x16, 1280x960 frames (8.6 MB a Look)", lambda a: _search(a, small, (960, 1280), 40)),
        ("map 150x150, 2 steps", lambda a: _search(a, big, (240, 320), 2)),
        ("abandoned mid-search (dropped when idle)", lambda a: _search(a, small, (960, 1280), 10, end=False)),
    ]
    results = {}
    for release in (True, False):
        with tempfile.TemporaryFile("w+") as log:
            proc, addr = _serve(release, idle, log)
            try:
                _search(addr, small, (240, 320), 5)  # warm-up: the agent's modules are imported
                rows = [("after a warm-up session", _status(proc.pid)["VmRSS"], None)]
                live_rss = []
                for name, run in kinds:
                    after = []
                    for i in range(sessions):
                        if name.startswith("map") and i == 0:  # its RSS while live, against the estimate
                            _search(addr, big, (240, 320), 2,
                                    on_start=lambda: live_rss.append(_status(proc.pid)["VmRSS"]))
                        else:
                            run(addr)
                        if name.startswith("abandoned"):
                            time.sleep(idle + 0.5)
                            ping = Client(addr)
                            ping.call("ping")  # the next request drops the idle sessions
                            ping.close()
                        after.append(_status(proc.pid)["VmRSS"])
                    rows.append((name, after[0], after[-1]))
                peak = _status(proc.pid)["VmHWM"]
            finally:
                proc.terminate()
                proc.wait(timeout=60)
            results[release] = (rows, peak, live_rss[0])
    entries = fan_entries_bound(150 * 150, FanParams(), 0.25)
    held = (entries * FAN_HELD_BYTES + 150 * 150 * CELL_HELD_BYTES) / 2**20
    print(f"server RSS (MB) after client sessions ended; {sessions} sessions of each kind, in order")
    print(f"  {'':<46} {'released':>21}   {'not released (baseline)':>23}")
    print(f"  {'':<46} {'first':>10} {'last':>10}   {'first':>11} {'last':>11}")
    for (name, f1, l1), (_, f0, l0) in zip(results[True][0], results[False][0]):
        fmt = lambda v: f"{v:10.0f}" if v is not None else " " * 10  # noqa: E731
        print(f"  {name:<46} {fmt(f1)} {fmt(l1)}   {fmt(f0)}  {fmt(l0)}")
    print(f"  peak RSS (VmHWM): released {results[True][1]:.0f} MB, not released {results[False][1]:.0f} MB")
    print(f"  a live 150x150 session: RSS {results[True][2]:.0f} MB; the server's estimate: holds {held:.0f} MB, "
          f"needs up to {entries * FAN_BUILD_BYTES / 2**20:.0f} MB while it starts (--max-session-mb bounds this)")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--part", choices=("latency", "memory", "all"), default="all")
    p.add_argument("--steps", type=int, default=300)
    p.add_argument("--per-kind", type=int, default=3, help="client sessions of each kind (default 3)")
    a = p.parse_args()
    if a.part in ("latency", "all"):
        latency(a.steps)
    if a.part in ("memory", "all"):
        memory(a.per_kind)


if __name__ == "__main__":
    main()
