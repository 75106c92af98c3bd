"""viz=rerun: what the live view logs at each step (a recording fake of the Rerun API), and a real .rrd file."""

import subprocess
import sys

import numpy as np
import pytest

from lcom.viz import RerunView, heat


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
    from lcom.fan import FanParams, FanTable
    from lcom.grid import GridMap, Pose
    from lcom.interfaces import Detection, Frame, Task
    from lcom.noise import NoiseParams
    from lcom.problem import SearchProblem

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
