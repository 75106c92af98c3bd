"""Hydra launchers: a sweep gives the same episodes under every launcher (seeded jobs, no shared state).

The reference is Hydra's basic (sequential, in-process) launcher. joblib runs
jobs in local worker processes, Ray on a local cluster the test starts with
``ray start`` and stops (the way a multi-machine cluster is reached: by
address), submitit_local as SLURM jobs would run, in subprocesses.
"""

import json
import os
import shutil
import subprocess
import sys
import tempfile

import pytest

pytestmark = pytest.mark.slow

SWEEP = ["env=grid", "detector=simulated", "planner=greedy", "tasks=2", "seed=0,1", "quiet=true"]


def _sweep(out, *extra, env=None, timeout=240):
    cmd = [sys.executable, "-m", "lcom", "-m", *SWEEP, f"hydra.sweep.dir={out}", *extra]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env={**os.environ, **(env or {})})
    assert r.returncode == 0, r.stderr[-3000:]
    return r


def _episodes(out):
    """{job: [episode without its wall-clock seconds]} of a multirun folder."""
    jobs = {}
    for job in ("0", "1"):
        with open(os.path.join(out, job, "episodes.jsonl")) as f:
            jobs[job] = [{k: v for k, v in json.loads(line).items() if k != "seconds"} for line in f]
    return jobs


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("basic")
    _sweep(out)
    eps = _episodes(out)
    assert [len(v) for v in eps.values()] == [4, 4]  # 2 tasks × (search + SPL's perfect reference)
    assert eps["0"] != eps["1"]  # the seeds differ, so equality below is not vacuous
    return eps


def test_joblib_launcher_gives_the_basic_launchers_episodes(reference, tmp_path):
    pytest.importorskip("hydra_plugins.hydra_joblib_launcher")
    _sweep(tmp_path, "hydra/launcher=joblib", "hydra.launcher.n_jobs=2")
    assert _episodes(tmp_path) == reference


def test_submitit_local_launcher_gives_the_basic_launchers_episodes(reference, tmp_path):
    pytest.importorskip("hydra_plugins.hydra_submitit_launcher")
    _sweep(tmp_path, "hydra/launcher=submitit_local", "hydra.launcher.timeout_min=5")
    assert _episodes(tmp_path) == reference


def test_ray_launcher_on_a_local_cluster_gives_the_basic_launchers_episodes(reference, tmp_path):
    pytest.importorskip("hydra_plugins.hydra_ray_launcher")
    ray = shutil.which("ray", path=os.path.dirname(sys.executable)) or shutil.which("ray")
    if ray is None:
        pytest.fail("the ray CLI is not installed beside hydra-ray-launcher")
    # Ray's socket paths must stay under 107 bytes: a short folder, not pytest's deep tmp_path
    tmp = tempfile.mkdtemp(prefix="lcomray")
    # Ray 2.61 (what pip resolves in Dec 2026) has `ray start` refuse to run without an auth token; this
    # one-node test cluster listens on loopback only, so it runs with auth disabled (a real cluster: `ray get-auth-token
    # --generate` on the head and the same token on every node and on the machine that launches the sweep)
    env = {"RAY_USAGE_STATS_ENABLED": "0", "RAY_TMPDIR": tmp, "RAY_AUTH_MODE": "disabled"}
    port = 6390 + os.getpid() % 500
    start = subprocess.run([ray, "start", "--head", "--num-cpus=2", f"--port={port}", "--include-dashboard=false",
                            "--disable-usage-stats", f"--temp-dir={env['RAY_TMPDIR']}"],
                           capture_output=True, text=True, timeout=120, env={**os.environ, **env})
    assert start.returncode == 0, start.stderr[-2000:]
    try:
        # object_store_memory=null: the launcher sets one by default, which Ray refuses for an existing cluster
        _sweep(tmp_path / "sweep", "hydra/launcher=ray", f"+hydra.launcher.ray.init.address=127.0.0.1:{port}",
               "+hydra.launcher.ray.init.object_store_memory=null", env=env)
    finally:
        subprocess.run([ray, "stop", "--force"], capture_output=True, timeout=120, env={**os.environ, **env})
        shutil.rmtree(tmp, ignore_errors=True)
    assert _episodes(tmp_path / "sweep") == reference
