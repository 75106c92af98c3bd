"""A third-party plugin, installed from examples/, is discovered, selected by name and run."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "lcom-example-detector"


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

        from lcom.plugin.testing import check_detector

        check_detector(RangeOracle())
    finally:
        sys.path.remove(str(site))


def _colour_blob(site):
    sys.path.insert(0, str(site))
    try:
        import importlib

        return importlib.import_module("lcom_example_detector.colour_blob")
    finally:
        sys.path.remove(str(site))


def test_the_example_image_detector_segments_the_named_colour(site):
    import numpy as np

    cb = _colour_blob(site)
    det = cb.ColourBlobDetector(min_pixels=4)
    rgb = np.full((40, 60, 3), 128, np.uint8)
    rgb[10:16, 20:28] = (204, 26, 26)  # a red patch (the palette's red)
    rgb[30:32, 5:7] = (204, 26, 26)  # a smaller red speck: not the largest blob
    rgb[2:8, 40:50] = (31, 64, 217)  # a blue patch
    mask, c = det.segment(rgb, None, "find the red mug on the table")
    assert mask.sum() == 48 and mask[12, 24] and not mask[31, 6] and c == pytest.approx(1.0, abs=0.02)
    mask, _ = det.segment(rgb, None, "the blue bowl")
    assert mask.sum() == 60 and mask[5, 45]
    mask, c = det.segment(rgb, None, "the green cup")  # no green pixel: NULL, best closeness 0
    assert not mask.any() and c == 0.0
    mask, c = det.segment(rgb, None, "the mug")  # no colour word: NULL
    assert not mask.any() and c == 0.0
    with pytest.raises(ValueError, match="max_distance"):
        cb.ColourBlobDetector(max_distance=0)


def test_the_example_ships_its_measured_calibration_and_lcom_stats_sees_it(site, tmp_path):
    from lcom_plugins.detectors.hu.synthetic import write_dataset

    env = env_with(site)
    code = ("from lcom.run.config import compose; c = compose(['detector=colour_blob']).detector.calibration; "
            "print(sorted(c), c.static.tpr)")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "'evidence'" in out.stdout and "0.233" in out.stdout  # the file lcom.tools.stats wrote, loaded by the plugin
    data = write_dataset(tmp_path / "syn", n_train=0, n_val=12, n_test=0)  # coloured balls and blocks
    r = subprocess.run([sys.executable, "-m", "lcom.stats", "detector=colour_blob", f"data={data}", "split=val",
                        "progress=false", f"hydra.run.dir={tmp_path}/stats"],
                       env=env, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    summary = json.loads((tmp_path / "stats" / "stats.json").read_text())["summary"]
    assert summary["n_pos"] + summary["n_neg"] == 12 and summary["tpr"] > 0.5  # pure colours: easy
