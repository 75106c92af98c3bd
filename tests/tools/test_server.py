"""lcom.tools.server: a mock robot drives a household search through the ZeroMQ server with the in-process trace;
malformed requests are refused with a clear error naming the field while the server keeps serving; the token;
remote binding; a large start on a worker while other clients are answered; the limits; SIGTERM / SIGINT; --bind."""

import json
import socket
import threading

import numpy as np
import pytest

zmq = pytest.importorskip("zmq")

from lcom.tools.server.client import Client  # noqa: E402
from lcom.tools.server.loop import serve  # noqa: E402
from lcom.tools.server.protocol import decode  # noqa: E402
from lcom.tools.server.schema import RequestError  # noqa: E402
from lcom.tools.server.session import SearchServer  # noqa: E402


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
    t = threading.Thread(target=serve, args=(server, addr), kwargs={"stop": stop.is_set}, daemon=True)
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
    from lcom.model.fan import FanParams, FanTable
    from lcom.model.problem import Rewards, SearchProblem
    from lcom.plugin.host import build, get_plugin_host
    from lcom.run.config import compose
    from lcom.run.episode import repeats_informative, run_episode
    from lcom.run.factory import noise_model, section

    addr, _ = served
    env = household.HouseholdEnv(suite="smoke")
    try:
        task = env.tasks(1, 0)[0]
        overrides = ["detector=vild", "planner=greedy"]
        # in process
        cfg = compose(["env=grid", *overrides])
        name, kw = section(cfg, "detector")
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
    s.setsockopt(zmq.RCVTIMEO, 60000)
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
        ([_header(op="act")], "act needs session: the id op=start returned"),
        ([_header(op="act", session=3)], "session = 3: expected str, got int"),
        ([_header(op="start")], "start needs language: the expression to find"),
        ([_header(op="start", language="mug")], 'start needs map: {"rows"'),
        ([_header(op="start", language="mug", map={"rows": []})], "non-empty"),
        ([_header(op="start", language="mug", map={"rows": ["..", "...."]}, start=[0, 0, 0])], "row 2"),
        ([_header(op="start", language="mug", map={"rows": GRID}, start=[0, 0])],
         "start = [0, 0]: expected array of length 3, got 2; the robot's grid pose [x, y, heading 0-3]"),
        ([_header(op="start", language="mug", map={"rows": GRID}, start=[0, 0, 0], overrides="detector=x")],
         'overrides = "detector=x": expected array, got str; a list of key=value strings'),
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
        ([_header(op="observe", session=sid, buffers=[img, dep]), b"\x00" * 48, b"\x00" * 64],
         "observe needs K: the RGB camera's 3x3 intrinsics"),
        ([_header(op="declared", session=sid, success="yes")],
         'success = "yes": expected bool, got str; true or false'),
        ([_header(op="ping"), b"x" * (9 << 20)], "exceeds"),
        ([_header(op="moved", session=sid, metric=[1.0, "a", 0])],
         'metric[1] = "a": expected float, got str; odometry [x metres, y metres, yaw radians]'),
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
    assert json.loads(raw.recv_multipart()[0])["error"] == (
        "K = [[1, 2]]: expected array of length 3, got 1; the RGB camera's 3x3 intrinsics, a list of rows")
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
        serve(SearchServer(), "tcp://0.0.0.0:5999")
    with pytest.raises(ValueError, match="--token"):
        serve(SearchServer(), "tcp://0.0.0.0:5999", allow_remote=True)


def test_idle_sessions_are_dropped(served):
    addr, server = served
    c = Client(addr, token="s3cret")
    c.start(GRID, "the red mug", [0, 0, 0], overrides=["detector=simulated", "planner=greedy"], target_cell=[6, 4])
    server.idle_seconds = 0.0
    with pytest.raises(RequestError, match="unknown session"):
        c.act()
    c.close()


# ----------------------------------------------------------------------------- by hand, in process
def _req(op, *buffers, token="s3cret", **fields):
    """A request's frames: the header (with each buffer's spec) and the buffers' bytes."""
    specs = [{"name": n, "dtype": str(a.dtype), "shape": list(a.shape)} for n, a in buffers]
    head = {"op": op, **({"token": token} if token is not None else {}), **fields, "buffers": specs}
    return [json.dumps(head).encode(), *[np.ascontiguousarray(a).tobytes() for _, a in buffers]]


def _reply(frames):
    return json.loads(frames[0])


def test_loopback_addresses_by_hand():
    from lcom.tools.server.address import is_loopback

    for addr in ("tcp://127.0.0.1:5555", "tcp://localhost:1", "tcp://[::1]:7", "ipc:///tmp/lcom.sock", "inproc://x"):
        assert is_loopback(addr), addr
    for addr in ("tcp://0.0.0.0:5555", "tcp://10.1.2.3:5555", "tcp://*:5555", "tcp://127.0.0.1.evil.net:5",
                 "tcp://[::]:5"):
        assert not is_loopback(addr), addr


def test_decode_reads_every_dtype_and_checks_each_spec_by_hand():
    vals = {"uint8": [[[1, 2, 3]]], "float32": [0.5, -2.0], "float16": [1.5], "uint16": [[7], [65535]],
            "float64": [1e300]}
    bufs = [(k, np.asarray(v, dtype=k)) for k, v in vals.items()]
    h, arrays = decode(_req("x", *bufs))
    assert h["op"] == "x" and set(arrays) == set(vals)
    for k, v in vals.items():
        assert arrays[k].dtype == np.dtype(k) and arrays[k].tolist() == v
    assert decode([b'{"op": "ping"}']) == ({"op": "ping"}, {})  # no buffers key: none
    one = lambda shape, n=1, **kw: [json.dumps({"buffers": [{"name": "b", "dtype": "uint8", "shape": shape}]}).encode(),  # noqa: E731
                                    b"\x00" * n]
    assert decode(one([4, 4], 16), max_side=4)[1]["b"].shape == (4, 4)  # exactly max_side is allowed
    for frames, says in [
        (one([5, 1], 5), "[5, 1] exceeds the server's 4 pixels a side"),
        (one([5], 5), "exceeds"),  # a 1-D buffer's length is its side
        (one([1, 1, 5], 5), None),  # the third axis is channels, not a side
        (one([True]), "buffers[0].shape[0] = true: expected int, got bool; 1-3 positive integers: height, width"),
        (one([0], 0), "buffers[0].shape[0] = 0: expected int >= 1; 1-3 positive integers"),
        (one([1.0]), "buffers[0].shape[0] = 1.0: expected int, got float"),
        (one([]), "buffers[0].shape = []: expected array of length >= 1; 1-3 positive integers"),
        ([json.dumps({"buffers": "rgb"}).encode()], 'buffers = "rgb": expected array, got str; a list of {"name"'),
        ([json.dumps({"buffers": [{"name": 3, "dtype": "uint8", "shape": [1]}]}).encode(), b"\x00"],
         "buffers[0].name = 3: expected str, got int; the buffer's name"),
        ([json.dumps({"buffers": ["rgb"]}).encode(), b"\x00"], 'buffers[0] = "rgb": expected object, got str'),
        ([json.dumps({"op": "observe", "buffers": [{"dtype": "uint8", "shape": [1]}]}).encode(), b"\x00"],
         "observe needs buffers[0].name: the buffer's name, e.g. rgb or depth"),
        ([json.dumps({"buffers": [{"name": "b", "dtype": "uint8", "shape": [1], "order": "F"}]}).encode(), b"\x00"],
         "unknown field 'buffers[0].order'"),
        ([b'{"op": "\xff"}'], "the header is not JSON (Invalid UTF-8 encoded string)"),
        ([b"{"], "the header is not JSON (Input data was truncated)"),
        ([b"[" * 200_000 + b"]" * 200_000], "the header nests arrays/objects deeper than the server parses"),
        ([b'"text"'], "must be a JSON object"),
        ([], "empty message"),
    ]:
        if says is None:
            assert decode(frames, max_side=4)[1]["b"].shape == (1, 1, 5)
            continue
        with pytest.raises(RequestError) as e:
            decode(frames, max_side=4)
        assert says in str(e.value), (frames, str(e.value))


def test_matrices_and_cameras_from_a_header_by_hand():
    from lcom.tools.server.protocol import camera, matrix

    K = [[10, 0, 3.5], [0, 20, 2.5], [0, 0, 1]]
    m = matrix(K, "K")
    assert m.dtype == np.float64 and m.tolist() == K
    assert matrix(None, "depth_K") is None
    with pytest.raises(RequestError, match=r"^K must be a finite 3x3 matrix, got \[\[nan, 0.0, 0.0\]"):
        matrix([[float("nan"), 0, 0], [0, 1, 0], [0, 0, 1]], "K")
    T = np.eye(4)
    T[:3, 3] = [1, 2, 3]
    cam = camera(m, T, 6, 8)
    k = cam.intrinsics
    assert (k.fx, k.fy, k.cx, k.cy, k.width, k.height) == (10.0, 20.0, 3.5, 2.5, 8, 6)
    assert np.array_equal(cam.T_world_cam, T)
    for fx, fy in [(0, 20), (10, 0), (-1, 20), (10, -5)]:
        bad = m.copy()
        bad[0, 0], bad[1, 1] = fx, fy
        with pytest.raises(RequestError, match=f"fx={float(fx)}, fy={float(fy)}"):
            camera(bad, T, 6, 8)


def test_handle_checks_size_then_token_and_reports_every_failure_as_one_line(monkeypatch, caplog):
    import logging

    frames = _req("ping")
    n = sum(len(f) for f in frames)
    s = SearchServer(token="s3cret", max_bytes=n)
    assert _reply(s.handle(frames)) == {"ok": True, "sessions": 0}  # exactly max_bytes is allowed
    big = _req("ping", pad="x")
    m = sum(len(f) for f in big)
    assert _reply(s.handle(big)) == {"ok": False, "error": f"message of {m} bytes exceeds the server's {n}-byte limit"}
    assert "unauthorized" in _reply(s.handle(_req("ping", token="s3cres")))["error"]
    assert _reply(SearchServer().handle(_req("ping", token=None)))["ok"]  # no token configured: none needed
    assert _reply(s.handle(_req("nope")))["error"] == (
        "unknown op 'nope'; ops: ping, start, act, moved, observe, declared, belief, end")
    with caplog.at_level(logging.ERROR, logger="lcom.tools.server"):
        assert not _reply(s.handle(_req("act", session="x")))["ok"]
        assert not caplog.records  # a refused request is the client's error: not logged as a failure
        monkeypatch.setattr(SearchServer, "op_ping", lambda self, h, a: (_ for _ in ()).throw(KeyError("boom")))
        assert _reply(s.handle(_req("ping"))) == {"ok": False, "error": "'boom'"}
        assert len(caplog.records) == 1 and caplog.records[0].exc_info  # a server bug is logged with its traceback
        monkeypatch.setattr(SearchServer, "op_ping", lambda self, h, a: (_ for _ in ()).throw(RuntimeError()))
        assert _reply(s.handle(_req("ping"))) == {"ok": False, "error": "RuntimeError"}
        monkeypatch.setattr(SearchServer, "op_ping",
                            lambda self, h, a: (_ for _ in ()).throw(ValueError("two\n   lines")))
        assert _reply(s.handle(_req("ping"))) == {"ok": False, "error": "two lines"}
        assert len(caplog.records) == 2  # a ValueError is a user error: not logged


def test_idle_sessions_expire_after_strictly_more_than_idle_seconds(monkeypatch, caplog):
    import logging
    import types

    from lcom.model.actions import Find, Look, Move
    from lcom.tools.server import session as srv
    from lcom.tools.server.session import Session

    now = {"t": 200.0}
    monkeypatch.setattr(srv.time, "monotonic", lambda: now["t"])
    s = SearchServer(idle_seconds=10)
    agent = types.SimpleNamespace(done=False, actions=[Move(2), Find(3, 1), Look()])
    agent.act = lambda: agent.actions.pop(0)
    s.sessions = {"old": Session(None, None, 189.0), "edge": Session(agent, None, 190.0), "new": Session(None, None, 195)}
    with caplog.at_level(logging.WARNING, logger="lcom.tools.server"):
        assert _reply(s.handle(_req("ping", token=None))) == {"ok": True, "sessions": 2}
    assert set(s.sessions) == {"edge", "new"} and "session old idle for more than 10 s" in caplog.text
    assert _reply(s.handle(_req("act", token=None, session="edge"))) == {
        "ok": True, "action": "Move(S)", "kind": "move", "direction": 2}
    assert s.sessions["edge"].last == 200.0 and set(s.sessions) == {"edge", "new"}  # touched
    now["t"] = 205.5  # "new" is 10.5 s idle now, "edge" 5.5 s since it was touched
    assert _reply(s.handle(_req("act", token=None, session="edge"))) == {
        "ok": True, "action": "Find(3,1)", "kind": "find", "cell": [3, 1]}
    assert set(s.sessions) == {"edge"}
    assert _reply(s.handle(_req("act", token=None, session="edge"))) == {"ok": True, "action": "Look", "kind": "look"}
    err = _reply(s.handle(_req("act", token=None, session="gone")))["error"]
    assert err == "unknown session 'gone'; start one with op=start (sessions idle 10 s are dropped)"
    assert _reply(s.handle(_req("end", token=None, session="edge"))) == {"ok": True, "done": False}
    assert s.sessions == {}


ROOM = ["........", "........", "........", "........"]  # 8 x 4, y = 3 at the top


def test_a_session_through_handle_by_hand(monkeypatch):
    """start → act/moved (metric odometry) → observe (uint16 mm depth, a depth camera) → a failed Find → belief → end."""
    from lcom.model.actions import Find, Look, Move
    from lcom.plugin.interfaces import Detection
    from lcom.run.agent import ScriptedPlanner

    s = SearchServer(token="s3cret")
    r = _reply(s.handle(_req("start", language="the red mug", map={"rows": ROOM, "resolution": 0.5}, start=[1, 1, 0],
                             overrides=["detector=simulated", "planner=greedy"], seed=3, target_cell=[6, 2],
                             task_id="spot-1")))
    assert r["ok"] and (r["detector"], r["planner"], r["noise"]) == ("simulated", "greedy", "dynamic_both")
    sid = r["session"]
    assert set(s.sessions) == {sid} and len(sid) == 32
    agent = s.sessions[sid].agent
    assert s.sessions[sid].task is agent.task and agent.task.task_id == "spot-1" and agent.task.target_cell == (6, 2)
    assert agent.problem.grid.resolution == 0.5 and agent.problem.grid.width == 8 and agent.task.language == "the red mug"
    agent.planner = ScriptedPlanner([Move(1), Look(), Find(6, 2), Find(5, 2)])
    ask = lambda op, *b, **kw: _reply(s.handle(_req(op, *b, session=sid, **kw)))  # noqa: E731
    assert ask("act") == {"ok": True, "action": "Move(E)", "kind": "move", "direction": 1}
    # odometry in metres and radians: (1.2 m, 0.9 m) is cell (2, 1); yaw 0.3 rad is nearest east
    assert ask("moved", metric=[1.2, 0.9, 0.3]) == {"ok": True, "pose": [2, 1, 1]}
    assert ask("act")["kind"] == "look"
    seen = {}

    def detect(frame, language, problem):
        seen["frame"] = frame
        return Detection((5, 1), 0.25)

    monkeypatch.setattr(agent.detector, "detect", detect)
    rgb = np.zeros((2, 3, 3), np.uint8)
    depth = np.array([[1500, 0], [250, 65535]], np.uint16)  # millimetres, from a 2x2 depth camera
    K, dK = [[4, 0, 1.5], [0, 4, 1], [0, 0, 1]], [[2, 0, 1], [0, 2, 1], [0, 0, 1]]
    T, dT = np.eye(4).tolist(), (np.eye(4) * 2).tolist()
    rec = ask("observe", ("rgb", rgb), ("depth", depth), K=K, T_world_cam=T, depth_K=dK, depth_T_world_cam=dT)
    assert rec["ok"] and rec["z"] == [5, 1] and rec["c"] == 0.25 and rec["repeat"] is False
    f = seen["frame"]
    assert f.depth.dtype == np.float32 and np.allclose(f.depth, [[1.5, 0.0], [0.25, 65.535]])
    assert f.pose == (2, 1, 1) and f.target_cell == (6, 2) and f.rgb.shape == (2, 3, 3)
    assert (f.camera.intrinsics.width, f.camera.intrinsics.height, f.camera.intrinsics.fx) == (3, 2, 4.0)
    dk = f.depth_camera.intrinsics
    assert (dk.width, dk.height, dk.fx, dk.cy) == (2, 2, 2.0, 1.0) and np.array_equal(f.depth_camera.T_world_cam, dT)
    assert ask("act") == {"ok": True, "action": "Find(6,2)", "kind": "find", "cell": [6, 2]}
    assert ask("declared", success=False) == {"ok": True, "done": False}
    full = s.handle(_req("belief", session=sid))
    head = _reply(full)
    assert head == {"ok": True, "buffers": [{"name": "belief", "dtype": "float64", "shape": [4, 8]}]}
    b = np.frombuffer(full[1], np.float64).reshape(4, 8)
    assert b[2, 6] == 0.0 and b.sum() == pytest.approx(1.0)  # the failed Find's cell (6, 2) is row y = 2
    assert np.array_equal(b.ravel(), agent.belief.probs)
    assert ask("act")["cell"] == [5, 2]
    assert ask("declared", success=1)["error"] == (
        "success = 1: expected bool, got int; true or false: was the object at the Find's cell?")
    assert ask("declared", success=True) == {"ok": True, "done": True}
    assert ask("end") == {"ok": True, "done": True} and s.sessions == {}
    assert "unknown session" in ask("act")["error"]


def test_observe_depth_in_metres_and_a_reply_without_nan(monkeypatch):
    from lcom.model.actions import Look
    from lcom.plugin.interfaces import Detection
    from lcom.run.agent import ScriptedPlanner

    s = SearchServer()
    sid = _reply(s.handle(_req("start", token=None, language="mug", map={"rows": ROOM}, start=[0, 0, 1],
                               overrides=["detector=simulated", "planner=greedy"])))["session"]
    agent = s.sessions[sid].agent
    assert agent.problem.grid.resolution == 0.25 and agent.task.target_cell is None  # the defaults
    assert agent.task.task_id == "robot"
    agent.planner = ScriptedPlanner([Look(), Look(), Look()])
    got = []
    monkeypatch.setattr(agent.detector, "detect", lambda f, lang, p: got.append(f) or Detection(None, 0.5))
    ask = lambda op, *b, **kw: _reply(s.handle(_req(op, *b, token=None, session=sid, **kw)))  # noqa: E731
    cam = {"K": [[1, 0, 1], [0, 1, 1], [0, 0, 1]], "T_world_cam": np.eye(4).tolist()}
    rgb = np.zeros((2, 2, 3), np.uint8)
    for depth in (np.array([[1.25, 2], [3, 4]], np.float16), np.array([[1.25, 2], [3, 4]], np.float64)):
        ask("act")
        assert ask("observe", ("rgb", rgb), ("depth", depth), **cam)["z"] is None
        assert got[-1].depth.dtype == np.float32 and got[-1].depth.tolist() == [[1.25, 2.0], [3.0, 4.0]]
        assert got[-1].depth_camera is None
    ask("act")
    for bufs, says in [((("rgb", rgb),), "observe needs buffers rgb"),
                       ((("rgb", rgb.astype(np.float32)), ("depth", depth)), "rgb must be uint8 HxWx3, got float32"),
                       ((("rgb", rgb[..., :1]), ("depth", depth)), "rgb must be uint8 HxWx3"),
                       ((("rgb", rgb[0]), ("depth", depth)), "rgb must be uint8 HxWx3"),
                       ((("rgb", rgb), ("depth", rgb[..., 0].astype(np.float32).ravel())), "depth must be HxW")]:
        assert says in ask("observe", *bufs, **cam)["error"]
    monkeypatch.setattr(agent, "observe", lambda frame: {"z": [1, 2], "c": float("nan"), "sigma": float("inf"),
                                                         "tpr": 0.5, "repeat": True})
    assert ask("observe", ("rgb", rgb), ("depth", depth), **cam) == {
        "ok": True, "z": [1, 2], "c": None, "sigma": None, "tpr": 0.5, "repeat": True}


def test_start_refuses_malformed_fields_too_many_sessions_and_too_large_maps():
    s = SearchServer(max_cells=9, max_sessions=1)
    base = {"language": "mug", "map": {"rows": ["...", "...", "..."]}, "start": [0, 0, 0],
            "overrides": ["detector=simulated", "planner=greedy"]}
    pose = "; the robot's grid pose [x, y, heading 0-3], heading 0 N, 1 E, 2 S, 3 W"
    for change, says in [
        ({"language": "   "}, 'language = " ": expected the expression to find, e.g. "the red mug"'),
        ({"language": 3}, 'language = 3: expected str or array of str, got int; the expression to find, e.g. "the red mug"'),
        ({"language": ""}, "language = \"\": expected str of length >= 1; the expression to find, e.g. \"the red mug\""),
        ({"map": ["..."]}, 'map = ["..."]: expected object, got array; {"rows": ["..#=", ...], "resolution": metres}, '
                         'north at the top, "." free, "=" furniture, "#" wall'),
        ({"map": {"rows": "..."}}, 'map.rows = "...": expected array, got str; a non-empty list of strings'),
        ({"map": {"rows": ["...", 4]}}, "map.rows[1] = 4: expected str, got int"),
        ({"map": {"rows": ["..."], "resolution": "0.5"}}, 'map.resolution = "0.5": expected float, got str; metres'),
        ({"map": {"rows": ["..."], "resolution": 0}}, "map.resolution = 0: expected float > 0.0"),
        ({"map": {"rows": ["..."], "resolution": 1e-6}}, "map.resolution = 1e-06: a 4.0 m fan would reach 4000000 "
                                                         "cells, more than the server's 200; use a coarser resolution"),
        ({"map": {"rows": ["...", "...", "...."]}},
         "map: 4x3 = 12 cells exceeds the server's 9-cell limit (--max-cells); send a smaller map"),
        ({"overrides": ["x", 1]}, "overrides[1] = 1: expected str, got int; a list of key=value strings"),
        ({"start": [0, 0.0, 0]}, "start[1] = 0.0: expected int, got float" + pose),
        ({"start": [True, 1, 0]}, "start[0] = true: expected int, got bool" + pose),
        ({"start": [0, 0, 4]}, "start[2] = 4: expected int <= 3" + pose),
        ({"start": [-1, 0, 0]}, "start[0] = -1: expected int >= 0" + pose),
        ({"start": "0 0 0"}, 'start = "0 0 0": expected array, got str' + pose),
        ({"start": [3, 0, 0]}, "start = [3, 0, 0]: outside the 3x3 map (x 0-2, y 0-2, y = 0 at the bottom row)"),
        ({"target_cell": [50, 50]},
         "target_cell = [50, 50]: outside the 3x3 map (x 0-2, y 0-2, y = 0 at the bottom row)"),
        ({"target_cell": [1, 1, 1]}, "target_cell = [1, 1, 1]: expected array of length 2, got 3; the object's cell"),
        ({"seed": "abc"}, 'seed = "abc": expected int, got str; the episode seed, an integer >= 0'),
        ({"seed": -3}, "seed = -3: expected int >= 0; the episode seed"),
        ({"seed": True}, "seed = true: expected int, got bool"),
        ({"task_id": 5}, "task_id = 5: expected str, got int"),
        ({"target": [1, 1]}, "unknown field 'target'; a start request has session, language, map, start, overrides, "
                             "seed, target_cell, task_id"),
        ({"map": {"rows": ["..."], "res": 1}}, "unknown field 'map.res'"),
    ]:
        err = _reply(s.handle(_req("start", token=None, **{**base, **change})))["error"]
        assert err.startswith(says), (change, err)
    assert s.sessions == {} and s.starting == 0
    assert _reply(s.handle(_req("start", token=None, **base)))["ok"]  # 3 x 3 = max_cells is allowed
    assert _reply(s.handle(_req("start", token=None, **base)))["error"] == (
        "the server holds 1 sessions (--max-sessions); end one first (op=end), or wait for idle ones to be dropped "
        "after 600 s")
    assert s.starting == 0


def test_moved_by_pose_and_malformed_poses(monkeypatch):
    from lcom.model.actions import Move
    from lcom.run.agent import ScriptedPlanner

    s = SearchServer()
    sid = _reply(s.handle(_req("start", token=None, language="mug", map={"rows": ROOM}, start=[0, 0, 1],
                               overrides=["detector=simulated", "planner=greedy"])))["session"]
    s.sessions[sid].agent.planner = ScriptedPlanner([Move(0)] * 3)
    ask = lambda op, **kw: _reply(s.handle(_req(op, token=None, session=sid, **kw)))  # noqa: E731
    ask("act")
    grid_pose = "the robot's grid pose [x, y, heading 0-3], heading 0 N, 1 E, 2 S, 3 W"
    for bad, says in [([0, 1], "pose = [0, 1]: expected array of length 3, got 2; "),
                      ([0, 1.0, 0], "pose[1] = 1.0: expected int, got float; "),
                      ("0,1,0", 'pose = "0,1,0": expected array | null, got str; ')]:
        assert ask("moved", pose=bad)["error"] == says + grid_pose, bad
    odometry = "odometry [x metres, y metres, yaw radians] in the map frame"
    for bad, says in [([0.1, 0.2], "metric = [0.1, 0.2]: expected array of length 3, got 2; "),
                      ([0, 0, "n"], 'metric[2] = "n": expected float, got str; '),
                      ([0, 0, True], "metric[2] = true: expected float, got bool; "), (5, "metric = 5: expected array | null, got int; ")]:
        assert ask("moved", metric=bad)["error"] == says + odometry, bad
    for fields in ({}, {"pose": None}, {"pose": [0, 1, 0], "metric": [0, 0, 0]}):
        assert ask("moved", **fields)["error"] == (
            "moved needs pose [x, y, heading 0-3] or metric [x metres, y metres, yaw radians], one of the two")
    assert ask("moved", pose=[0, 1, 0]) == {"ok": True, "pose": [0, 1, 0]}
    ask("act")
    assert ask("moved", metric=[0, 0.5, 1]) == {"ok": True, "pose": [0, 2, 0]}  # ints are numbers; 1 rad: north


def test_a_req_client_gets_its_reply_through_the_socket(served):
    addr, _ = served
    s = zmq.Context.instance().socket(zmq.REQ)
    s.setsockopt(zmq.LINGER, 0)
    s.setsockopt(zmq.RCVTIMEO, 60000)
    s.connect(addr)
    try:
        s.send(_header(op="ping"))
        assert json.loads(s.recv()) == {"ok": True, "sessions": 0}
    finally:
        s.close()


def test_the_client_sends_buffers_and_reads_them_back(served, monkeypatch):
    from lcom.model.camera import Camera, Intrinsics

    addr, server = served
    c = Client(addr, token="s3cret")
    try:
        c.start(GRID, "the red mug", (0, 0, 0), resolution=0.5, overrides=["detector=simulated", "planner=greedy"],
                seed=2, task_id="c1")
        agent = server.sessions[c.session].agent
        assert agent.problem.grid.resolution == 0.5 and agent.task.task_id == "c1"
        from lcom.model.actions import Look
        from lcom.plugin.interfaces import Detection
        from lcom.run.agent import ScriptedPlanner

        agent.planner = ScriptedPlanner([Look()])
        got = []
        monkeypatch.setattr(agent.detector, "detect", lambda f, lang, p: got.append(f) or Detection(None, 0.5))
        assert c.act()["kind"] == "look"
        cam = Camera(Intrinsics(3.0, 3.0, 1.0, 1.0, 2, 2), np.eye(4))
        dcam = Camera(Intrinsics(5.0, 5.0, 0.5, 0.5, 1, 1), np.eye(4) * 3)
        r = c.observe(np.ones((2, 2, 3), np.uint8), np.full((1, 1), 2.0, np.float64), cam, depth_camera=dcam)
        assert r["ok"] and r["z"] is None
        f = got[0]
        assert f.rgb.tolist() == np.ones((2, 2, 3)).tolist() and f.depth.dtype == np.float32 and f.depth[0, 0] == 2.0
        assert f.camera.intrinsics == cam.intrinsics and f.depth_camera.intrinsics == dcam.intrinsics
        assert np.array_equal(f.depth_camera.T_world_cam, dcam.T_world_cam)
        b = c.call("belief")["belief"]
        assert b.dtype == np.float64 and b.shape == (6, 8) and np.array_equal(b.ravel(), agent.belief.probs)
        with pytest.raises(RequestError, match="^unknown op 'fly'"):
            c.call("fly")
    finally:
        c.close()


def test_main_passes_its_options_to_the_server_and_fails_in_one_line(monkeypatch, capsys):
    from lcom.tools.server import cli as srv

    calls = []

    def fake_serve(server, bind, allow_remote=False, stop=None):
        calls.append((server.token, server.max_bytes, server.idle_seconds, bind, allow_remote))
        if bind == "tcp://127.0.0.1:1":
            raise KeyboardInterrupt

    monkeypatch.setattr(srv, "serve", fake_serve)
    assert srv.main([]) == 0
    assert srv.main(["--bind", "tcp://10.0.0.2:7", "--token", "t", "--allow-remote", "--max-bytes", "100",
                     "--idle-seconds", "2.5"]) == 0
    assert srv.main(["--bind", "tcp://127.0.0.1:1"]) == 0  # Ctrl-C ends it quietly
    assert calls == [(None, 64 << 20, 600.0, "tcp://127.0.0.1:5555", False),
                     ("t", 100, 2.5, "tcp://10.0.0.2:7", True), (None, 64 << 20, 600.0, "tcp://127.0.0.1:1", False)]
    monkeypatch.setattr(srv, "serve", serve)
    monkeypatch.delenv("LCOM_TRACEBACK", raising=False)
    capsys.readouterr()
    with pytest.raises(SystemExit) as e:
        srv.main(["--bind", "tcp://0.0.0.0:5999"])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("error: tcp://0.0.0.0:5999 is not a loopback address") and err.count("\n") == 1


# ----------------------------------------------------------------------------- threads, limits, shutdown, --bind
def _big_map_start(n):
    return _header(op="start", language="the red mug", map={"rows": ["." * n] * n}, start=[0, 0, 0],
                   overrides=["detector=simulated", "planner=greedy"], target_cell=[n - 1, n - 1])


def test_a_large_start_does_not_hold_up_another_clients_pings_and_acts(served):
    """Client A starts a 60x60 map (its fan table takes a second or more to build); client B, mid-search on a small map,
    gets its ping / act / moved / declared answers meanwhile, each far faster than A's start."""
    import time

    from lcom.model.camera import Camera, Intrinsics

    addr, server = served
    cam = Camera(Intrinsics(2.0, 2.0, 2.0, 2.0, 4, 4), np.eye(4))
    b = Client(addr, token="s3cret", timeout_ms=20000)
    b.start(GRID, "the red mug", [0, 0, 0], overrides=["detector=simulated", "planner=greedy"], target_cell=[6, 4])
    big = _raw(addr)
    t0 = time.perf_counter()
    big.send_multipart([_big_map_start(60)])
    latencies, reply = [], None
    for _ in range(2000):  # bounded: B's round trips until A's reply is in
        if big.poll(0):
            reply = json.loads(big.recv_multipart()[0])
            break
        t = time.perf_counter()
        assert b.call("ping")["ok"]
        a = b.act()
        if a["kind"] == "move":
            b.moved([0, 0, a["direction"]])  # the robot only turned
        elif a["kind"] == "look":
            b.observe(np.zeros((4, 4, 3), np.uint8), np.ones((4, 4), np.float32), cam)
        else:
            b.declared(False)
        latencies.append(time.perf_counter() - t)
        time.sleep(0.01)  # a robot's step takes time too
    big_s = time.perf_counter() - t0
    if reply is None:
        reply = json.loads(big.recv_multipart()[0])
    assert reply["ok"], reply
    assert len(latencies) >= 3, (len(latencies), big_s)  # B was answered while A's start ran
    # the typical round trip, not the slowest: on a loaded 2-core machine one trip can stall on the CPU the
    # start's thread holds (a CI run saw one of 0.48 s beside a 1.43 s start), which says nothing of the socket
    assert sorted(latencies)[len(latencies) // 2] < big_s / 3, (sorted(latencies), big_s)
    big.close()
    b.close()


def test_a_session_takes_one_request_at_a_time(served, monkeypatch):
    """A second request of a session whose first is still on a worker is refused at once; the first completes."""
    import time

    addr, server = served
    c = Client(addr, token="s3cret")
    c.start(GRID, "the red mug", [0, 0, 0], overrides=["detector=simulated", "planner=greedy"], target_cell=[6, 4])
    agent = server.sessions[c.session].agent
    real = agent.act
    monkeypatch.setattr(agent, "act", lambda: time.sleep(0.5) or real())
    raw = _raw(addr)
    raw.send_multipart([_header(op="act", session=c.session)])
    time.sleep(0.1)
    raw.send_multipart([_header(op="belief", session=c.session)])
    first, second = (json.loads(raw.recv_multipart()[0]) for _ in range(2))
    assert first == {"ok": False, "error": f"session {c.session} is still working on its previous request; wait for "
                                           "that reply before sending the next"}
    assert second["ok"] and second["kind"] in ("move", "look", "find")
    assert not server.sessions[c.session].busy
    raw.close()
    c.close()


def test_maps_beyond_the_cell_and_memory_limits_are_refused_before_anything_is_built():
    import time

    s = SearchServer()  # the defaults: 1048576 cells, 2048 MB a session
    n = 600
    t0 = time.perf_counter()
    err = _reply(s.handle([_big_map_start(n)]))["error"]
    assert time.perf_counter() - t0 < 30  # refused from the estimate (building it takes minutes and ~16 GB)
    # 4 sectors of a 90° fan to 4 m at 0.25 m: 193 cells each, 772 entries a free cell, 56 bytes an entry to build
    from lcom.model.fan import FanParams, _offsets_and_rays, _sector_mask

    _, angles, _ = _offsets_and_rays(FanParams(), 0.25)
    per_cell = sum(int(_sector_mask(angles, t, 90.0).sum()) for t in range(4))
    mb = n * n * per_cell * 56 / 2**20
    assert err == (f"map: a 600x600 map at 0.25 m with a 4.0 m fan needs up to {mb:.0f} MB to start, over the "
                   "server's 2048 MB a session (--max-session-mb); send a smaller map, a coarser resolution or a "
                   "shorter fan.max_range")
    assert mb > 2048 and s.sessions == {} and s.starting == 0
    wide = json.dumps({"op": "start", "language": "mug", "map": {"rows": ["." * 1025] * 1024}, "start": [0, 0, 0]})
    assert _reply(s.handle([wide.encode()]))["error"] == (
        "map: 1025x1024 = 1049600 cells exceeds the server's 1048576-cell limit (--max-cells); send a smaller map "
        "or a coarser resolution")


def test_the_fan_bound_is_an_upper_bound_on_the_built_table():
    from lcom.model.fan import FanParams, FanTable
    from lcom.model.grid import GridMap
    from lcom.tools.server.session import fan_entries_bound

    grid = GridMap.from_text("\n".join(["." * 12] * 9), 0.25)
    fan = FanParams(fov_deg=90.0, min_range=0.5, max_range=1.5)
    built = FanTable(grid, fan).indices.size
    bound = fan_entries_bound(108, fan, 0.25)
    # brute force: the offsets 2-6 cells away within 45° of each heading (north is +y)
    import math

    sector = {h: sum(1 for dx in range(-6, 7) for dy in range(-6, 7)
                     if 2 - 1e-9 <= math.hypot(dx, dy) <= 6 + 1e-9
                     and abs((math.degrees(math.atan2(dy, dx)) - yaw + 180) % 360 - 180) <= 45 + 1e-9)
              for h, yaw in enumerate((90, 0, -90, 180))}
    assert bound == 108 * sum(sector.values()) and built <= bound
    # a cell whose fan lies inside the map sees its whole sector: the bound is tight there
    assert FanTable(GridMap.from_text("\n".join(["." * 13] * 13), 0.25), fan).cells((6, 6, 1)).size == sector[1]
    walled = GridMap.from_text("\n".join(["#" * 12] + ["#" + "." * 10 + "#"] * 7 + ["#" * 12]), 0.25)
    assert FanTable(walled, fan).indices.size <= fan_entries_bound(70, fan, 0.25)


def test_client_mistakes_are_refused_without_an_error_log_line(caplog):
    """A client's bad fields and a 200k-deep header: each refusal names the field and value, none is logged."""
    import logging

    s = SearchServer()
    base = {"op": "start", "language": "mug", "map": {"rows": ["........"] * 8}, "start": [0, 0, 0],
            "overrides": ["detector=simulated", "planner=greedy"]}
    cases = [
        ({**base, "target_cell": [50, 50]}, "target_cell = [50, 50]: outside the 8x8 map"),
        ({**base, "map": {"rows": ["........"] * 8, "resolution": "0.25"}}, 'map.resolution = "0.25": expected float'),
        ({**base, "seed": "abc"}, 'seed = "abc": expected int, got str'),
        ({**base, "start": [True, 1, 0]}, "start[0] = true: expected int, got bool"),
    ]
    with caplog.at_level(logging.WARNING, logger="lcom.tools.server"):
        for header, says in cases:
            assert _reply(s.handle([json.dumps(header).encode()]))["error"].startswith(says), says
        deep = b'{"op": "start", "language": ' + b"[" * 200_000 + b"]" * 200_000 + b"}"
        assert _reply(s.handle([deep]))["error"].startswith("the header nests arrays/objects deeper than")
    assert not caplog.records, [r.getMessage() for r in caplog.records]
    assert s.sessions == {} and s.starting == 0


def _server_process(*args):
    import subprocess
    import sys

    return subprocess.Popen([sys.executable, "-m", "lcom.server", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, env={**__import__("os").environ, "PYTHONUNBUFFERED": "1"})


def _wait_for(proc, needle, timeout=60.0):
    """Lines the server printed until one holds ``needle`` (bounded by ``timeout``)."""
    import selectors
    import time

    lines, end = [], time.monotonic() + timeout
    sel = selectors.DefaultSelector()
    sel.register(proc.stdout, selectors.EVENT_READ)
    while time.monotonic() < end:
        if sel.select(timeout=0.2):
            line = proc.stdout.readline()
            if not line:
                break
            lines.append(line)
            if needle in line:
                return lines
    raise AssertionError(f"no {needle!r} in {lines}")


def test_a_bad_bind_address_and_a_port_in_use_are_one_line_and_exit_2():
    import subprocess
    import sys

    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        for bind, says in [
            ("tcp://127.0.0.1:notaport", "error: --bind 'tcp://127.0.0.1:notaport': the port 'notaport' is not a "
                                         "number 1-65535 (or * for any); use tcp://HOST:PORT"),
            ("tcp://127.0.0.1:70000", "error: --bind 'tcp://127.0.0.1:70000': the port '70000' is not a number"),
            ("localhost:5555", "error: --bind 'localhost:5555' is not a ZeroMQ address; use tcp://HOST:PORT"),
            (f"tcp://127.0.0.1:{port}", f"error: cannot listen on tcp://127.0.0.1:{port}: the address is already in "
                                        "use (another server on that port?); stop that process or choose a free port"),
            ("ipc:///proc/nonexistent/lcom.sock", "error: cannot listen on ipc:///proc/nonexistent/lcom.sock: No such "
                                                  "file or directory"),
        ]:
            r = subprocess.run([sys.executable, "-m", "lcom.server", "--bind", bind], capture_output=True, text=True,
                               timeout=60)
            assert r.returncode == 2 and r.stderr.startswith(says) and r.stderr.count("\n") == 1, (bind, r.stderr)
            assert "Traceback" not in r.stderr + r.stdout


@pytest.mark.parametrize("sig", ["SIGTERM", pytest.param("SIGINT", marks=pytest.mark.slow)])
def test_a_signal_finishes_the_request_in_flight_refuses_new_ones_logs_and_exits_0(sig):
    import signal
    import time

    addr = f"tcp://127.0.0.1:{_port()}"
    proc = _server_process("--bind", addr, "--token", "s3cret", "--grace-seconds", "60")
    try:
        _wait_for(proc, "lcom search server on")
        c = Client(addr, token="s3cret", timeout_ms=60000)
        assert c.call("ping")["sessions"] == 0
        slow = _raw(addr)
        slow.send_multipart([_big_map_start(40)])  # seconds: it imports the agent's modules and builds a fan table
        time.sleep(0.3)
        proc.send_signal(getattr(signal, sig))
        _wait_for(proc, f"stopping ({sig}): 1 requests in flight")
        with pytest.raises(RequestError, match=rf"^the server is shutting down \({sig}\) and takes no new requests$"):
            c.call("ping")
        reply = json.loads(slow.recv_multipart()[0])
        assert reply["ok"] and len(reply["session"]) == 32  # finished, not dropped
        rest = _wait_for(proc, f"stopped ({sig}): 0 unfinished requests refused, 1 sessions ended")
        assert proc.wait(timeout=30) == 0
        assert not any("Traceback" in ln or " ERROR " in ln for ln in rest)
        slow.close()
        c.close()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)


def test_past_the_grace_period_requests_in_flight_are_refused_and_the_server_exits_0():
    import signal
    import time

    addr = f"tcp://127.0.0.1:{_port()}"
    proc = _server_process("--bind", addr, "--grace-seconds", "0")
    try:
        _wait_for(proc, "lcom search server on")
        slow = _raw(addr)
        slow.send_multipart([_big_map_start(60)])
        time.sleep(0.3)
        proc.send_signal(signal.SIGTERM)
        reply = json.loads(slow.recv_multipart()[0])
        assert reply == {"ok": False, "error": "the server stopped (SIGTERM) before this request finished; send it "
                                               "again to a running server"}
        _wait_for(proc, "stopped (SIGTERM): 1 unfinished requests refused, 0 sessions ended")
        assert proc.wait(timeout=30) == 0
        slow.close()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)


def test_without_msgspec_the_command_names_the_extra_to_install():
    import subprocess
    import sys

    code = ("import sys, runpy; sys.modules['msgspec'] = None; sys.argv = ['lcom.server']; "
            "runpy.run_module('lcom.server', run_name='__main__')")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert r.stderr == ("error: python -m lcom.server needs the 'robot' extra (msgspec is not installed); install it "
                        'with: pip install -e ".[robot]"\n')


# ----------------------------------------------------------------------------- several targets
TWO = {"language": ["the red mug", "the blue book"], "map": {"rows": ROOM, "resolution": 0.5}, "start": [1, 1, 0],
       "overrides": ["detector=simulated", "planner=greedy"], "seed": 3, "target_cells": [[6, 2], [2, 3]]}


def test_start_takes_a_list_of_expressions_and_each_reply_carries_the_agents_per_target_results(monkeypatch):
    """start with two expressions → a Look's per-target z and c → a Find declared for its target → beliefs → end."""
    from lcom.model.actions import Find, Look
    from lcom.plugin.interfaces import Detection
    from lcom.run.agent import ScriptedPlanner

    s = SearchServer()
    r = _reply(s.handle(_req("start", token=None, **TWO)))
    assert r["ok"] and r["targets"] == ["the red mug", "the blue book"]
    sid = r["session"]
    agent = s.sessions[sid].agent
    assert agent.n_targets == 2 and agent.expressions == ["the red mug", "the blue book"]
    assert agent.target_cells == [(6, 2), (2, 3)] and agent.task.language == "the red mug and the blue book"
    agent.planner = ScriptedPlanner([Look(), Find(2, 3), Find(6, 2)])
    asked = []
    assert agent.problem.fan.contains(agent.pose, (2, 3)) and not agent.problem.fan.contains(agent.pose, (6, 2))

    def detect(frame, language, problem):  # the simulated sensor gets each target's own truth
        asked.append((language, frame.target_cell))
        return Detection(None, 0.3) if language == "the red mug" else Detection((2, 3), 1.6)

    monkeypatch.setattr(agent.detector, "detect", detect)
    ask = lambda op, *b, **kw: _reply(s.handle(_req(op, *b, token=None, session=sid, **kw)))  # noqa: E731
    assert ask("act") == {"ok": True, "action": "Look", "kind": "look"}
    cam = {"K": [[1, 0, 1], [0, 1, 1], [0, 0, 1]], "T_world_cam": np.eye(4).tolist()}
    rec = ask("observe", ("rgb", np.zeros((2, 2, 3), np.uint8)), ("depth", np.ones((2, 2), np.float32)), **cam)
    assert asked == [("the red mug", (6, 2)), ("the blue book", (2, 3))]
    assert rec["targets"] == [0, 1] and rec["z"] == [None, [2, 3]] and rec["c"] == [0.3, 1.6]
    assert rec["repeat"] == [False, False] and len(rec["sigma"]) == len(rec["tpr"]) == len(rec["tnr"]) == 2
    assert ask("act") == {"ok": True, "action": "Find(2,3)", "kind": "find", "cell": [2, 3], "target": 1,
                          "expression": "the blue book"}  # the book was seen at (2, 3): the Find is the book's
    assert ask("declared", success=True) == {"ok": True, "done": False, "target": 1, "found": [False, True]}
    full = s.handle(_req("belief", token=None, session=sid))
    head = _reply(full)
    assert head["buffers"] == [{"name": "belief", "dtype": "float64", "shape": [4, 8]},
                               {"name": "beliefs", "dtype": "float64", "shape": [2, 4, 8]}]
    assert head["found"] == [False, True] and len(full) == 3
    each = np.frombuffer(full[2], np.float64).reshape(2, 4, 8)
    for i in range(2):
        assert np.array_equal(each[i].ravel(), agent.beliefs.beliefs[i].probs)
    assert each[0][3, 2] == 0.0 and each[1][3, 2] == each[1].max()  # the found book's cell (2, 3) holds no mug
    assert np.array_equal(np.frombuffer(full[1], np.float64), agent.belief.probs)  # the unfound targets' mean
    assert np.array_equal(agent.belief.probs, agent.beliefs.beliefs[0].probs)  # only the mug is left
    assert ask("act")["target"] == 0
    assert ask("declared", success=True) == {"ok": True, "done": True, "target": 0, "found": [True, True]}
    assert ask("end") == {"ok": True, "done": True, "found": [True, True]} and s.sessions == {}


def test_a_one_expression_list_is_the_one_target_search_a_string_starts():
    s = SearchServer()
    base = {**TWO, "language": "the red mug", "target_cells": None, "target_cell": [6, 2]}
    one = _reply(s.handle(_req("start", token=None, **base)))
    listed = _reply(s.handle(_req("start", token=None, **{**base, "language": ["the red mug"]})))
    cells = _reply(s.handle(_req("start", token=None, **{**base, "language": ["the red mug"], "target_cell": None,
                                                          "target_cells": [[6, 2]]})))
    assert set(one) == set(listed) == set(cells) == {"ok", "session", "detector", "planner", "noise"}
    for r in (one, listed, cells):
        a = s.sessions[r["session"]].agent
        assert a.n_targets == 1 and a.beliefs is None and a.task.language == "the red mug"
        assert a.task.target_cell == (6, 2) and a.task.targets == ()


def test_bad_lists_of_expressions_are_refused_in_one_line():
    s = SearchServer()
    lang = '; the expression to find, e.g. "the red mug", or a list of 1-4 distinct expressions, one per target'
    for change, says in [
        ({"language": []}, "language = []: expected array of length >= 1" + lang),
        ({"language": ["a mug", "a book", "a cup", "a bowl", "a vase"]},
         'language = ["a mug", "a book", "a cup", "a bowl", "a vase"]: expected array of length <= 4' + lang),
        ({"language": ["the mug", 3]}, "language[1] = 3: expected str, got int" + lang),
        ({"language": ["the mug", None]}, "language[1] = null: expected str, got null" + lang),
        ({"language": ["the mug", ""]}, 'language[1] = "": expected str of length >= 1' + lang),
        ({"language": {"a": "mug"}}, 'language = {"a": "mug"}: expected str or array of str, got object' + lang),
        # (a refusal's whitespace is collapsed to one line: the two spaces sent read as one)
        ({"language": ["the mug", "  "]}, 'language[1] = " ": expected the expression to find, e.g. "the red mug"'),
        ({"language": ["the mug", "the book", "The  Mug."]},
         'language[2] = "The Mug." repeats language[0]: each target needs its own expression; send each object once'),
        ({"target_cells": [[6, 2]]}, "target_cells = [[6, 2]]: 1 cell for 2 expressions; send one [x, y] per "
                                     "expression, in their order"),
        ({"target_cells": [[6, 2], [9, 1]]}, "target_cells[1] = [9, 1]: outside the 8x4 map"),
        ({"target_cells": [[6, 2], [6, 2]]}, "task robot: two targets share a cell"),
        ({"target_cells": [[6, 2], [1]]}, "target_cells[1] = [1]: expected array of length 2, got 1; one cell [x, y] "
                                          "per target, in the order of language's expressions"),
        ({"target_cells": []}, "target_cells = []: expected array of length >= 1"),
        ({"target_cells": None, "target_cell": [6, 2]},
         "target_cell = [6, 2] is one target's cell, but language lists 2; send target_cells, one [x, y] per "
         "expression"),
        ({"target_cell": [6, 2]}, "start has target_cell and target_cells; send one of the two"),
        ({"language": "the red mug"}, "target_cells goes with a list of expressions in language; for one expression "
                                      "send target_cell"),
        ({"overrides": ["detector=simulated", "planner=greedy", "targets=3"]},
         "2 expressions but targets=3; send 3 expressions or drop targets="),
    ]:
        r = _reply(s.handle(_req("start", token=None, **{**TWO, **change})))
        assert not r["ok"] and "\n" not in r["error"] and r["error"].startswith(says), (change, r["error"])
    assert s.sessions == {} and s.starting == 0
    four = _reply(s.handle(_req("start", token=None, **{**TWO, "language": ["a mug", "a book", "a cup", "a bowl"],
                                                         "target_cells": None})))
    assert four["ok"] and four["targets"] == ["a mug", "a book", "a cup", "a bowl"]


def test_reply_values_that_json_cannot_hold_become_null_in_lists_too():
    from lcom.tools.server.protocol import finite

    assert finite(float("nan")) is None and finite(float("-inf")) is None and finite(0.5) == 0.5
    assert finite([0.25, float("nan"), None, [1, 2]]) == [0.25, None, None, [1, 2]]
    assert finite("x") == "x" and finite(True) is True


def test_a_two_target_search_through_the_socket(served):
    addr, server = served
    c = Client(addr, token="s3cret")
    r = c.start(GRID, ["the red mug", "the blue book"], [0, 0, 0], overrides=["detector=simulated", "planner=greedy"],
                seed=1, target_cells=[[6, 4], [1, 5]])
    assert r["targets"] == ["the red mug", "the blue book"]
    b = c.call("belief")
    assert b["beliefs"].shape == (2, 6, 8) and np.allclose(b["beliefs"].sum(axis=(1, 2)), 1.0)
    assert np.allclose(b["belief"], b["beliefs"].mean(axis=0)) and b["found"] == [False, False]
    c.end()
    c.close()
