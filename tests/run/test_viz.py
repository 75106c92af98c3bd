"""viz=rerun: what the live view logs at each step (a recording fake of the Rerun API), and a real .rrd file."""

import subprocess
import sys

import numpy as np
import pytest

from lcom.run.viz import RerunView, heat


class FakeRerun:
    """The few rerun calls RerunView makes, recorded as (entity, kind, payload, time)."""

    def __init__(self):
        self.logged, self.time = [], None
        fake = self

        class Stream:
            def __init__(self, name):
                pass

            def save(self, path):
                fake.saved = path

            def spawn(self):
                fake.spawned = True

            def set_time(self, timeline, sequence):
                fake.time = sequence

            def log(self, entity, item, static=False):
                fake.logged.append((entity, item[0], item[1], None if static else fake.time))

            def flush(self):
                pass

            def disconnect(self):
                fake.closed = True

        self.RecordingStream = Stream
        for kind in ("Image", "DepthImage", "SegmentationImage", "TextLog"):
            setattr(self, kind, lambda *a, _k=kind, **kw: (_k, a[0] if a else kw))
        self.Points2D = lambda pts, **kw: ("Points2D", [list(p) for p in pts])
        self.Arrows2D = lambda origins, vectors, **kw: ("Arrows2D", (origins, vectors))


def test_the_view_logs_the_map_belief_robot_fan_and_images_by_hand():
    from lcom.model.fan import FanParams, FanTable
    from lcom.model.grid import GridMap, Pose
    from lcom.model.noise import NoiseParams
    from lcom.model.problem import SearchProblem
    from lcom.plugin.interfaces import Detection, Frame, Task

    cells = np.zeros((4, 5), np.int8)
    cells[0, 4] = 2  # a wall at (4, 0)
    grid = GridMap(cells, 0.25)
    problem = SearchProblem(grid, FanTable(grid, FanParams(max_range=0.6)), NoiseParams(0.5, 0.6, 0.9))
    rr = FakeRerun()
    view = RerunView("x.rrd", rr=rr)
    task = Task("t", grid, Pose(1, 1, 0), (3, 2), "the mug")
    belief = np.full(20, 0.05)
    view.episode(task, problem, 0, belief)
    occ = next(p for e, k, p, _ in rr.logged if e == "map/occupancy")
    assert occ.shape == (4, 5, 3) and tuple(occ[3, 4]) == (40, 40, 40)  # (4, 0) is the bottom row: north up
    assert next(p for e, k, p, _ in rr.logged if e == "map/target") == [[3.5, 1.5]]  # row 4 − 1 − 2 = 1
    rgb = np.zeros((6, 8, 3), np.uint8)
    view.frame(0, Frame(pose=Pose(1, 1, 0), rgb=rgb, depth=np.ones((6, 8), np.float32)))
    b = belief.copy()
    b[2 * 5 + 3] = 0.5  # mass on (3, 2)
    det = Detection((3, 2), 0.7, mask=np.ones((6, 8), bool))
    view.step({"t": 0, "pose": [1, 1, 0], "action": "Look", "z": [3, 2], "c": 0.7, "sigma": 0.5, "tpr": 0.6,
               "tnr": 0.9}, b, det)
    by = {e: (k, p, t) for e, k, p, t in rr.logged}
    assert by["camera/rgb"][2] == 0 and by["camera/depth"][0] == "DepthImage"
    img = by["map/belief"][1]
    assert img.shape == (4, 5, 3) and tuple(img[1, 3]) == (255, 255, 255)  # the maximum is white, at row 1
    assert by["map/belief"][2] == 1  # logged after step 0: time 1
    origins, vectors = by["map/robot"][1]
    assert origins == [[1.5, 2.5]] and vectors == [[0, -0.8]]  # north is up the image
    fan = problem.view(Pose(1, 1, 0))
    assert len(by["map/fan"][1]) == len(fan) > 0
    assert by["map/detection"][1] == [[3.5, 1.5]] and by["camera/mask"][0] == "SegmentationImage"
    assert "c=0.700" in by["log"][1]
    view.close()
    assert rr.closed


def test_heat_is_scaled_to_its_maximum():
    h = heat(np.array([[0.0, 0.5], [1.0, 0.25]]))
    assert tuple(h[1, 0]) == (255, 255, 255) and tuple(h[0, 0]) == (0, 0, 0) and h.dtype == np.uint8
    assert tuple(heat(np.zeros((1, 1)))[0, 0]) == (0, 0, 0)


def test_python_m_lcom_viz_rerun_writes_an_rrd_per_episode(tmp_path):
    pytest.importorskip("rerun")
    r = subprocess.run([sys.executable, "-m", "lcom", "env=grid", "detector=simulated", "planner=greedy", "tasks=2",
                        "viz=rerun", "quiet=true", f"hydra.run.dir={tmp_path}"], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    files = sorted((tmp_path / "viz").glob("*.rrd"))
    assert len(files) == 2 and all(f.stat().st_size > 1000 for f in files)
    assert all(f.read_bytes()[:4] == b"RRF2" for f in files)  # Rerun's file magic


def test_an_unknown_viewer_is_a_one_line_error(tmp_path):
    r = subprocess.run([sys.executable, "-m", "lcom", "env=grid", "detector=simulated", "planner=greedy", "tasks=1",
                        "viz=matplotlib", f"hydra.run.dir={tmp_path}"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 2 and r.stderr.strip() == "error: viz='matplotlib' is not a viewer; use viz=rerun (or viz=null for none)"


# ----------------------------------------------------------------------------- by hand
class Recording:
    """A fake of the rerun module that keeps every call: (entity, kind, args, kwargs, static, time)."""

    def __init__(self, flush_error=None):
        self.calls, self.time, self.names, self.saved, self.spawned, self.events = [], None, [], None, False, []
        fake = self

        class Stream:
            def __init__(self, name):
                fake.names.append(name)

            def save(self, path):
                fake.saved = path

            def spawn(self):
                fake.spawned = True

            def set_time(self, timeline, sequence):
                assert timeline == "step"
                fake.time = sequence

            def log(self, entity, item, static=False):
                fake.calls.append((entity, *item, static, None if static else fake.time))

            def flush(self):
                fake.events.append("flush")
                if flush_error is not None:
                    raise flush_error

            def disconnect(self):
                fake.events.append("disconnect")

        self.RecordingStream = Stream
        for kind in ("Image", "DepthImage", "SegmentationImage", "TextLog", "Points2D", "Arrows2D"):
            setattr(self, kind, lambda *a, _k=kind, **kw: (_k, a, kw))

    def logged(self, entity):
        return [c for c in self.calls if c[0] == entity]


def _problem(max_range=0.6, min_range=0.5):
    from lcom.model.fan import FanParams, FanTable
    from lcom.model.grid import GridMap
    from lcom.model.noise import NoiseParams
    from lcom.model.problem import SearchProblem

    cells = np.zeros((3, 4), np.int8)  # 4 wide, 3 high
    cells[0, 0] = 1  # furniture at (0, 0)
    cells[2, 3] = 2  # a wall at (3, 2): the top-right corner
    grid = GridMap(cells, 0.25)
    return SearchProblem(grid, FanTable(grid, FanParams(min_range=min_range, max_range=max_range)), NoiseParams(0.5, 0.6, 0.9))


def test_heat_maps_thirds_of_the_maximum_to_red_then_yellow_then_white():
    h = heat(np.array([[0.0, 1.0, 2.0, 3.0]]))
    assert [tuple(p) for p in h[0]] == [(0, 0, 0), (255, 0, 0), (255, 255, 0), (255, 255, 255)]
    # halves of each ramp round to 128 (127.5, half to even); the scale is the maximum, even below 1
    h = heat(np.array([[0.125, 0.25, 0.5]]))
    assert [tuple(p) for p in h[0]] == [(191, 0, 0), (255, 128, 0), (255, 255, 255)]
    # negatives are black; an image with nothing positive is black, not scaled by its (negative) maximum
    assert [tuple(p) for p in heat(np.array([[-1.0, 2.0]]))[0]] == [(0, 0, 0), (255, 255, 255)]
    assert [tuple(p) for p in heat(np.array([[-1.0, -2.0]]))[0]] == [(0, 0, 0), (0, 0, 0)]
    assert heat(np.zeros((2, 3))).shape == (2, 3, 3) and not heat(np.zeros((2, 3))).any()


def test_the_view_saves_to_a_new_folder_or_spawns_and_needs_one_of_them(tmp_path, monkeypatch):
    import sys

    rr = Recording()
    RerunView(tmp_path / "a" / "b" / "x.rrd", name="lcom t r0", rr=rr)
    assert rr.saved == str(tmp_path / "a" / "b" / "x.rrd") and (tmp_path / "a" / "b").is_dir()
    assert rr.names == ["lcom t r0"] and not rr.spawned
    rr = Recording()
    RerunView(None, spawn=True, rr=rr)
    assert rr.spawned and rr.saved is None and rr.names == ["lcom"]
    with pytest.raises(ValueError, match="needs a path to save to, or spawn=True"):
        RerunView(None, rr=Recording())
    monkeypatch.setitem(sys.modules, "rerun", None)  # not installed
    with pytest.raises(ImportError, match=r"pip install 'lcom\[viz\]'"):
        RerunView(tmp_path / "y.rrd")


def test_episode_logs_the_map_and_the_start_static_and_the_belief_at_step_0(tmp_path):
    from lcom.model.grid import Pose
    from lcom.plugin.interfaces import Task

    problem = _problem()
    rr = Recording()
    view = RerunView(tmp_path / "x.rrd", rr=rr)
    view.episode(Task("t1", problem.grid, Pose(1, 1, 0), None, "the mug"), problem, 5, np.arange(12.0))
    (occ,) = rr.logged("map/occupancy")
    img = occ[2][0]
    assert occ[1] == "Image" and occ[4] is True  # static
    # north up: row 0 of the image is y = 2; the wall (3, 2) top right, the furniture (0, 0) bottom left
    assert tuple(img[0, 3]) == (40, 40, 40) and tuple(img[2, 0]) == (150, 110, 70)
    assert tuple(img[1, 1]) == (235, 235, 235) and tuple(img[0, 0]) == (235, 235, 235)
    assert rr.logged("map/target") == []  # no target known (a robot)
    (text,) = rr.logged("log")
    assert text[2] == ("t1: find 'the mug' (seed 5)",) and text[4] is True
    (b,) = rr.logged("map/belief")
    assert b[5] == 0 and b[4] is False
    # the belief's flat index y * W + x: 11 is (3, 2), the maximum → white at the image's top right
    assert tuple(b[2][0][0, 3]) == (255, 255, 255) and tuple(b[2][0][2, 0]) == (0, 0, 0)


def test_frame_logs_only_the_images_it_has():
    from lcom.model.grid import Pose
    from lcom.plugin.interfaces import Frame

    rr = Recording()
    view = RerunView("x.rrd", rr=rr)
    view.frame(4, Frame(pose=Pose(0, 0, 0)))
    assert rr.calls == [] and rr.time == 4
    view.frame(5, Frame(pose=Pose(0, 0, 0), depth=np.ones((2, 2), np.float64)))
    (d,) = rr.calls
    assert d[:2] == ("camera/depth", "DepthImage") and d[2][0].dtype == np.float32 and d[3] == {"meter": 1.0}
    assert d[5] == 5


@pytest.mark.parametrize("theta, arrow", [(0, [0, -0.8]), (1, [0.8, 0]), (2, [0, 0.8]), (3, [-0.8, 0])])
def test_step_draws_the_robots_heading_and_its_fan(theta, arrow):
    from lcom.model.grid import Pose
    from lcom.plugin.interfaces import Task

    problem = _problem(max_range=1.0, min_range=0.0)
    rr = Recording()
    view = RerunView("x.rrd", rr=rr)
    view.episode(Task("t", problem.grid, Pose(1, 1, theta), (2, 1), "mug"), problem, 0, np.full(12, 1 / 12))
    (target,) = rr.logged("map/target")
    assert target[2] == ([[2.5, 1.5]],) and target[4] is True  # (2, 1): row 3 − 1 − 1; static
    view.step({"t": 3, "pose": [1, 1, theta], "action": "Move(N)"}, np.full(12, 1 / 12))
    (robot,) = rr.logged("map/robot")
    assert robot[3]["origins"] == [[1.5, 1.5]] and robot[3]["vectors"] == [arrow] and robot[5] == 4
    (fan,) = rr.logged("map/fan")
    want = sorted([x + 0.5, 2 - y + 0.5] for x, y in map(problem.grid.unflat, problem.view(Pose(1, 1, theta))))
    assert sorted(fan[2][0]) == want and want
    assert rr.logged("map/detection") == [] and rr.logged("camera/mask") == []  # a Move sees nothing
    assert rr.logged("log")[-1][2] == ("t=3 Move(N)",)


def test_a_look_logs_its_detection_its_mask_one_step_early_and_its_noise():
    from lcom.model.grid import Pose
    from lcom.plugin.interfaces import Detection, Task

    problem = _problem()
    rr = Recording()
    view = RerunView("x.rrd", rr=rr)
    view.episode(Task("t", problem.grid, Pose(1, 1, 0), (2, 1), "mug"), problem, 0, np.full(12, 1 / 12))
    rec = {"t": 2, "pose": [1, 1, 0], "action": "Look", "z": None, "c": 0.25, "sigma": 1.0, "tpr": 0.5, "tnr": 0.9}
    view.step(rec, np.full(12, 1 / 12), Detection(None, 0.25))  # no mask: nothing for camera/mask
    assert rr.logged("map/detection")[-1][2] == ([],) and rr.logged("camera/mask") == []
    assert rr.logged("log")[-1][2] == ("t=2 Look  z=None c=0.250 σ=1.0 tpr=0.5 tnr=0.9",)
    mask = np.zeros((2, 2), bool)
    mask[1, 0] = True
    view.step({**rec, "t": 3, "z": [2, 0], "c": 0.5}, np.full(12, 1 / 12), Detection((2, 0), 0.5, mask=mask))
    (m,) = rr.logged("camera/mask")
    assert m[5] == 3 and m[2][0].dtype == np.uint8 and m[2][0].tolist() == [[0, 0], [1, 0]]  # with the Look's frame
    det = rr.logged("map/detection")[-1]
    assert det[2] == ([[2.5, 2.5]],) and det[5] == 4  # (2, 0) is the bottom row
    assert rr.logged("log")[-1][5] == 4  # back on the step's own time after the mask
    view.step({**rec, "t": 4, "z": [2, 0]}, np.full(12, 1 / 12))  # a replay without the detection object
    assert len(rr.logged("camera/mask")) == 1 and rr.logged("map/detection")[-1][5] == 5
    view.step({"pose": [1, 1, 0], "action": "Find(2,1)"}, np.full(12, 1 / 12))  # no t: step 0
    assert rr.logged("log")[-1][2] == ("t=0 Find(2,1)",) and rr.logged("log")[-1][5] == 1


def test_close_disconnects_even_when_the_flush_fails():
    rr = Recording()
    RerunView("x.rrd", rr=rr).close()
    assert rr.events == ["flush", "disconnect"]
    rr = Recording(flush_error=OSError("disk full"))
    with pytest.raises(OSError, match="disk full"):
        RerunView("x.rrd", rr=rr).close()
    assert rr.events == ["flush", "disconnect"]
