"""The Hydra app: composition, outputs, resume, and config errors."""

import json
import subprocess
import sys

import pytest

from lcom.plugin.host import PluginNotFoundError
from lcom.run.app import run
from lcom.run.config import compose
from lcom.run.factory import ConfigError
from lcom.run.rundir import RunDirError


def small(*extra):
    return compose(["env=grid", "detector=simulated", "planner=greedy", "tasks=2", "quiet=true", *extra])


def test_run_writes_episodes_and_summary(tmp_path):
    s = run(small("seed=3"), output_dir=str(tmp_path))
    lines = [json.loads(x) for x in (tmp_path / "episodes.jsonl").read_text().splitlines()]
    assert {r["role"] for r in lines} == {"main", "perfect"} and len(lines) == 4
    assert (tmp_path / "summary.csv").read_text().startswith("episodes,")
    assert s["episodes"] == 2 and 0.0 <= s["completion"] <= 1.0
    perfect = [r for r in lines if r["role"] == "perfect"]
    assert all(r["success"] for r in perfect)  # the perfect sensor always finds
    assert all(r["actions"] >= r["lower_bound"] > 0 for r in perfect)


def test_resume_skips_finished_episodes_and_same_seed_same_results(tmp_path):
    run(small("seed=1"), output_dir=str(tmp_path))
    first = (tmp_path / "episodes.jsonl").read_text()
    run(small("seed=1", "tasks=3"), output_dir=str(tmp_path))
    lines = (tmp_path / "episodes.jsonl").read_text().splitlines()
    assert (tmp_path / "episodes.jsonl").read_text().startswith(first)
    assert len(lines) == 6  # only the third task was added
    other = tmp_path / "again"
    run(small("seed=1", "tasks=3"), output_dir=str(other))
    strip = lambda ls: [{k: v for k, v in json.loads(x).items() if k != "seconds"} for x in ls]  # noqa: E731
    again = (other / "episodes.jsonl").read_text().splitlines()
    key = lambda r: (r["role"], r["task_id"])  # noqa: E731
    a = {key(r): r["trace"] for r in strip(lines)}
    b = {key(r): r["trace"] for r in strip(again)}
    assert a == b


def test_detector_that_raises_becomes_a_failed_record(tmp_path, monkeypatch):
    from lcom_plugins.detectors import simulated

    calls = {"n": 0}
    orig = simulated.SimulatedDetector.detect

    def flaky(self, frame, language, problem):
        calls["n"] += 1
        if frame.target_cell is not None and calls["n"] == 1:
            raise RuntimeError("camera unplugged")
        return orig(self, frame, language, problem)

    monkeypatch.setattr(simulated.SimulatedDetector, "detect", flaky)
    s = run(small(), output_dir=str(tmp_path))
    recs = [json.loads(x) for x in (tmp_path / "episodes.jsonl").read_text().splitlines()]
    main = [r for r in recs if r["role"] == "main"]
    assert main[0]["error"] == "RuntimeError: camera unplugged" and not main[0]["success"]
    assert main[1]["error"] is None  # the other episode still ran
    assert s["errors"] == 1


def test_unknown_plugin_lists_installed(tmp_path):
    with pytest.raises(PluginNotFoundError, match="unknown planner 'nope'.*greedy"):
        run(small("planner.name=nope"), output_dir=str(tmp_path))


def test_image_detector_on_grid_env_is_a_config_error(tmp_path):
    cfg = small()
    from omegaconf import open_dict

    from lcom.plugin.host import get_plugin_host

    if "hu" not in get_plugin_host().detectors:
        pytest.fail("the hu detector should be installed with lcom")
    with open_dict(cfg):
        cfg.detector = {"name": "hu", "calibration": cfg.detector.calibration}
    with pytest.raises(ConfigError, match="needs RGB-D images"):
        run(cfg, output_dir=str(tmp_path))


def test_cli_runs_from_another_directory_and_lists_plugins(tmp_path):
    out = subprocess.run(
        [sys.executable, "-m", "lcom", "env=grid", "detector=simulated", "planner=greedy", "tasks=1",
         f"hydra.run.dir={tmp_path}/run"],
        cwd=tmp_path, capture_output=True, text=True, timeout=300,
    )
    assert out.returncode == 0, out.stderr
    assert "completion" in out.stdout and (tmp_path / "run" / "summary.csv").exists()
    bad = subprocess.run([sys.executable, "-m", "lcom", "detector=nope"], cwd=tmp_path, capture_output=True, text=True)
    assert bad.returncode != 0 and "detector" in bad.stderr and "nope" in bad.stderr
    lst = subprocess.run([sys.executable, "-m", "lcom", "plugins"], capture_output=True, text=True, timeout=120)
    assert lst.returncode == 0 and "greedy" in lst.stdout and "simulated" in lst.stdout


def test_multirun_sweeps_noise_modes(tmp_path):
    out = subprocess.run(
        [sys.executable, "-m", "lcom", "-m", "env=grid", "detector=simulated", "planner=greedy", "tasks=1",
         "noise=static,dynamic_both", "spl_reference=false", f"hydra.sweep.dir={tmp_path}/sweep"],
        cwd=tmp_path, capture_output=True, text=True, timeout=300,
    )
    assert out.returncode == 0, out.stderr
    sums = sorted((tmp_path / "sweep").glob("*/summary.csv"))
    assert len(sums) == 2
    assert {s.read_text().splitlines()[1].split(",")[-1] for s in sums} == {
        "simulated/greedy/static", "simulated/greedy/dynamic_both"}


def test_experiment_configs_compose():
    cfg = compose(["+experiment=noise_ablation"])
    assert cfg.env.name == "grid" and cfg.detector.name == "simulated" and cfg.repeats == 3
    cfg = compose(["+experiment=quick"])
    assert cfg.tasks == 3


def test_default_is_the_embedded_household_vild_viewpoint_evidence():
    cfg = compose([])
    assert (cfg.env.name, cfg.detector.name, cfg.planner.name, cfg.noise.mode) == (
        "household", "vild", "viewpoint", "auto")


def test_noise_auto_is_evidence_where_densities_are_fitted(tmp_path):
    a = run(small("spl_reference=false"), output_dir=str(tmp_path / "a"))  # paper two-bin sensor: no densities
    b = run(small("spl_reference=false", "detector.profile=vild"), output_dir=str(tmp_path / "b"))
    assert (a["noise"], b["noise"]) == ("dynamic_both", "evidence")


@pytest.mark.slow
def test_default_main_job_runs_end_to_end(tmp_path):
    """The README's first command, on one task: rendering, the shipped ViLD weights, evidence, PO-UCT."""
    out = subprocess.run(
        [sys.executable, "-m", "lcom", "tasks=1", "planner.num_sims=300", f"hydra.run.dir={tmp_path}/run"],
        cwd=tmp_path, capture_output=True, text=True, timeout=900,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    recs = [json.loads(x) for x in (tmp_path / "run" / "episodes.jsonl").read_text().splitlines()]
    main = [r for r in recs if r["role"] == "main"]
    assert main and main[0]["error"] is None and main[0]["detector"] == "vild" and main[0]["noise"] == "evidence"
    assert any(s["action"] == "Look" for s in main[0]["trace"])


def test_joblib_launcher_runs_jobs_in_parallel_processes(tmp_path):
    pytest.importorskip("hydra_plugins.hydra_joblib_launcher", reason="pip install -e '.[launchers]'")
    out = subprocess.run(
        [sys.executable, "-m", "lcom", "-m", "hydra/launcher=joblib", "hydra.launcher.n_jobs=2",
         "env=grid", "detector=simulated", "planner=greedy", "tasks=1", "spl_reference=false", "seed=0,1",
         f"hydra.sweep.dir={tmp_path}/sweep"],
        cwd=tmp_path, capture_output=True, text=True, timeout=300,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    recs = [json.loads(p.read_text().splitlines()[0]) for p in sorted((tmp_path / "sweep").glob("*/episodes.jsonl"))]
    assert len(recs) == 2 and recs[0]["task_id"] != recs[1]["task_id"]  # seed 0 and seed 1 tasks


def test_simulated_sensor_imitates_a_fitted_detector_with_noise_evidence(tmp_path):
    """detector.profile=vild: the sensor draws (z, c) from vild's fitted events, g_L uses vild's calibration."""
    from lcom.run.config import detector_calibration

    cal = detector_calibration("vild")
    assert "evidence" in cal, "the shipped vild calibration should carry fitted evidence densities"
    args = ("detector.profile=vild", "noise=evidence", "seed=2", "spl_reference=false")
    s = run(small(*args), output_dir=str(tmp_path / "a"))
    recs = [json.loads(x) for x in (tmp_path / "a" / "episodes.jsonl").read_text().splitlines()]
    looks = [t for r in recs for t in r["trace"] if t["action"] == "Look"]
    assert looks
    k = cal["evidence"]["confidence"]
    assert all(k[0] <= t["c"] <= k[-1] for t in looks)  # c drawn from the fitted densities' support
    assert all(t["tpr"] == cal["static"]["tpr"] for t in looks)  # the trace's noise: vild's static
    run(small(*args), output_dir=str(tmp_path / "b"))
    again = [json.loads(x) for x in (tmp_path / "b" / "episodes.jsonl").read_text().splitlines()]
    assert [r["trace"] for r in recs] == [r["trace"] for r in again]  # same seed, same episodes
    assert s["episodes"] == 2


def test_evidence_needs_fitted_densities_and_profiles_name_installed_detectors(tmp_path):
    from lcom.model.evidence import EvidenceError

    with pytest.raises(EvidenceError, match=r"python -m lcom.stats detector=simulated split=val"):
        run(small("noise=evidence"), output_dir=str(tmp_path))
    with pytest.raises(PluginNotFoundError, match="unknown detector 'nope'.*vild"):
        run(small("detector.profile=nope"), output_dir=str(tmp_path))
    with pytest.raises(ValueError, match="no fitted evidence densities.*detector=perfect"):
        run(small("detector.profile=perfect"), output_dir=str(tmp_path))


@pytest.mark.parametrize("bad, says", [
    ("noise=evidence", "python -m lcom.stats detector=simulated split=val"),
    ("limits.max_steps=0", "max_steps >= 1"),
    ("noise.null_policy=bogus", "choose one of low_bin, reported, static"),
    ("detector.profile=nope", "installed detectors"),
    ("planner.name=nope", "installed planners"),
])
def test_user_errors_print_one_line_and_exit_2(tmp_path, bad, says):
    out = subprocess.run(
        [sys.executable, "-m", "lcom", "env=grid", "detector=simulated", "planner=greedy", "tasks=1", bad,
         f"hydra.run.dir={tmp_path}/run"], cwd=tmp_path, capture_output=True, text=True, timeout=300,
    )
    assert out.returncode == 2, out.stderr
    lines = [x for x in out.stderr.splitlines() if x.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ") and says in lines[0], out.stderr
    assert "Traceback" not in out.stderr


def test_resume_refuses_another_config_and_never_mixes(tmp_path):
    run(small("seed=1"), output_dir=str(tmp_path))
    with pytest.raises(RunDirError, match="another config .*differs in planner"):
        run(small("seed=1", "planner=pouct"), output_dir=str(tmp_path))
    with pytest.raises(RunDirError, match="differs in seed"):
        run(small("seed=2"), output_dir=str(tmp_path))
    # fewer tasks: the summary counts only this invocation's episodes
    assert run(small("seed=1", "tasks=1"), output_dir=str(tmp_path))["episodes"] == 1
    # resume=false starts afresh with the new config, the earlier run kept beside it
    old = (tmp_path / "episodes.jsonl").read_text()
    s = run(small("seed=2", "resume=false"), output_dir=str(tmp_path))
    lines = (tmp_path / "episodes.jsonl").read_text().splitlines()
    assert s["episodes"] == 2 and len(lines) == 4
    assert json.loads((tmp_path / "run_config.json").read_text())["seed"] == 2
    (kept,) = tmp_path.glob("episodes.*Z.jsonl")
    assert kept.read_text() == old


def test_a_torn_last_line_is_moved_aside_and_its_episode_rerun(tmp_path, capsys):
    run(small("seed=1"), output_dir=str(tmp_path))
    path = tmp_path / "episodes.jsonl"
    whole = path.read_text()
    lines = whole.splitlines(keepends=True)
    torn = lines[-1][: len(lines[-1]) // 2]
    path.write_text("".join(lines[:-1]) + torn)  # killed mid-write
    capsys.readouterr()
    s = run(small("seed=1"), output_dir=str(tmp_path))
    again = path.read_text().splitlines()
    assert len(again) == len(lines) and all(json.loads(x) for x in again)  # every line parses again
    strip = lambda x: {k: v for k, v in json.loads(x).items() if k != "seconds"}  # noqa: E731
    assert strip(again[-1]) == strip(lines[-1])  # the same episode, rerun
    assert s["episodes"] == 2
    assert (tmp_path / "episodes.corrupt.jsonl").read_text() == torn + "\n"  # kept, not deleted
    assert "1 unreadable line (line 4) moved to episodes.corrupt.jsonl" in capsys.readouterr().err


def test_a_corrupt_middle_line_is_moved_aside_rewritten_and_its_episode_rerun(tmp_path, capsys):
    """A middle line cut to 300 characters: afterwards every line parses and each episode is there once."""
    run(small("seed=1", "tasks=3"), output_dir=str(tmp_path))
    path = tmp_path / "episodes.jsonl"
    lines = path.read_text().splitlines()
    assert len(lines) == 6 and all(len(x) > 300 for x in lines)
    cut = json.loads(lines[2])
    path.write_text("\n".join(lines[:2] + [lines[2][:300]] + lines[3:]) + "\n")
    capsys.readouterr()
    run(small("seed=1", "tasks=3"), output_dir=str(tmp_path))
    err = capsys.readouterr().err
    assert "warning:" in err and "1 unreadable line (line 3) moved to episodes.corrupt.jsonl" in err
    again = [json.loads(x) for x in path.read_text().splitlines()]  # every line parses
    keys = [(r["role"], r["task_id"], r["repeat"]) for r in again]
    assert len(keys) == len(set(keys)) == 6  # each episode once
    assert keys[-1] == (cut["role"], cut["task_id"], cut["repeat"])  # the cut one ran again, last
    strip = lambda r: {k: v for k, v in r.items() if k != "seconds"}  # noqa: E731
    assert strip(again[-1]) == strip(cut)  # ... to the same record
    assert (tmp_path / "episodes.corrupt.jsonl").read_text() == lines[2][:300] + "\n"
    assert not list(tmp_path.glob("*.tmp"))


def test_resume_says_how_many_episodes_are_already_done(tmp_path, capsys):
    run(small("seed=1", "tasks=4"), output_dir=str(tmp_path))
    assert "resuming" not in capsys.readouterr().err  # a fresh directory: nothing to resume
    run(small("seed=1", "tasks=4"), output_dir=str(tmp_path))
    assert "resuming: 4 of 4 episodes already done (same config)" in capsys.readouterr().err
    run(small("seed=1", "tasks=5"), output_dir=str(tmp_path))
    assert "resuming: 4 of 5 episodes already done (same config)" in capsys.readouterr().err


def test_a_directory_with_episodes_of_unknown_config_is_refused(tmp_path):
    run(small("seed=1"), output_dir=str(tmp_path))
    (tmp_path / "run_config.json").unlink()
    with pytest.raises(RunDirError, match="no run_config.json"):
        run(small("seed=1"), output_dir=str(tmp_path))


@pytest.mark.parametrize("bad, says", [("tasks=0", "give tasks >= 1, or null for the whole suite"),
                                       ("tasks=-1", "give tasks >= 1"), ("repeats=0", "give repeats >= 1")])
def test_a_batch_that_runs_nothing_is_refused_before_the_directory_is_touched(tmp_path, bad, says):
    with pytest.raises(ValueError, match=says):
        run(small(bad), output_dir=str(tmp_path / "run"))
    assert not (tmp_path / "run").exists()


def test_help_shows_examples_plugins_resume_and_experiment_syntax(tmp_path):
    out = subprocess.run([sys.executable, "-m", "lcom", "--help"], cwd=tmp_path, capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    for needle in ("Examples:", "python -m lcom plugins", "+experiment=", "resume=false", "detector: clipseg, hu, hu_mixed, owl, perfect"):
        assert needle in out.stdout, needle


@pytest.mark.parametrize("module, args", [("lcom.tools.stats", ["detector=hu", "data=/nonexistent/ds"]),
                                          ("lcom.tools.train", ["detector=hu", "train.data=/nonexistent/ds"])])
def test_stats_and_train_errors_are_one_line_too(tmp_path, module, args):
    out = subprocess.run([sys.executable, "-m", module, *args, "progress=false" if module == "lcom.tools.stats" else
                          "train.epochs=1", f"hydra.run.dir={tmp_path}/run"], cwd=tmp_path, capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 2, out.stderr
    lines = [x for x in out.stderr.splitlines() if x.startswith("error: ")]
    assert len(lines) == 1 and "/nonexistent/ds" in lines[0] and "Traceback" not in out.stderr


# ----------------------------------------------------------------------------- in process, by hand
ROOM = """
#######
#.....#
#..=..#
#.....#
#######
"""


def tiny(*extra):
    """One task on an 8x8 generated room, no SPL reference: the smallest batch run() makes."""
    return small("tasks=1", "env.width=8", "env.height=8", "spl_reference=false", *extra)


def _lines(path):
    return [json.loads(x) for x in path.read_text().splitlines()]


def test_agent_from_config_builds_the_agent_the_overrides_describe():
    from lcom.model.fan import FanParams
    from lcom.model.grid import GridMap, Pose
    from lcom.model.noise import NoiseParams
    from lcom.model.problem import Rewards
    from lcom.plugin.interfaces import Frame
    from lcom.run.app import agent_from_config

    grid = GridMap.from_text(ROOM, 0.5)
    a = agent_from_config(grid, "the red mug", (1, 1, 1),
                          ["detector=simulated", "planner=greedy", "fan.max_range=1.5", "discount=0.5", "delta=0.01",
                           "repeat_looks=skip", "rewards.look=-3"], seed=4, target_cell=[4, 2], task_id=7)
    assert a.names == {"detector": "simulated", "planner": "greedy", "noise": "dynamic_both"}  # auto: no densities
    t = a.task
    assert (t.task_id, t.language, t.start, t.target_cell) == ("7", "the red mug", Pose(1, 1, 1), (4, 2))
    assert type(t.target_cell) is tuple and t.grid is grid and a.pose == Pose(1, 1, 1)
    p = a.problem
    assert p.grid is grid and p.fan.grid is grid and p.fan.params == FanParams(90.0, 0.5, 1.5)
    assert p.planning_noise == NoiseParams(0.827, 0.6, 0.918)  # conf: simulated's static calibration
    assert p.rewards == Rewards(look=-3.0) and (p.discount, p.delta) == (0.5, 0.01)
    assert p.repeat_looks_informative is False and p.evidence is None  # repeat_looks=skip; not noise=evidence
    assert a.noise.mode == "dynamic_both" and a.noise.calibration.threshold == 1.0
    # the detector got its calibration (a simulated sensor without one refuses to detect)
    d = a.detector.detect(Frame(pose=a.pose, target_cell=(4, 2)), "the red mug", p)
    assert d.cell is None or tuple(d.cell) in {grid.unflat(int(i)) for i in p.view(a.pose)}
    # no target cell (a real robot) and the evidence model with a profile
    b = agent_from_config(grid, "a cup", Pose(5, 3, 0), ["detector=simulated", "detector.profile=vild",
                                                         "noise=evidence"])
    assert b.task.target_cell is None and b.task.task_id == "robot" and b.names["noise"] == "evidence"
    assert b.problem.evidence is not None and b.problem.evidence is b.noise.evidence
    assert b.problem.repeat_looks_informative is True  # auto: the simulated sensor's repeats are independent


def test_agent_from_config_seed_fixes_the_detectors_draws():
    from lcom.model.grid import GridMap
    from lcom.plugin.interfaces import Frame
    from lcom.run.app import agent_from_config

    grid = GridMap.from_text(ROOM, 0.5)

    def draws(seed):
        a = agent_from_config(grid, "mug", (1, 2, 1), ["detector=simulated", "planner=greedy"], seed=seed,
                              target_cell=(3, 2))
        return [a.detector.detect(Frame(pose=a.pose, target_cell=(3, 2)), "mug", a.problem).confidence
                for _ in range(6)]

    assert draws(1) == draws(1) and draws(1) != draws(2)


def test_section_and_noise_model_by_hand():
    from omegaconf import OmegaConf

    from lcom.run.factory import noise_model, section

    cfg = OmegaConf.create({"planner": {"num": 3}, "detector": {"name": "x", "k": "${v}"}, "v": 5,
                            "noise": {"mode": "auto", "null_policy": "static"}})
    with pytest.raises(ConfigError, match=r"no planner\.name; choose one with planner=<name>"):
        section(cfg, "planner")
    with pytest.raises(ConfigError, match=r"no env\.name"):
        section(cfg, "env")
    assert section(cfg, "detector") == ("x", {"k": 5})  # resolved, name popped
    with pytest.raises(ConfigError, match="detector 'x' has no calibration section"):
        noise_model(cfg, "x", {"k": 5})
    kw = {"calibration": {"static": {"sigma": 0.5, "tpr": 0.7, "tnr": 0.8}, "threshold": 0.4,
                          "high": {"tpr": 0.9}, "low": {"tpr": 0.2}}, "k": 5}
    nm = noise_model(cfg, "x", kw)
    assert kw == {"k": 5}  # the core took the calibration; the plugin never sees it
    assert (nm.mode, nm.null_policy, nm.calibration.threshold) == ("dynamic_both", "static", 0.4)
    assert nm.planning_params.tpr == 0.7 and nm(0.9).tpr == 0.9 and nm(0.1).tpr == 0.2
    cal = {"static": {"sigma": 0.5, "tpr": 0.7, "tnr": 0.8}, "threshold": 0.4, "high": {"tpr": 0.9},
           "low": {"tpr": 0.2}}
    cfg.noise.mode = "static"
    assert noise_model(cfg, "x", {"calibration": cal}).mode == "static"
    # a profile replaces the detector's own calibration by the named detector's fitted one (densities included)
    from lcom.run.config import detector_calibration

    cfg.noise.mode = "auto"
    nm = noise_model(cfg, "x", {"calibration": cal, "profile": "vild"})
    assert nm.mode == "evidence" and nm.evidence is not None
    assert nm.planning_params.tpr == detector_calibration("vild")["static"]["tpr"] != 0.7


def test_episode_seed_depends_on_the_run_seed_the_task_and_the_repeat_only():
    from lcom.run.app import episode_seed

    s = episode_seed(3, "grid-0-001", 1)
    assert s == episode_seed(3, "grid-0-001", 1) and isinstance(s, int) and 0 <= s < 2 ** 32
    others = {episode_seed(4, "grid-0-001", 1), episode_seed(3, "grid-0-002", 1), episode_seed(3, "grid-0-001", 0)}
    assert s not in others and len(others) == 3


def test_run_fingerprint_leaves_out_what_only_chooses_episodes_and_check_resume_names_the_differences(tmp_path):
    from omegaconf import OmegaConf

    from lcom.run.app import run_fingerprint
    from lcom.run.rundir import check_resume as _check_resume

    skip = {"tasks": 2, "repeats": 3, "quiet": True, "resume": False, "output_dir": "x", "traces": False,
            "record": True, "viz": "rerun", "viz_spawn": True, "hydra": {"run": 1}}
    cfg = OmegaConf.create({"seed": 1, "a": {"b": "${seed}"}, **skip})
    fp = run_fingerprint(cfg)
    assert fp == {"seed": 1, "a": {"b": 1}}
    _check_resume(tmp_path, fp, has_episodes=False)
    assert json.loads((tmp_path / "run_config.json").read_text()) == fp
    assert (tmp_path / "run_config.json").read_text() == json.dumps(fp, indent=1, sort_keys=True)
    _check_resume(tmp_path, fp, has_episodes=True)  # the same config resumes
    with pytest.raises(RunDirError, match=r"another config \(differs in a, seed, z\); pick a new hydra.run.dir"):
        _check_resume(tmp_path, {"seed": 2, "a": {"b": 2}, "z": 0}, has_episodes=True)
    assert json.loads((tmp_path / "run_config.json").read_text()) == fp  # a refused config is not remembered
    (tmp_path / "run_config.json").unlink()
    with pytest.raises(RunDirError, match="no run_config.json"):
        _check_resume(tmp_path, fp, has_episodes=True)
    assert not (tmp_path / "run_config.json").exists()


def test_run_records_what_each_episode_is_and_summarises_it(tmp_path):
    from lcom.model.fan import FanParams, FanTable
    from lcom.model.navigation import geometric_lower_bound
    from lcom.plugin.host import build, get_plugin_host
    from lcom.run.app import episode_seed

    s = run(tiny("repeats=2", "seed=5", "noise=static"), output_dir=str(tmp_path))
    recs = _lines(tmp_path / "episodes.jsonl")
    assert [(r["role"], r["repeat"]) for r in recs] == [("main", 0), ("main", 1)]  # no SPL reference asked for
    env = build(get_plugin_host().environments.get("grid"), {"width": 8, "height": 8})
    task = env.tasks(1, 5)[0]
    lb = geometric_lower_bound(FanTable(task.grid, FanParams()), task.start, task.target_cell)
    for r in recs:
        assert r["task_id"] == task.task_id and r["seed"] == episode_seed(5, task.task_id, r["repeat"])
        assert (r["env"], r["detector"], r["planner"], r["noise"]) == ("grid", "simulated", "greedy", "static")
        assert r["lower_bound"] == lb > 0 and r["hints"] == [] and r["trace"]
    assert recs[0]["seed"] != recs[1]["seed"]
    assert s["episodes"] == 2 and s["config"] == "simulated/greedy/static" and s["detector"] == "simulated"
    assert s["completion"] == sum(r["success"] for r in recs) / 2
    import csv

    with (tmp_path / "summary.csv").open() as f:
        row = next(csv.DictReader(f))
    assert list(row) == list(s) and row["config"] == s["config"] and float(row["completion"]) == s["completion"]
    again = run(tiny("repeats=2", "seed=5", "noise=static"), output_dir=str(tmp_path))  # all done: nothing reruns
    assert _lines(tmp_path / "episodes.jsonl") == recs and again["completion"] == s["completion"]


def test_run_without_traces_and_with_a_profile_labels_the_sensor(tmp_path):
    s = run(tiny("traces=false", "detector.profile=vild"), output_dir=str(tmp_path))
    (r,) = _lines(tmp_path / "episodes.jsonl")
    assert r["trace"] == [] and r["detector"] == "simulated:vild" and r["noise"] == "evidence"
    assert s["detector"] == "simulated:vild" and s["config"] == "simulated/greedy/evidence"


def test_run_prints_the_table_the_failed_episodes_and_the_paths_unless_quiet(tmp_path, capsys, monkeypatch):
    from lcom_plugins.detectors import simulated

    def broken(self, frame, language, problem):
        raise RuntimeError("lens cap on")

    run(tiny("quiet=false"), output_dir=str(tmp_path / "a"))
    out = capsys.readouterr()
    assert "completion" in out.out and "failed" not in out.out
    assert f"episodes: {tmp_path / 'a' / 'episodes.jsonl'}\nsummary:  {tmp_path / 'a' / 'summary.csv'}" in out.out
    assert "episodes" in out.err  # tqdm's bar
    monkeypatch.setattr(simulated.SimulatedDetector, "detect", broken)
    s = run(tiny("quiet=false", "tasks=2"), output_dir=str(tmp_path / "b"))
    out = capsys.readouterr().out
    assert "episode grid-0-000 (repeat 0) failed: RuntimeError: lens cap on" in out
    assert "episode grid-0-001 (repeat 0) failed: RuntimeError: lens cap on" in out and s["errors"] == 2
    run(tiny("quiet=true"), output_dir=str(tmp_path / "c"))
    assert capsys.readouterr() == ("", "")


def test_run_writes_where_it_is_told(tmp_path, monkeypatch):
    from omegaconf import open_dict

    cfg = tiny()
    with open_dict(cfg):
        cfg.output_dir = str(tmp_path / "cfg")
    run(cfg)
    assert (tmp_path / "cfg" / "episodes.jsonl").exists()
    run(cfg, output_dir=str(tmp_path / "arg"))  # the argument wins over the config
    assert (tmp_path / "arg" / "summary.csv").exists()
    monkeypatch.chdir(tmp_path / "arg")
    (tmp_path / "here").mkdir()
    monkeypatch.chdir(tmp_path / "here")
    run(tiny())
    assert sorted(p.name for p in (tmp_path / "here").iterdir()) == ["episodes.jsonl", "run_config.json",
                                                                     "summary.csv"]


def test_resume_false_moves_the_old_episodes_and_config_aside_and_says_so(tmp_path, capsys):
    old = '{"role": "main", "task_id": "grid-0-000", "repeat": 0}\n'
    (tmp_path / "episodes.jsonl").write_text(old)
    (tmp_path / "run_config.json").write_text('{"seed": 99}')
    (tmp_path / "summary.csv").write_text("episodes\n1\n")
    run(tiny("resume=false"), output_dir=str(tmp_path))
    (r,) = _lines(tmp_path / "episodes.jsonl")
    assert r["trace"] and json.loads((tmp_path / "run_config.json").read_text())["seed"] == 0
    (ep,) = tmp_path.glob("episodes.*Z.jsonl")
    stamp = ep.name.split(".")[1]
    assert ep.read_text() == old  # never deleted
    assert (tmp_path / f"run_config.{stamp}.json").read_text() == '{"seed": 99}'
    assert (tmp_path / f"summary.{stamp}.csv").read_text() == "episodes\n1\n"
    err = capsys.readouterr().err
    assert f"resume=false: moved the earlier run's files aside (1 episode): episodes.jsonl -> {ep.name}" in err
    run(tiny("resume=false"), output_dir=str(tmp_path))  # again within the same second: its own names
    assert len(list(tmp_path.glob("episodes.*.jsonl"))) == 2


def test_tasks_null_runs_the_whole_suite(tmp_path):
    s = run(tiny("tasks=null", "env.n_tasks=2"), output_dir=str(tmp_path))
    assert s["episodes"] == 2 and [r["task_id"] for r in _lines(tmp_path / "episodes.jsonl")] == [
        "grid-0-000", "grid-0-001"]


def test_an_unknown_viewer_is_refused_before_anything_runs(tmp_path):
    cfg = tiny()
    cfg.viz = "matplotlib"
    with pytest.raises(ConfigError, match="viz='matplotlib' is not a viewer"):
        run(cfg, output_dir=str(tmp_path))
    assert not list(tmp_path.iterdir())


def test_hints_are_the_initial_belief_of_both_roles_only_when_trusted(tmp_path, monkeypatch):
    """A hint naming two cells, trusted fully: the belief lives on those two cells (entropy <= ln 2)."""
    import math

    from lcom.model.hints import Hint
    from lcom_plugins.environments.grid import GridEnvironment

    seen = []

    def hints(self, task):
        seen.append(task.task_id)
        other = next(c for c in range(task.grid.n_cells) if task.grid.candidate_mask[c]
                     and c != task.grid.flat(*task.target_cell))
        return [Hint("it is by the door", (task.grid.flat(*task.target_cell), other))]

    monkeypatch.setattr(GridEnvironment, "hints", hints, raising=False)
    run(tiny(), output_dir=str(tmp_path / "off"))  # hint_confidence=0: hints are not even asked for
    assert seen == [] and _lines(tmp_path / "off" / "episodes.jsonl")[0]["hints"] == []
    run(tiny("hint_confidence=1.0", "spl_reference=true"), output_dir=str(tmp_path / "on"))
    recs = _lines(tmp_path / "on" / "episodes.jsonl")
    assert [r["role"] for r in recs] == ["main", "perfect"] and all(r["hints"] == ["it is by the door"] for r in recs)
    for r in recs:
        assert all(t["entropy"] <= math.log(2) + 1e-9 for t in r["trace"])


def test_one_turns_a_plugins_exception_into_a_failed_record_but_not_a_config_error():
    from lcom.plugin.host import PluginError
    from lcom.run.app import _one

    class Boom:
        needs_images = False

        def __init__(self, exc):
            self.exc = exc

        def reset(self, task, seed):
            raise self.exc

    from lcom.model.fan import FanTable
    from lcom.model.grid import GridMap, Pose
    from lcom.model.noise import Calibration, NoiseModel
    from lcom.model.problem import SearchProblem
    from lcom.plugin.interfaces import Task
    from lcom.plugin.reference import PERFECT_NOISE
    from lcom.run.episode import Limits
    from lcom_plugins.environments.grid import GridEnvironment
    from lcom_plugins.planners.greedy import GreedyPlanner

    grid = GridMap.from_text(ROOM, 0.5)
    task = Task("t9", grid, Pose(1, 2, 1), (4, 2), "the mug")
    args = (GridEnvironment(), None, GreedyPlanner(), NoiseModel(Calibration(PERFECT_NOISE, 0.0), "static"),
            SearchProblem(grid, FanTable(grid), PERFECT_NOISE), 17, Limits(), True)
    rec = _one(task, *args[:1], Boom(KeyError("k")), *args[2:])
    assert rec == {"task_id": "t9", "seed": 17, "success": False, "actions": 0, "seconds": 0.0, "end": "error",
                   "error": "KeyError: 'k'", "trace": []}
    for exc in (PluginError("bad plugin"), ConfigError("bad config")):
        with pytest.raises(type(exc)):
            _one(task, *args[:1], Boom(exc), *args[2:])


def test_a_detector_without_images_never_makes_the_environment_render():
    from lcom.model.fan import FanParams, FanTable
    from lcom.model.grid import GridMap, Pose
    from lcom.model.noise import Calibration, NoiseModel
    from lcom.model.problem import SearchProblem
    from lcom.plugin.interfaces import Environment, Frame, Task
    from lcom.plugin.reference import PERFECT_NOISE, PerfectDetector
    from lcom.run.app import _GroundTruthView, _one
    from lcom.run.episode import Limits
    from lcom_plugins.planners.greedy import GreedyPlanner

    grid = GridMap.from_text(ROOM, 0.5)
    task = Task("t", grid, Pose(1, 2, 1), (4, 2), "the mug")

    class Rendering(Environment):
        moves = 0

        def tasks(self, n, seed):
            return [task]

        def reset(self, task):
            pass

        def observe(self, pose):
            raise AssertionError("rendered a frame for a detector that needs no images")

        def hints(self, task):
            return ["h"]

        def move(self, task, pose, direction):
            Rendering.moves += 1
            return super().move(task, pose, direction)

    env = Rendering()
    view = _GroundTruthView(env)
    view.reset(task)
    assert view.observe(Pose(2, 2, 1)) == Frame(pose=Pose(2, 2, 1), target_cell=(4, 2))
    assert view.tasks(1, 0) == [task] and view.hints(task) == ["h"]
    assert view.move(task, Pose(1, 2, 1), 1) == grid.move(Pose(1, 2, 1), 1) and Rendering.moves == 1
    problem = SearchProblem(grid, FanTable(grid, FanParams(max_range=1.2)), PERFECT_NOISE)
    rec = _one(task, env, PerfectDetector(), GreedyPlanner(), NoiseModel(Calibration(PERFECT_NOISE, 0.0), "static"),
               problem, 0, Limits(), True)
    assert rec["error"] is None and rec["success"] and any(s["action"] == "Look" for s in rec["trace"])


def test_progress_is_silent_when_quiet_and_counts_episodes_otherwise():
    from lcom.run.app import _NoProgress, _progress

    p = _progress(5, quiet=True)
    assert isinstance(p, _NoProgress)
    p.update(1)
    p.close()
    bar = _progress(5, quiet=False)
    try:
        bar.update(2)
        assert (bar.total, bar.n, bar.desc, bar.unit, bar.leave) == (5, 2, "episodes", "task", True)
    finally:
        bar.close()


def test_record_and_viz_write_one_file_per_main_episode(tmp_path):
    pytest.importorskip("mcap")
    pytest.importorskip("rerun")
    from lcom.run.app import run_fingerprint
    from lcom.run.recording import read_log

    cfg = tiny("record=true", "viz=rerun", "repeats=2", "spl_reference=true")
    run(cfg, output_dir=str(tmp_path))
    logs = sorted((tmp_path / "recordings").iterdir())
    assert [p.name for p in logs] == ["grid-0-000_r0.mcap", "grid-0-000_r1.mcap"]  # main episodes only
    for i, p in enumerate(logs):
        log = read_log(p)
        assert log.meta["repeat"] == i and log.meta["config"] == run_fingerprint(cfg) and log.steps
    rrd = sorted((tmp_path / "viz").iterdir())
    assert [p.name for p in rrd] == ["grid-0-000_r0.rrd", "grid-0-000_r1.rrd"]
    assert all(p.read_bytes()[:4] == b"RRF2" for p in rrd)


def test_noise_model_names_the_detector_whose_evidence_densities_are_incomplete():
    from omegaconf import OmegaConf

    from lcom.model.evidence import EvidenceError
    from lcom.run.factory import noise_model

    cfg = OmegaConf.create({"noise": {"mode": "auto", "null_policy": "reported"}})
    cal = {"static": {"sigma": 0.5, "tpr": 0.7, "tnr": 0.8}, "threshold": 0.4, "high": {}, "low": {},
           "evidence": {"sigma": 0.5}}  # no rates, knots or densities
    with pytest.raises(EvidenceError, match=r"calibration\.evidence of detector 'mydet' lacks .*lcom\.stats detector=mydet"):
        noise_model(cfg, "mydet", {"calibration": cal})
