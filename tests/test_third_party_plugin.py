"""A third-party plugin, installed from examples/, is discovered, selected by name and run."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "lcom-example-detector"


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    target = tmp_path_factory.mktemp("site")
    # Install into a private directory: the test leaves the environment as it found it.
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-build-isolation",
         "--target", str(target), str(EXAMPLE)],
        check=True, capture_output=True, timeout=300,
    )
    return target


def env_with(site):
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(site), env.get("PYTHONPATH", "")])
    return env


def test_installed_plugin_is_listed_and_runs(site, tmp_path):
    env = env_with(site)
    lst = subprocess.run([sys.executable, "-m", "lcom", "plugins"], env=env, capture_output=True, text=True, timeout=120)
    assert lst.returncode == 0, lst.stderr
    assert "range_oracle" in lst.stdout and "lcom-example-detector" in lst.stdout
    run = subprocess.run(
        [sys.executable, "-m", "lcom", "env=grid", "detector=range_oracle", "planner=greedy", "tasks=2",
         "detector.p_far=0.5", f"hydra.run.dir={tmp_path}/run"],
        env=env, cwd=tmp_path, capture_output=True, text=True, timeout=300,
    )
    assert run.returncode == 0, run.stderr
    recs = [json.loads(x) for x in (tmp_path / "run" / "episodes.jsonl").read_text().splitlines()]
    main = [r for r in recs if r["role"] == "main"]
    assert len(main) == 2 and all(r["detector"] == "range_oracle" for r in main)
    looks = [s for r in main for s in r["trace"] if s["action"] == "Look"]
    assert looks and any(s["c"] > 0 for s in looks)  # its confidences reached g_L


def test_autoload_off_hides_third_party_plugins(site):
    env = env_with(site)
    env["LCOM_DISABLE_PLUGIN_AUTOLOAD"] = "1"
    lst = subprocess.run([sys.executable, "-m", "lcom", "plugins"], env=env, capture_output=True, text=True, timeout=120)
    assert lst.returncode == 0 and "range_oracle" not in lst.stdout and "simulated" in lst.stdout


def test_example_passes_the_conformance_checker(site):
    sys.path.insert(0, str(site))
    try:
        from lcom_example_detector import RangeOracle

        from lcom.testing import check_detector

        check_detector(RangeOracle())
    finally:
        sys.path.remove(str(site))
