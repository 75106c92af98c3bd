"""record=true writes MCAP episode logs; python -m lcom.replay re-detects them: identical with the same detector,
without the simulator with another; truncated, foreign and old-format logs."""

import json
import subprocess
import sys

import numpy as np
import pytest

from lcom.run import recording
from lcom.tools import replay


def _run(out, *args):
    """``python -m lcom <args> record=true``, in this process (so that the recorder's code runs where the tests,
    and a mutation test's mutants, can see it)."""
    from lcom.run.app import run
    from lcom.run.config import compose

    run(compose([*args, "record=true", "quiet=true"]), output_dir=str(out))
    return sorted((out / "recordings").glob("*.mcap"))


def _replay(paths, *overrides):
    from lcom.plugin.host import build, get_plugin_host
    from lcom.run.config import compose
    from lcom.run.factory import noise_model, section

    cfg = compose(list(overrides))
    name, kw = section(cfg, "detector")
    noise = noise_model(cfg, name, kw)
    det = build(get_plugin_host().detectors.get(name), kw)
    if callable(getattr(det, "set_calibration", None)):
        det.set_calibration(noise.calibration)
    return [replay.replay(recording.read_log(p), det, noise, cfg) for p in paths]


@pytest.fixture(scope="module")
def grid_logs(tmp_path_factory):
    out = tmp_path_factory.mktemp("grid")
    return out, _run(out, "env=grid", "detector=simulated", "planner=greedy", "tasks=3")


def test_a_log_holds_every_step_frame_and_belief_of_its_episode(grid_logs):
    out, paths = grid_logs
    assert len(paths) == 3  # one per episode of the main search (not SPL's reference)
    eps = {json.loads(x)["task_id"]: json.loads(x) for x in (out / "episodes.jsonl").read_text().splitlines()
           if json.loads(x)["role"] == "main"}
    for p in paths:
        log = recording.read_log(p)
        ep = eps[log.meta["task_id"]]
        assert not log.truncated and len(log.steps) == ep["actions"]
        assert [s["action"] for s in log.steps] == [s["action"] for s in ep["trace"]]
        looks = [s["t"] for s in ep["trace"] if s["action"] == "Look"]
        assert sorted(log.frames) == looks
        for s, e in zip(log.steps, ep["trace"]):
            assert {k: s[k] for k in e} == e  # the trace's fields, plus the belief
        assert np.isclose(log.belief(len(log.steps) - 1).sum(), 1.0)


def test_replaying_through_the_same_detector_reproduces_the_belief_trace(grid_logs):
    _, paths = grid_logs
    for r in _replay(paths, "env=grid", "detector=simulated"):
        assert r["max_belief_diff"] == 0.0 and r["final_mass_replayed"] == r["final_mass_recorded"]


def test_replaying_through_another_noise_model_changes_the_trace(grid_logs):
    _, paths = grid_logs
    rs = _replay(paths, "env=grid", "detector=simulated", "noise=static")
    assert max(r["max_belief_diff"] for r in rs) > 1e-3


@pytest.mark.render
def test_a_household_log_replays_identically_and_through_another_detector_without_the_simulator(tmp_path):
    paths = _run(tmp_path, "detector=vild", "tasks=1")
    assert len(paths) == 1
    log = recording.read_log(paths[0])
    assert log.frames and all(f["rgb"].shape == (240, 320, 3) for f in log.frames.values())
    same = _replay(paths, "detector=vild")[0]
    assert same["max_belief_diff"] == 0.0 and same["looks"] == len(log.frames)
    code = ("import sys; from lcom.tools.replay import main; main(sys.argv[1:]); "
            "print('SIM', 'mujoco' in sys.modules)")
    r = subprocess.run([sys.executable, "-c", code, str(paths[0]), "detector=simulated", "detector.profile=vild",
                        "--out", str(tmp_path / "r.jsonl")], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "SIM False" in r.stdout and "simulated/evidence" in r.stdout  # no renderer was loaded
    rows = json.loads((tmp_path / "r.jsonl").read_text())["rows"]
    assert len(rows) == len(log.steps) and all(x["mass_replayed"] is not None for x in rows)


def test_a_truncated_log_is_read_up_to_its_last_complete_message(grid_logs, tmp_path):
    _, paths = grid_logs
    data = paths[0].read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * 0.6)])
    log = recording.read_log(cut)
    full = recording.read_log(paths[0])
    assert log.truncated and 0 < len(log.steps) < len(full.steps)
    assert log.steps == full.steps[: len(log.steps)]


def test_foreign_and_old_logs_are_refused_by_name(tmp_path, monkeypatch, grid_logs):
    bad = tmp_path / "x.mcap"
    bad.write_bytes(b"not an mcap file at all")
    with pytest.raises(recording.LogError, match="not a readable MCAP"):
        recording.read_log(bad)
    _, paths = grid_logs
    monkeypatch.setattr(recording, "VERSION", 99)  # this lcom reads v99: the log says v1
    with pytest.raises(recording.LogError, match="recording format v1; this lcom reads v99"):
        recording.read_log(paths[0])
    r = subprocess.run([sys.executable, "-m", "lcom.replay", str(tmp_path / "none.mcap")], capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 2 and r.stderr.startswith("error: cannot open the log")


def test_main_replays_a_folder_of_logs_with_their_own_detector_and_writes_the_results(grid_logs, tmp_path, capsys):
    """python -m lcom.replay DIR --out F, in process: every log of the folder, its own detector and noise from the
    log's config (simulated / the run's noise), an override replacing only what it names."""
    out, paths = grid_logs
    dest = tmp_path / "replayed.jsonl"
    assert replay.main([str(out / "recordings"), "--out", str(dest)]) == 0
    rows = [json.loads(line) for line in dest.open()]
    assert len(rows) == len(paths) == 3
    assert all(r["detector"] == "simulated" and r["max_belief_diff"] == 0.0 for r in rows)  # its own detector
    printed = capsys.readouterr().out.splitlines()
    assert [line.split(":")[0] for line in printed] == [p.name for p in paths]
    assert replay.main([str(paths[0]), "noise=static", "--out", str(dest)]) == 0
    (row,) = [json.loads(line) for line in dest.open()]
    assert (row["detector"], row["noise"]) == ("simulated", "static") and row["max_belief_diff"] > 0
