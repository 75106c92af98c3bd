"""Resume that cannot lie: a run killed at random points and rerun ends with every episode exactly once,
and the same records as an uninterrupted run (wall-clock seconds aside)."""

import json
import os
import random
import signal
import subprocess
import sys
import time

import pytest

from lcom.run.rundir import parse_record

pytestmark = pytest.mark.slow

ARGS = ["env=grid", "detector=simulated", "planner=greedy", "tasks=30", "repeats=2", "seed=5", "quiet=true",
        "traces=true"]


def _cmd(out):
    return [sys.executable, "-m", "lcom", *ARGS, f"hydra.run.dir={out}"]


def _records(out):
    with open(os.path.join(out, "episodes.jsonl")) as f:
        recs = [json.loads(line) for line in f]
    return [{k: v for k, v in r.items() if k != "seconds"} for r in recs]


def _lines(path):
    try:
        with open(path, "rb") as f:
            return f.read().count(b"\n")
    except FileNotFoundError:
        return 0


def _key(r):
    return (r["role"], r["task_id"], r["repeat"])


def test_five_random_kills_lose_and_duplicate_nothing(tmp_path):
    ref = tmp_path / "uninterrupted"
    subprocess.run(_cmd(ref), check=True, capture_output=True, timeout=600)
    expected = {_key(r): r for r in _records(ref)}
    assert len(expected) == 30 * 2 * 2  # tasks × repeats × (search + SPL's perfect reference)

    out = tmp_path / "killed"
    rng = random.Random(0)
    kills = 0
    jsonl = out / "episodes.jsonl"
    for _ in range(5):
        before = _lines(jsonl)
        p = subprocess.Popen(_cmd(out), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        # kill while episodes are being written: after a random number of new ones, a random moment later
        target = before + rng.randint(1, 8)
        deadline = time.monotonic() + 120
        while p.poll() is None and _lines(jsonl) < target and time.monotonic() < deadline:
            time.sleep(0.005)
        time.sleep(rng.uniform(0.0, 0.05))
        if p.poll() is None:
            p.send_signal(signal.SIGKILL)
            kills += 1
        p.wait(timeout=60)
    assert kills == 5  # the run really was cut five times mid-run
    last = subprocess.run(_cmd(out), check=True, capture_output=True, text=True, timeout=600)  # the same, to the end
    # the killed run's lock is taken over, with a note naming it, and the rerun says what it resumes
    assert "taking over the lock of" in last.stderr and "which is no longer running" in last.stderr, last.stderr
    assert "resuming: " in last.stderr and not (out / "run.lock").exists()
    corrupt = out / "episodes.corrupt.jsonl"  # only what a kill cut mid-line was moved there, never an episode
    assert all(parse_record(x) is None for x in (corrupt.read_text().splitlines() if corrupt.exists() else []))
    got = _records(out)
    keys = [_key(r) for r in got]
    assert len(keys) == len(set(keys)), "an episode was written twice"
    assert set(keys) == set(expected), "an episode is missing"
    assert {_key(r): r for r in got} == expected  # and each is the uninterrupted run's episode
    summary = (out / "summary.csv").read_text().splitlines()
    ref_summary = (ref / "summary.csv").read_text().splitlines()
    strip = lambda rows: [",".join(c for i, c in enumerate(r.split(",")) if i not in secs) for r in rows]  # noqa: E731
    secs = {i for i, h in enumerate(ref_summary[0].split(",")) if "seconds" in h}
    assert strip(summary) == strip(ref_summary)  # the report equals the uninterrupted run's, seconds aside
