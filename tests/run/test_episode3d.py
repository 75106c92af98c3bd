"""The search in 3D end to end (docs/design.md §11): the grid's 3D suite, the simulated sensor over voxels,
the greedy planner's tilts, the run's records and its refusals."""

import json
import subprocess
import sys

import numpy as np
import pytest

from lcom.model.frustum import FrustumParams, FrustumTable, Pose3
from lcom.model.grid import FURNITURE, WALL, GridMap, Pose
from lcom.model.noise import Calibration, NoiseModel, NoiseParams
from lcom.model.problem3d import SearchProblem3D
from lcom.model.voxels import VoxelMap
from lcom.plugin.interfaces import Frame, Task
from lcom.run.app import run
from lcom.run.config import compose
from lcom.run.episode3d import run_episode3d
from lcom.run.factory import ConfigError
from lcom_plugins.detectors.simulated import PerfectDetector, SimulatedDetector
from lcom_plugins.environments.grid import GridEnvironment
from lcom_plugins.planners.greedy import GreedyPlanner

CAL = Calibration.from_config({"static": {"sigma": 0.827, "tpr": 0.6, "tnr": 0.918}, "threshold": 1.0,
                               "high": {"sigma": 0.6, "tpr": 0.7}, "low": {"sigma": 1.0, "tpr": 0.5}})


def sensor(**kw):
    det = SimulatedDetector(**kw)
    det.set_calibration(CAL)
    return det


def problem_of(task, noise=CAL.static):
    return SearchProblem3D(task.info["frustum"], noise)


def test_a_seeded_3d_grid_episode_is_reproducible():
    env = GridEnvironment(dims=3, n_tasks=2)
    task = env.tasks(2, 4)[1]
    assert env.tasks(2, 4)[1].info["target_voxel"] == task.info["target_voxel"]
    noise = NoiseModel(CAL, "dynamic_both")
    runs = [run_episode3d(task, env, sensor(), GreedyPlanner(), noise, problem_of(task), seed=s, trace=True)
            for s in (5, 5, 6)]
    assert runs[0].to_dict() | {"seconds": 0} == runs[1].to_dict() | {"seconds": 0}
    assert runs[0].trace != runs[2].trace
    step = runs[0].trace[0]
    assert len(step["pose"]) == 5 and {"pitch", "height", "action", "reward", "entropy"} <= set(step)


CORNERS = ((1, 1), (8, 1), (1, 8), (8, 8))
#: the 2D search's fixed camera: 1.1 m high, tilted 20° down (env=household renders with it)
FIXED = FrustumParams(pitches_deg=(-20.0,), heights=(1.1,))


def shelf_room():
    """A 10×10 room (2 m inside) with a shelf in each corner whose one board is at 1.5 m: an object on one
    (voxel (x, y, 7), 1.875 m) is 0.775 m above the fixed camera, which sees 10° above level at most, so
    only beyond 4.4 m, out of its range; which shelf holds it only a look up tells (elimination leaves
    four alike)."""
    c = np.zeros((10, 10), np.int8)
    c[0, :] = c[-1, :] = c[:, 0] = c[:, -1] = WALL
    for x, y in CORNERS:
        c[y, x] = FURNITURE
    grid = GridMap(c)
    return grid, VoxelMap.from_grid(grid, 0.75, shelves={cell: [1.5] for cell in CORNERS})


def test_greedy_3d_finds_a_target_on_a_high_shelf_that_a_level_camera_cannot_see():
    grid, vmap = shelf_room()
    voxel = (1, 1, 7)
    assert vmap.center(*voxel)[2] > 1.4 and vmap.holdable[7, 1, 1]
    fixed = FrustumTable(vmap, FIXED)
    assert all(fixed.view_counts()[vmap.flat(x, y, 7)] == 0 for x, y in CORNERS)
    table = FrustumTable(vmap, FrustumParams())
    assert table.view_counts()[vmap.flat(*voxel)] > 0
    task = Task("shelf", grid, Pose(4, 4, 2), voxel[:2], "red mug", scene=vmap,
                info={"target_voxel": voxel, "frustum": table})
    env = GridEnvironment(dims=3)
    found = []
    for seed in range(3):
        res = run_episode3d(task, env, sensor(p_high=1.0), GreedyPlanner(), NoiseModel(CAL, "dynamic_both"),
                            SearchProblem3D(table, CAL.static), seed=seed)
        found.append(res.success)
        # it tilted up and saw the object there before it declared it
        up = [s["pitch"] > 0 for s in res.trace if s["action"] == "Look" and s["z"] == list(voxel)]
        assert any(up) and any(s["action"] == "Tilt(up)" for s in res.trace)
        assert res.trace[-1]["action"] == "Find(1,1,7)"
    assert all(found)
    perfect = run_episode3d(task, env, PerfectDetector(), GreedyPlanner(),
                            NoiseModel(Calibration(NoiseParams(0.05, 1.0, 1.0), 0.0), "static"),
                            SearchProblem3D(table, NoiseParams(0.05, 1.0, 1.0)), seed=0)
    assert perfect.success and perfect.finds == 1
    assert perfect.reward == pytest.approx(-perfect.moves - perfect.extra["tilts"] - 2 * perfect.extra["height_changes"]
                                           - perfect.looks + 1000)


@pytest.mark.parametrize("in_view", [True, False])
def test_the_simulated_3d_sensor_draws_z_by_the_voxel_lcom(in_view):
    _, vmap = shelf_room()
    problem = SearchProblem3D(FrustumTable(vmap, FrustumParams()), CAL.static)
    t = problem.table
    pose = max((t.pose_of(i) for i in range(t.n_poses)), key=lambda p: t.size(p) * (t.contains(p, (1, 1, 7))
                                                                                    == in_view))
    target = (1, 1, 7)
    assert t.contains(pose, target) == in_view and t.size(pose) >= 5
    det = sensor(p_high=1.0, high_range=[1.5, 1.5])  # every look the high bin's noise
    det.reset(None, 0)
    noise = NoiseModel(CAL, "dynamic_both")(1.5)
    n = 20000
    frame = Frame(pose=pose, target_cell=target[:2], target_voxel=target)
    counts: dict = {}
    for _ in range(n):
        z = det.detect(frame, "red mug", problem).cell
        counts[z] = counts.get(z, 0) + 1
    flat = vmap.flat(*target)
    outcomes = [None] + [vmap.unflat(int(i)) for i in t.voxels(pose)]
    probs = np.array([problem.lcom.likelihood(pose, z, noise)[flat] for z in outcomes])
    assert probs.sum() == pytest.approx(1.0)
    freq = np.array([counts.get(z, 0) for z in outcomes]) / n
    assert set(counts) <= set(outcomes)
    assert np.abs(freq - probs).max() < 4 * np.sqrt(probs.max() * (1 - probs.max()) / n) + 1e-3


def test_the_3d_suite_places_targets_on_floors_surfaces_and_high_shelves_reproducibly():
    env = GridEnvironment(dims=3, n_tasks=24)
    tasks = env.tasks(24, 0)
    assert [t.info["target_voxel"] for t in tasks] == [t.info["target_voxel"] for t in env.tasks(24, 0)]
    heights = []
    for t in tasks:
        vmap, voxel = t.scene, t.info["target_voxel"]
        x, y, k = voxel
        assert vmap.holdable[k, y, x] and t.target_cell == (x, y)
        assert t.info["frustum"].view_counts()[vmap.flat(*voxel)] > 0
        heights.append(vmap.center(*voxel)[2])
    two = GridEnvironment().tasks(3, 0)
    assert [t.grid for t in two] == [t.grid for t in tasks[:3]]  # the 2D suite's rooms
    heights = np.array(heights)
    assert (heights < 0.25).any() and ((heights > 0.25) & (heights <= 1.4)).any() and (heights > 1.4).any()
    env.reset(tasks[0])
    assert env.observe(Pose3(*tasks[0].start, 1, 1)).target_voxel == tasks[0].info["target_voxel"]


def small3d(*extra):
    return compose(["env=grid", "env.dims=3", "detector=simulated", "planner=greedy", "tasks=2", "quiet=true", *extra])


def test_a_run_with_env_dims_3_writes_episodes_with_voxels_and_a_3d_lower_bound(tmp_path):
    s = run(small3d("seed=1"), output_dir=str(tmp_path))
    lines = [json.loads(x) for x in (tmp_path / "episodes.jsonl").read_text().splitlines()]
    assert {r["role"] for r in lines} == {"main", "perfect"} and len(lines) == 4
    assert all(r["dims"] == 3 and len(r["target_voxel"]) == 3 and r["lower_bound"] >= 2 for r in lines)
    perfect = [r for r in lines if r["role"] == "perfect"]
    assert all(r["success"] and r["actions"] >= r["lower_bound"] for r in perfect)
    assert all(len(st["pose"]) == 5 and "pitch" in st and "height" in st for r in lines for st in r["trace"])
    finds = [st["action"] for r in lines for st in r["trace"] if st["action"].startswith("Find")]
    assert finds and all(f.count(",") == 2 for f in finds)
    assert s["episodes"] == 2 and 0.0 <= s["completion"] <= 1.0 and s["spl_geo"] > 0
    assert (tmp_path / "summary.csv").read_text().startswith("episodes,")


@pytest.mark.parametrize("bad, says", [
    ("planner=pouct", "planner=pouct has no search in 3D"),
    ("targets=2", "use targets=1"), ("hint_confidence=0.5", "use hint_confidence=0"),
])
def test_combinations_without_3d_support_are_refused(tmp_path, bad, says):
    with pytest.raises(ConfigError, match=says):
        run(small3d(bad), output_dir=str(tmp_path))


def test_the_cli_refuses_a_planner_without_3d_in_one_line_with_exit_2(tmp_path):
    out = subprocess.run(
        [sys.executable, "-m", "lcom", "env=grid", "env.dims=3", "detector=simulated", "planner=pouct", "tasks=1",
         f"hydra.run.dir={tmp_path}/run"], cwd=tmp_path, capture_output=True, text=True, timeout=300,
    )
    assert out.returncode == 2, out.stderr
    lines = [x for x in out.stderr.splitlines() if x.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: planner=pouct has no search in 3D")
    assert "detector=simulated or detector=perfect and planner=greedy" in lines[0]
    assert "Traceback" not in out.stderr


def test_a_profiled_sensor_with_noise_evidence_searches_in_3d_through_the_voxel_evidence_model(tmp_path):
    """detector.profile=vild noise=evidence in 3D: (z, c) drawn from vild's fitted evidence model over voxels,
    and the belief updated with the same model; the trace records each look's event."""
    s = run(small3d("seed=2", "detector.profile=vild", "noise=evidence"), output_dir=str(tmp_path))
    lines = [json.loads(x) for x in (tmp_path / "episodes.jsonl").read_text().splitlines()]
    main = [r for r in lines if r["role"] == "main"]
    assert len(main) == 2 and all(r["noise"] == "evidence" and r["dims"] == 3 for r in main)
    looks = [st for r in main for st in r["trace"] if st["action"] == "Look"]
    # vild's confidences are cosine scores drawn from its fitted densities (its knots span about −1.1 to 0.6)
    assert looks and all(-1.2 <= st["c"] <= 0.7 for st in looks) and len({st["c"] for st in looks}) > 1
    assert s["episodes"] == 2


def test_the_3d_agent_updates_with_the_voxel_evidence_model_under_noise_evidence():
    from lcom.model.evidence import ConfidenceDensities, EvidenceParams
    from lcom.model.voxel_belief import VoxelBelief
    from lcom.model.voxel_observation import VoxelEvidenceModel
    from lcom.plugin.interfaces import Detection
    from lcom.run.episode3d import SearchAgent3D

    ev = EvidenceParams(0.8, 0.6, 0.1, 0.85, ConfidenceDensities([0.0, 1.0], np.array(
        [[1, 3], [2, 2], [3, 1], [2, 1], [1, 2]], float)))
    cells = np.zeros((6, 6), np.int8)
    cells[0, :] = cells[-1, :] = cells[:, 0] = cells[:, -1] = WALL
    grid = GridMap(cells)
    table = FrustumTable(VoxelMap.from_grid(grid, levels=2), FrustumParams(max_range=2.0))
    problem = SearchProblem3D(table, NoiseParams(0.5, 0.6, 0.9))
    cal = Calibration(NoiseParams(0.5, 0.6, 0.9), 1.0, evidence=ev)
    task = Task("t", grid, Pose(2, 2, 0), (3, 3), "the mug", info={"target_voxel": (3, 3, 0)})

    class Fixed:
        dims = (2, 3)

        def reset(self, task, seed):
            pass

        def detect(self, frame, language, problem):
            return Detection(None, 0.3)

    class LookOnce:
        def reset(self, problem, seed):
            pass

        def plan(self, belief, pose):
            from lcom.model.actions import Look

            return Look()

        def update(self, *args):
            pass

    agent = SearchAgent3D(problem, task, Fixed(), LookOnce(), NoiseModel(cal, "evidence"))
    agent.act()
    agent.observe(Frame(pose=agent.pose))
    ref = VoxelBelief(table.vmap)
    ref.update(VoxelEvidenceModel(problem.lcom, ev).likelihood(agent.pose, None, 0.3))
    assert np.allclose(agent.belief.probs, ref.probs)


def sweep_stops(trace):
    """The pitches Looked at in each stop of a trace: the steps between two Moves (the last stop cut off)."""
    stops, cur = [], set()
    for st in trace:
        if st["action"].startswith("Move"):
            if cur:
                stops.append(cur)
            cur = set()
        elif st["action"] == "Look":
            cur.add(st["pose"][3])
    return stops


def test_the_sweep_baseline_looks_at_every_pitch_at_each_stop_and_never_crouches():
    env = GridEnvironment(dims=3, n_tasks=3)
    noise = NoiseModel(CAL, "dynamic_both")
    looks = 0
    for task in env.tasks(3, 0):
        res = run_episode3d(task, env, sensor(), GreedyPlanner(sweep=True), noise, problem_of(task), seed=1)
        n_pitches = task.info["frustum"].n_pitches
        stops = sweep_stops(res.trace)
        assert stops and all(s == set(range(n_pitches)) for s in stops)
        assert res.extra["height_changes"] == 0 and all(st["pose"][4] == res.trace[0]["pose"][4] for st in res.trace)
        looks += res.looks
        # no tilt is wasted against an end of the pitches
        for i, st in enumerate(res.trace[:-1]):
            if st["action"].startswith("Tilt"):
                assert res.trace[i + 1]["pose"][3] != st["pose"][3]
    assert looks > 0


def test_the_sweep_baseline_is_reproducible_and_differs_from_greedy():
    env = GridEnvironment(dims=3, n_tasks=2)
    task = env.tasks(2, 4)[1]
    noise = NoiseModel(CAL, "dynamic_both")
    runs = [run_episode3d(task, env, sensor(), GreedyPlanner(sweep=sw), noise, problem_of(task), seed=5)
            for sw in (True, True, False)]
    assert runs[0].to_dict() | {"seconds": 0} == runs[1].to_dict() | {"seconds": 0}
    assert [st["action"] for st in runs[0].trace] != [st["action"] for st in runs[2].trace]


def test_the_sweep_baseline_is_refused_in_2d_in_one_line(tmp_path):
    with pytest.raises(ConfigError, match="planner.sweep=true .* use env.dims=3"):
        run(compose(["env=grid", "detector=simulated", "planner=greedy", "planner.sweep=true", "tasks=1",
                     "quiet=true"]), output_dir=str(tmp_path))
    out = subprocess.run(
        [sys.executable, "-m", "lcom", "env=grid", "detector=simulated", "planner=greedy", "planner.sweep=true",
         "tasks=1", f"hydra.run.dir={tmp_path}/run"], cwd=tmp_path, capture_output=True, text=True, timeout=300,
    )
    lines = [x for x in out.stderr.splitlines() if x.strip()]
    assert out.returncode == 2 and len(lines) == 1 and lines[0].startswith("error: planner.sweep=true"), out.stderr
