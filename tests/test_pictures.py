"""lcom.pictures: the belief replayed from a trace equals the run's, step by step; PNG strip and GIF."""

import json

import pytest

from lcom import pictures
from lcom.app import run
from lcom.config import compose


@pytest.mark.parametrize("extra", [["detector.profile=vild"], ["noise=dynamic_both"], ["noise=static"]],
                         ids=["evidence", "dynamic_both", "static"])
def test_replayed_belief_matches_the_logged_entropy_at_every_step(tmp_path, extra):
    cfg = compose(["env=grid", "detector=simulated", "planner=greedy", "tasks=2", "quiet=true",
                   "spl_reference=false", *extra])
    run(cfg, output_dir=str(tmp_path))
    for task in ("grid-0-000", "grid-0-001"):
        rep = pictures.replay(tmp_path, task)
        assert len(rep["beliefs"]) == len(rep["record"]["trace"]) + 1
        assert rep["entropy_replayed"] == pytest.approx(rep["entropy_logged"], abs=1e-5)
        if rep["record"]["success"]:  # a success ends on a Find of the MAP cell (greedy)
            last = rep["beliefs"][-1]
            assert last.argmax() == rep["task"].grid.flat(*rep["task"].target_cell)


def test_strip_and_gif_are_written_and_errors_are_one_line(tmp_path, capsys):
    run(compose(["env=grid", "detector=simulated", "planner=greedy", "tasks=1", "quiet=true",
                 "spl_reference=false"]), output_dir=str(tmp_path / "run"))
    assert pictures.main([str(tmp_path / "run"), "--out", str(tmp_path / "pics"), "--frames", "4"]) == 0
    png, gif = tmp_path / "pics" / "grid-0-000-r0.png", tmp_path / "pics" / "grid-0-000-r0.gif"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and gif.read_bytes()[:6] in (b"GIF89a", b"GIF87a")
    capsys.readouterr()
    assert pictures.main([str(tmp_path / "run"), "--task", "nope"]) == 2
    assert "no episode 'nope'" in capsys.readouterr().err
    (tmp_path / "run" / "run_config.json").unlink()
    assert pictures.main([str(tmp_path / "run")]) == 2
    assert "run_config.json" in capsys.readouterr().err


def test_strip_steps_keep_every_detection_first_and_last():
    trace = [{"action": "Look", "z": None}, {"action": "Look", "z": [1, 2]}, {"action": "Move(N)"},
             {"action": "Look", "z": [3, 3]}, {"action": "Find(3,3)"}]
    rep = {"beliefs": [None] * 6, "record": {"trace": trace}}
    assert pictures.strip_steps(rep, 4) == [0, 2, 4, 5]
    assert json.dumps(pictures.strip_steps(rep, 10)) == "[0, 1, 2, 3, 4, 5]"
