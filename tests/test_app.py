"""The Hydra app: composition, outputs, resume, and config errors."""

import json
import subprocess
import sys

import pytest

from lcom.app import ConfigError, run
from lcom.config import compose
from lcom.plugins import PluginNotFoundError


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

    from lcom.plugins import get_plugin_host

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


def test_default_is_the_embedded_household_vild_pouct_evidence():
    cfg = compose([])
    assert (cfg.env.name, cfg.detector.name, cfg.planner.name, cfg.noise.mode) == (
        "household", "vild", "pouct", "auto")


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
    from lcom.config import detector_calibration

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
    from lcom.evidence import EvidenceError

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
    with pytest.raises(ConfigError, match="another config .*differs in planner"):
        run(small("seed=1", "planner=pouct"), output_dir=str(tmp_path))
    with pytest.raises(ConfigError, match="differs in seed"):
        run(small("seed=2"), output_dir=str(tmp_path))
    # fewer tasks: the summary counts only this invocation's episodes
    assert run(small("seed=1", "tasks=1"), output_dir=str(tmp_path))["episodes"] == 1
    # resume=false starts afresh with the new config
    s = run(small("seed=2", "resume=false"), output_dir=str(tmp_path))
    lines = (tmp_path / "episodes.jsonl").read_text().splitlines()
    assert s["episodes"] == 2 and len(lines) == 4
    assert json.loads((tmp_path / "run_config.json").read_text())["seed"] == 2


def test_a_torn_last_line_is_cut_and_its_episode_rerun(tmp_path):
    run(small("seed=1"), output_dir=str(tmp_path))
    path = tmp_path / "episodes.jsonl"
    whole = path.read_text()
    lines = whole.splitlines(keepends=True)
    path.write_text("".join(lines[:-1]) + lines[-1][: len(lines[-1]) // 2])  # killed mid-write
    s = run(small("seed=1"), output_dir=str(tmp_path))
    again = path.read_text().splitlines()
    assert len(again) == len(lines) and all(json.loads(x) for x in again)  # every line parses again
    strip = lambda x: {k: v for k, v in json.loads(x).items() if k != "seconds"}  # noqa: E731
    assert strip(again[-1]) == strip(lines[-1])  # the same episode, rerun
    assert s["episodes"] == 2


def test_a_directory_with_episodes_of_unknown_config_is_refused(tmp_path):
    run(small("seed=1"), output_dir=str(tmp_path))
    (tmp_path / "run_config.json").unlink()
    with pytest.raises(ConfigError, match="no run_config.json"):
        run(small("seed=1"), output_dir=str(tmp_path))


@pytest.mark.parametrize("bad", ["tasks=0", "tasks=-1", "repeats=0"])
def test_a_batch_that_runs_nothing_is_an_error(tmp_path, bad):
    with pytest.raises(ConfigError, match="runs nothing"):
        run(small(bad), output_dir=str(tmp_path))


def test_help_shows_examples_plugins_resume_and_experiment_syntax(tmp_path):
    out = subprocess.run([sys.executable, "-m", "lcom", "--help"], cwd=tmp_path, capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    for needle in ("Examples:", "python -m lcom plugins", "+experiment=", "resume=false", "detector: hu, perfect"):
        assert needle in out.stdout, needle


@pytest.mark.parametrize("module, args", [("lcom.stats", ["detector=hu", "data=/nonexistent/ds"]),
                                          ("lcom.train", ["detector=hu", "train.data=/nonexistent/ds"])])
def test_stats_and_train_errors_are_one_line_too(tmp_path, module, args):
    out = subprocess.run([sys.executable, "-m", module, *args, "progress=false" if module == "lcom.stats" else
                          "train.epochs=1", f"hydra.run.dir={tmp_path}/run"], cwd=tmp_path, capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 2, out.stderr
    lines = [x for x in out.stderr.splitlines() if x.startswith("error: ")]
    assert len(lines) == 1 and "/nonexistent/ds" in lines[0] and "Traceback" not in out.stderr
