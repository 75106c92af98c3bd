"""lcom/__main__.py in process: ``plugins``, a run from sys.argv, and a bad override (one line, exit 2).

tests/run/test_app.py runs the same command lines in subprocesses, where a change to ``main`` is
invisible to coverage and mutation tools; these call ``main`` itself.
"""

import json
import sys

import pytest

from lcom.__main__ import main


@pytest.fixture(autouse=True)
def _restore_logging():
    """A Hydra run in process configures the root logger (a handler on this test's captured stderr, a log
    file); put it back, or later tests' log calls write to a closed stream."""
    import logging

    root = logging.getLogger()
    handlers, level = root.handlers[:], root.level
    yield
    for h in root.handlers[:]:
        if h not in handlers:
            root.removeHandler(h)
            h.close()
    root.handlers[:] = handlers
    root.setLevel(level)


def test_plugins_lists_every_kind_and_returns_0(capsys, monkeypatch):
    monkeypatch.setattr(sys, "argv", ["lcom", "plugins"])  # argv=None reads sys.argv[1:]
    assert main() == 0
    out = capsys.readouterr().out
    for name in ("hu", "vild", "simulated", "perfect", "greedy", "pouct", "grid", "household"):
        assert name in out
    assert main(["plugins"]) == 0 and "greedy" in capsys.readouterr().out


def test_a_run_from_the_command_line_writes_its_episodes(tmp_path, monkeypatch, capsys):
    out = tmp_path / "run"
    monkeypatch.setattr(sys, "argv", ["lcom", "env=grid", "detector=simulated", "planner=greedy", "tasks=1",
                                      "quiet=true", f"output_dir={out}", f"hydra.run.dir={tmp_path}/hydra"])
    monkeypatch.chdir(tmp_path)
    before = list(sys.argv)
    assert main() == 0
    assert sys.argv == before  # main() hands its argv to Hydra and puts the caller's back
    lines = [json.loads(x) for x in (out / "episodes.jsonl").read_text().splitlines()]
    assert {r["role"] for r in lines} == {"main", "perfect"} and lines[0]["planner"] == "greedy"
    assert "plugins" not in capsys.readouterr().out  # a run, not the listing


@pytest.mark.parametrize("argv, says", [
    (["detector=nope"], "Could not find 'detector/nope'; Available options in 'detector': "),
    (["env=grid", "detector=simulated", "planner=greedy", "limits.max_steps=0"], "max_steps >= 1"),
])
def test_a_bad_override_prints_one_line_and_exits_2(argv, says, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("LCOM_TRACEBACK", raising=False)
    with pytest.raises(SystemExit) as e:
        main(argv + [f"hydra.run.dir={tmp_path}/hydra"])
    assert e.value.code == 2
    err = [x for x in capsys.readouterr().err.splitlines() if x.strip()]
    assert len(err) == 1 and err[0].startswith("error: ") and says in err[0]
    if "detector/nope" in says:  # the installed detectors are listed (a test may have installed a third one)
        assert all(name in err[0] for name in ("hu", "perfect", "simulated", "vild"))


def test_help_fits_a_screenful_and_leaves_the_fitted_arrays_out(capsys):
    assert main(["--help"]) == 0
    out = capsys.readouterr().out
    lines = out.splitlines()
    assert len(lines) <= 150, len(lines)
    assert lines[2].startswith("Usage: python -m lcom ")
    # the installed detectors (a test may have installed a third-party one beside the built-in four)
    det = [x for x in lines if x.startswith("detector: ")]
    assert len(det) == 1 and all(n in det[0].split(": ")[1].split(", ") for n in ("hu", "perfect", "simulated", "vild"))
    assert "noise: auto, calibrated, dynamic_both" in out
    # every option of the default config, each on its own line, the lists of numbers inline
    from lcom_plugins.planners.viewpoint import ViewpointConfig

    for key in (f"  tour_scale: {ViewpointConfig().tour_scale}", "  max_range: 4.0", "discount: 0.9", "delta: 0.001", "  crop_scales: [1.0, 1.5]"):
        assert key in lines, key
    cal = [x for x in lines if x.strip().startswith("calibration:")]
    assert len(cal) == 1 and "--cfg job" in cal[0]  # the detector's fitted data: one line
    assert not [x for x in lines if x.strip().startswith("- ")]  # no array printed one number a line


def test_help_shows_the_config_the_overrides_compose(capsys):
    assert main(["detector=hu", "planner=greedy", "--help"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert "  name: hu" in lines and "  name: greedy" in lines and not [x for x in lines if "tour_scale" in x]


def test_help_of_a_multirun_shows_the_config_without_its_sweeps(capsys):
    assert main(["-m", "noise=static,evidence", "planner=greedy", "--help"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert "  name: greedy" in lines and "  mode: auto" in lines  # the swept key keeps its default


def test_stats_and_train_help_name_their_own_command(capsys):
    from lcom.tools import stats, train

    assert stats.main(["--help"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("Usage: python -m lcom.stats ") and "split: test" in out
    assert train.main(["-h"]) == 0
    assert capsys.readouterr().out.startswith("Usage: python -m lcom.train ")
