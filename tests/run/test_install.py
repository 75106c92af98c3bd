"""A regular (non-editable) install finds conf/ and the built-in plugins from any directory."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.slow
def test_non_editable_install_runs_from_another_directory(tmp_path):
    target = tmp_path / "site"
    # Build from a copy: an in-tree build would leave an lcom.egg-info in the
    # checkout whose entry points shadow the editable install's.
    src = tmp_path / "src"
    skip = shutil.ignore_patterns(".git", ".venv*", "*.egg-info", "__pycache__", "outputs", "multirun", "build")

    def ignore(folder, names):  # the checkout's own data/ (datasets) stays behind; lcom/data/ ships
        return set(skip(folder, names)) | ({"data"} if Path(folder) == ROOT else set())

    shutil.copytree(ROOT, src, ignore=ignore)
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-build-isolation",
         "--target", str(target), str(src)],
        check=True, capture_output=True, timeout=600,
    )
    assert (target / "lcom_conf" / "config.yaml").exists()
    assert (target / "lcom" / "data" / "paraphrases.yaml").exists()  # paraphrases=shipped reads it
    assert (target / "lcom" / "data" / "other_words.yaml").exists()
    assert (target / "lcom_conf" / "noise" / "static.yaml").exists()
    # each built-in plugin ships its config beside its code, as a third-party plugin would
    assert (target / "lcom_plugins" / "detectors" / "simulated.yaml").exists()
    assert (target / "lcom_plugins" / "detectors" / "hu" / "config.yaml").exists()
    env = dict(os.environ, PYTHONPATH=str(target))
    work = tmp_path / "elsewhere"
    work.mkdir()
    probe = subprocess.run(
        [sys.executable, "-c", "import lcom, lcom_conf, lcom_plugins; print(lcom.__file__, lcom_conf.__file__)"],
        env=env, cwd=work, capture_output=True, text=True, check=True,
    )
    assert str(target) in probe.stdout.split()[0] and str(target) in probe.stdout.split()[1]
    run = subprocess.run(
        [sys.executable, "-m", "lcom", "env=grid", "detector=simulated", "planner=greedy", "tasks=1",
         f"hydra.run.dir={work}/out"],
        env=env, cwd=work, capture_output=True, text=True, timeout=300,
    )
    assert run.returncode == 0, run.stderr
    rec = json.loads((work / "out" / "episodes.jsonl").read_text().splitlines()[0])
    assert rec["env"] == "grid"
