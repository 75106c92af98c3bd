"""Spatial-language hints as belief priors."""

import json

import numpy as np
import pytest

from lcom.model.grid import GridMap
from lcom.model.hints import Hint, hint_prior
from lcom.run.app import run
from lcom.run.config import compose

ROOM = """
######
#....#
#.=..#
#....#
######
"""


def test_prior_puts_kappa_inside_the_region_and_keeps_the_rest_possible():
    g = GridMap.from_text(ROOM)
    region = [g.flat(1, 1), g.flat(2, 1), g.flat(0, 0)]  # (0, 0) is a wall: not a candidate
    p = hint_prior(g, [Hint("in the corner", tuple(region))], confidence=0.8)
    n = g.candidate_mask.sum()
    assert p.sum() == pytest.approx(1.0)
    assert p[g.flat(1, 1)] == pytest.approx(0.8 / 2 + 0.2 / n)
    assert p[g.flat(3, 3)] == pytest.approx(0.2 / n) and p[g.flat(0, 0)] == 0.0


def test_hints_intersect_and_an_empty_intersection_is_uniform():
    g = GridMap.from_text(ROOM)
    a, b = Hint("a", (g.flat(1, 1), g.flat(2, 2))), Hint("b", (g.flat(2, 2), g.flat(3, 3)))
    p = hint_prior(g, [a, b], confidence=1.0)
    assert p[g.flat(2, 2)] == pytest.approx(1.0)
    q = hint_prior(g, [Hint("x", (g.flat(1, 1),)), Hint("y", (g.flat(3, 3),))], confidence=1.0)
    assert np.allclose(q[g.candidate_mask], 1 / g.candidate_mask.sum())
    with pytest.raises(ValueError, match="probability"):
        hint_prior(g, [a], confidence=1.5)


def test_household_room_hint_covers_the_target_room(tmp_path):
    from lcom_plugins.environments.household import HouseholdEnv

    env = HouseholdEnv(suite="big")
    task = env.tasks(1, 0)[0]
    hints = env.hints(task)
    assert hints and hints[0].text == f"it is in the {task.info['room_type']}"
    assert task.grid.flat(*task.target_cell) in set(hints[0].cells)
    # a 64x64 house has ~16 rooms: the hint covers a small part of it
    assert len(hints[0].cells) < 0.5 * task.grid.n_cells


def test_runner_uses_hints_when_trusted(tmp_path):
    cfg = compose(["env=household", "env.suite=big", "detector=perfect", "planner=greedy", "tasks=1",
                   "hint_confidence=0.9", "quiet=true", "spl_reference=false"])
    run(cfg, output_dir=str(tmp_path))
    rec = json.loads((tmp_path / "episodes.jsonl").read_text().splitlines()[0])
    assert rec["hints"] and rec["hints"][0].startswith("it is in the")
    ent0 = rec["trace"][0]["entropy"]
    # the uniform prior's entropy is log |C|; the hinted one is lower
    grid_cells = 64 * 64
    assert ent0 < np.log(grid_cells) - 1.0


def test_a_hint_of_confidence_zero_or_one():
    g = GridMap.from_text("....\n....")
    h = [Hint("left", tuple(g.flat(0, y) for y in range(2)))]
    assert hint_prior(g, h, 0.0) == pytest.approx(np.full(8, 1 / 8))  # κ = 0: the hint is ignored
    one = hint_prior(g, h, 1.0)
    assert one[g.flat(0, 0)] == pytest.approx(0.5) and one[g.flat(1, 0)] == 0.0
    for bad in (-0.1, 1.1):
        with pytest.raises(ValueError, match="hint confidence must be a probability"):
            hint_prior(g, h, bad)
