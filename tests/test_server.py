"""lcom.server: a mock robot drives a household search through the ZeroMQ server with the in-process trace;
malformed requests are refused with a clear error while the server keeps serving; the token; remote binding."""

import json
import socket
import threading

import numpy as np
import pytest

zmq = pytest.importorskip("zmq")

from lcom.server import Client, RequestError, SearchServer, decode  # noqa: E402


def _port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def served():
    """A server on a loopback port in a thread; yields (address, server)."""
    server = SearchServer(token="s3cret", max_bytes=8 << 20, max_side=1024)
    addr = f"tcp://127.0.0.1:{_port()}"
    stop = threading.Event()
    t = threading.Thread(target=server.serve, args=(addr,), kwargs={"stop": stop.is_set}, daemon=True)
    t.start()
    yield addr, server
    stop.set()
    t.join(timeout=5)


GRID = ["........", "..==....", "........", "....#...", "........", "........"]


def test_a_grid_session_through_the_socket(served):
    addr, server = served
    c = Client(addr, token="s3cret")
    assert c.call("ping")["ok"]
    r = c.start(GRID, "the red mug", [0, 0, 0], overrides=["detector=simulated", "planner=greedy"], seed=3,
                target_cell=[6, 4])
    assert r["detector"] == "simulated" and len(server.sessions) == 1
    a = c.act()
    assert a["kind"] in ("move", "look", "find")
    b = c.call("belief")["belief"]
    assert b.shape == (6, 8) and np.isclose(b.sum(), 1.0)
    with pytest.raises(RequestError, match="was not the pending action"):
        c.declared(True) if a["kind"] != "find" else c.moved([0, 0, 0])
    c.end()
    assert not server.sessions
    c.close()


@pytest.mark.render
def test_a_mock_robot_drives_a_household_search_with_the_in_process_trace(served):
    household = pytest.importorskip("lcom_plugins.environments.household")
    from lcom.app import _section, noise_model
    from lcom.config import compose
    from lcom.episode import repeats_informative, run_episode
    from lcom.fan import FanParams, FanTable
    from lcom.plugins import build, get_plugin_host
    from lcom.problem import Rewards, SearchProblem

    addr, _ = served
    env = household.HouseholdEnv(suite="smoke")
    try:
        task = env.tasks(1, 0)[0]
        overrides = ["detector=vild", "planner=greedy"]
        # in process
        cfg = compose(["env=grid", *overrides])
        name, kw = _section(cfg, "detector")
        noise = noise_model(cfg, name, kw)
        det = build(get_plugin_host().detectors.get(name), kw)
        problem = SearchProblem(task.grid, FanTable(task.grid, FanParams(**cfg.fan)), noise.planning_params,
                                Rewards(**cfg.rewards), cfg.discount, cfg.delta, repeats_informative(det, "auto"),
                                noise.evidence)
        planner = build(get_plugin_host().planners.get("greedy"), {})
        ref = run_episode(task, env, det, planner, noise, problem, seed=11)
        # through the server: the client is the robot (it drives, renders, and judges a Find)
        c = Client(addr, token="s3cret")
        c.start(task.grid.to_text().splitlines(), task.language, list(task.start), task.grid.resolution,
                overrides=overrides, seed=11)
        env.reset(task)
        pose, steps = task.start, []
        for _ in range(len(ref.trace)):
            a = c.act()
            step = {"action": a["action"]}
            if a["kind"] == "move":
                pose = env.move(task, pose, a["direction"])
                c.moved(list(pose))
            elif a["kind"] == "look":
                f = env.observe(pose)
                r = c.observe(f.rgb, f.depth, f.camera)
                step.update(z=r["z"], c=r["c"])
            else:
                found = tuple(a["cell"]) == tuple(task.target_cell)
                if c.declared(found)["done"]:
                    steps.append(step)
                    break
            steps.append(step)
        c.end()
        c.close()
        want = [{k: s[k] for k in ("action", "z", "c") if k in s} for s in ref.trace]
        assert steps == want
    finally:
        env.close()


def _raw(addr):
    s = zmq.Context.instance().socket(zmq.DEALER)
    s.setsockopt(zmq.LINGER, 0)
    s.setsockopt(zmq.RCVTIMEO, 10000)
    s.connect(addr)
    return s


def _header(**kw):
    return json.dumps({"token": "s3cret", **kw}).encode()


def test_malformed_requests_are_refused_and_the_server_keeps_serving(served):
    addr, server = served
    good = Client(addr, token="s3cret")
    good.start(GRID, "the red mug", [0, 0, 0], overrides=["detector=simulated", "planner=greedy"], target_cell=[6, 4])
    sid = good.session
    img = {"name": "rgb", "dtype": "uint8", "shape": [4, 4, 3]}
    dep = {"name": "depth", "dtype": "float32", "shape": [4, 4]}
    K = [[2, 0, 2], [0, 2, 2], [0, 0, 1]]
    T = np.eye(4).tolist()
    bad = [
        ([b""], "not JSON"),
        ([b"{nope"], "not JSON"),
        ([b"[1, 2]"], "JSON object"),
        ([json.dumps({"op": "ping"}).encode()], "unauthorized"),
        ([json.dumps({"op": "ping", "token": "wrong"}).encode()], "unauthorized"),
        ([_header(op="fly")], "unknown op"),
        ([_header(op="__init__")], "unknown op"),
        ([_header(op=7)], "unknown op"),
        ([_header(op="act", session="nope")], "unknown session"),
        ([_header(op="act")], "unknown session"),
        ([_header(op="start")], "language"),
        ([_header(op="start", language="mug")], "map must be"),
        ([_header(op="start", language="mug", map={"rows": []})], "non-empty"),
        ([_header(op="start", language="mug", map={"rows": ["..", "...."]}, start=[0, 0, 0])], "row 2"),
        ([_header(op="start", language="mug", map={"rows": GRID}, start=[0, 0])], "start must be"),
        ([_header(op="start", language="mug", map={"rows": GRID}, start=[0, 0, 0], overrides="detector=x")],
         "overrides must be"),
        ([_header(op="start", language="mug", map={"rows": GRID}, start=[0, 0, 0], overrides=["detector=nope"])],
         "Available options in 'detector'"),
        ([_header(op="start", language="mug", map={"rows": GRID}, start=[4, 2, 0], overrides=["detector=simulated",
                                                                                           "planner=greedy"])],
         "wall"),
        ([_header(op="moved", session=sid, pose=[99, 0, 0])], "not the pending action"),
        ([_header(op="observe", session=sid, buffers=[img])], "describes 1 buffers but 0"),
        ([_header(op="observe", session=sid, buffers=[img]), b"\x00" * 10], "10 bytes but uint8 [4, 4, 3] needs 48"),
        ([_header(op="observe", session=sid, buffers=[{**img, "dtype": "object"}]), b"\x00" * 48], "dtype"),
        ([_header(op="observe", session=sid, buffers=[{**img, "shape": [100000, 4, 3]}]), b""], "pixels a side"),
        ([_header(op="observe", session=sid, buffers=[{**img, "shape": [-4, 4, 3]}]), b""], "positive integers"),
        ([_header(op="observe", session=sid, buffers=[{**img, "shape": "4x4"}]), b""], "positive integers"),
        ([_header(op="observe", session=sid, buffers=[{**img, "shape": [1, 1, 1, 1]}]), b"\x00"], "1-3"),
        ([_header(op="observe", session=sid, buffers=[{"dtype": "uint8", "shape": [1]}]), b"\x00"], "name"),
        ([_header(op="observe", session=sid, buffers=[img, dep]), b"\x00" * 48, b"\x00" * 64], "K is missing"),
        ([_header(op="declared", session=sid, success="yes")], "success: true or false"),
        ([_header(op="ping"), b"x" * (9 << 20)], "exceeds"),
        ([_header(op="moved", session=sid, metric=[1.0, "a", 0])], "metric must be"),
    ]
    raw = _raw(addr)
    for frames, needle in bad:
        raw.send_multipart(frames)
        reply = json.loads(raw.recv_multipart()[0])
        assert reply["ok"] is False and needle in reply["error"], (needle, reply)
        assert good.call("ping")["ok"]  # every other client is still served
    # the session of the good client is intact; an observe with wrong matrices is refused, a right one works
    a = good.act()
    while a["kind"] != "look":
        if a["kind"] == "move":
            good.moved([0, 0, a["direction"]])  # the robot reports where it got (here: it only turned)
        else:
            good.declared(False)
        a = good.act()
    frames = [_header(op="observe", session=sid, K=[[1, 2]], T_world_cam=T, buffers=[img, dep]),
              np.zeros((4, 4, 3), np.uint8).tobytes(), np.ones((4, 4), np.float32).tobytes()]
    raw.send_multipart(frames)
    assert "K must be a finite 3x3" in json.loads(raw.recv_multipart()[0])["error"]
    frames[0] = _header(op="observe", session=sid, K=K, T_world_cam=T, buffers=[img, dep])
    raw.send_multipart(frames)
    assert json.loads(raw.recv_multipart()[0])["ok"]
    raw.close()
    good.close()


def test_decode_by_hand():
    h, arrays = decode([json.dumps({"op": "x", "buffers": [{"name": "d", "dtype": "uint16", "shape": [2, 3]}]}).encode(),
                        np.arange(6, dtype=np.uint16).tobytes()])
    assert h["op"] == "x" and arrays["d"].tolist() == [[0, 1, 2], [3, 4, 5]]


def test_listening_beyond_loopback_needs_allow_remote_and_a_token():
    with pytest.raises(ValueError, match="--allow-remote"):
        SearchServer().serve("tcp://0.0.0.0:5999")
    with pytest.raises(ValueError, match="--token"):
        SearchServer().serve("tcp://0.0.0.0:5999", allow_remote=True)


def test_idle_sessions_are_dropped(served):
    addr, server = served
    c = Client(addr, token="s3cret")
    c.start(GRID, "the red mug", [0, 0, 0], overrides=["detector=simulated", "planner=greedy"], target_cell=[6, 4])
    server.idle_seconds = 0.0
    with pytest.raises(RequestError, match="unknown session"):
        c.act()
    c.close()
