"""Round-trip time of the search server on loopback (ZeroMQ, lcom.tools.server).

    python benchmarks/bench_server.py [--steps 300]

Two identical sessions (grid map, simulated detector, greedy planner, same
seed) are driven in lockstep: one through the socket, one on the server's
own in-process agent (the baseline, measured in the same run). Printed,
p50 / p95 in ms: an empty ``ping``; ``act``; ``observe`` with a 320x240
RGB + float32 depth frame (537 kB, the simulated detector ignores the
pixels); and a step's round trip minus its in-process work.
Target: the round trip for one step <= 5 ms on loopback.
"""

from __future__ import annotations

import argparse
import json
import socket
import threading
import time

import numpy as np

GRID = ["." * 16] * 16


def pct(x, q):
    return float(np.percentile(np.asarray(x) * 1000, q))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--steps", type=int, default=300)
    a = p.parse_args()
    from lcom.model.camera import Camera, Intrinsics
    from lcom.model.grid import Pose
    from lcom.run.interfaces import Frame
    from lcom.tools.server import Client, SearchServer

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    server, stop = SearchServer(), threading.Event()
    addr = f"tcp://127.0.0.1:{port}"
    th = threading.Thread(target=server.serve, args=(addr,), kwargs={"stop": stop.is_set}, daemon=True)
    th.start()
    c = Client(addr)
    ping = []
    for _ in range(a.steps):
        t0 = time.perf_counter()
        c.call("ping")
        ping.append(time.perf_counter() - t0)
    cam = Camera(Intrinsics.from_fov(320, 240, 90), np.eye(4))
    rgb, depth = np.zeros((240, 320, 3), np.uint8), np.ones((240, 320), np.float32)
    t = {"act_srv": [], "act_loc": [], "obs_srv": [], "obs_loc": []}
    start = {"map": {"rows": GRID, "resolution": 0.25}, "language": "the red mug", "start": [0, 0, 0],
             "overrides": ["detector=simulated", "planner=greedy"], "target_cell": [12, 12]}
    seed = 0
    while len(t["act_srv"]) < a.steps:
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
    stop.set()
    th.join(timeout=5)
    print(f"loopback ZeroMQ: {len(ping)} pings, {len(t['act_srv'])} acts, {len(t['obs_srv'])} observes")
    print(f"  ping                 p50 {pct(ping, 50):6.2f}  p95 {pct(ping, 95):6.2f} ms")
    for k, name in (("act", "act"), ("obs", "observe 320x240")):
        srv, loc = t[k + "_srv"], t[k + "_loc"]
        print(f"  {name:<16} server p50 {pct(srv, 50):6.2f}  p95 {pct(srv, 95):6.2f} ms;  in process "
              f"p50 {pct(loc, 50):6.2f}  p95 {pct(loc, 95):6.2f} ms")
    over = pct(t["obs_srv"], 95) - pct(t["obs_loc"], 95)
    print(f"  a Look's round trip beyond its in-process work: {over:.2f} ms at p95 (target <= 5 ms)")


if __name__ == "__main__":
    main()
