"""Correlational priors (lcom.model.correlation, docs/design.md §10): the prior by hand, its invariants, the
landmark masks against a brute force, the table's file, and the household command that learns it."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from lcom.model.correlation import CooccurrenceError, CooccurrenceTable, near_mask


def _table() -> CooccurrenceTable:
    # 10 training soaps, 8 of them near a sink; 100 candidate cells, 10 of them near a sink
    return CooccurrenceTable(radius=1, landmarks=["sink"], targets={"soap": 10}, target_near={"soap": {"sink": 8}},
                             cells=100, cell_near={"sink": 10})


def test_the_prior_by_hand():
    t = _table()
    p, q = (8 + 1) / (10 + 2), (10 + 1) / (100 + 2)  # Laplace-smoothed p_cf and q_f
    near_w, far_w = p / q, (1 - p) / (1 - q)
    cand = np.array([True, True, True, False])
    near = {"sink": np.array([True, False, False, True])}
    b = t.prior(cand, near, "soap", confidence=0.6)
    z = near_w + 2 * far_w
    expected = 0.6 * np.array([near_w, far_w, far_w, 0]) / z + 0.4 * np.array([1, 1, 1, 0]) / 3
    np.testing.assert_allclose(b, expected)
    assert t.lift("soap")["sink"] == pytest.approx(p / q)


def test_the_prior_is_a_distribution_over_the_candidates_that_rules_none_out():
    rng = np.random.default_rng(0)
    t = CooccurrenceTable(radius=1, landmarks=["a", "b", "c"], targets={"x": 30},
                          target_near={"x": {"a": 25, "b": 2, "c": 15}}, cells=500,
                          cell_near={"a": 50, "b": 200, "c": 100})
    cand = rng.random(64) < 0.7
    near = {f: rng.random(64) < 0.3 for f in "abc"}
    for kappa in (0.0, 0.3, 1.0):
        b = t.prior(cand, near, "x", kappa)
        assert b.sum() == pytest.approx(1.0)
        assert np.all(b[~cand] == 0)
        assert np.all(b[cand] >= (1 - kappa) / cand.sum() - 1e-12)
    # more mass near the landmark the category favours
    b = t.prior(cand, {"a": near["a"]}, "x", 1.0)
    assert b[cand & near["a"]].mean() > b[cand & ~near["a"]].mean()


def test_an_unseen_category_gets_the_uniform_prior_and_a_bad_confidence_is_refused():
    t = _table()
    cand = np.array([True, False, True, True])
    np.testing.assert_allclose(t.prior(cand, {"sink": np.array([1, 0, 0, 0], bool)}, "teapot", 0.9),
                               cand / cand.sum())
    with pytest.raises(CooccurrenceError, match=r"\[0, 1\]"):
        t.prior(cand, {}, "soap", 1.5)


def test_near_mask_is_the_chebyshev_dilation():
    rng = np.random.default_rng(3)
    w, h = 9, 7
    pieces = [[(int(rng.integers(w)), int(rng.integers(h))) for _ in range(3)] for _ in range(2)]
    for r in (0, 1, 2):
        got = near_mask(w, h, pieces, r).reshape(h, w)
        cells = [c for p in pieces for c in p]
        brute = np.array([[any(max(abs(x - cx), abs(y - cy)) <= r for cx, cy in cells) for x in range(w)]
                          for y in range(h)])
        np.testing.assert_array_equal(got, brute)


def test_the_table_file_round_trips_and_a_foreign_file_is_refused(tmp_path):
    t = _table()
    t.save(tmp_path / "t.json")
    back = CooccurrenceTable.load(tmp_path / "t.json")
    assert back == t
    (tmp_path / "bad.json").write_text(json.dumps({"format": "other"}))
    with pytest.raises(CooccurrenceError, match="not an lcom-cooccurrence file"):
        CooccurrenceTable.load(tmp_path / "bad.json")


def test_the_household_command_counts_what_the_scenes_hold():
    from lcom_plugins.environments.household.cooccurrence import landmark_masks, learn
    from lcom_plugins.environments.household.generate import generate_scene
    from lcom_plugins.environments.household.scene import ROOM_TYPES
    from lcom_plugins.environments.household.suites import derive_seed

    t = learn(3, seed=7, radius=1)
    # brute force over the same three scenes: Chebyshev distance from each object to each kind's cells
    targets, near_sink, cells = {}, 0, 0
    for i in range(3):
        s = generate_scene(derive_seed("cooccurrence", 7, i), 16, 16, room_type=list(ROOM_TYPES)[i % 4])
        cells += int(s.gridmap.candidate_mask.sum())
        sinks = [c for f in s.furniture if f.kind == "sink" for c in f.cells()]
        for o in s.objects:
            targets[o.category] = targets.get(o.category, 0) + 1
            if o.category == "soap" and any(max(abs(o.cell[0] - x), abs(o.cell[1] - y)) <= 1 for x, y in sinks):
                near_sink += 1
        assert set(landmark_masks(s, 1)) == {f.kind for f in s.furniture}
    assert t.targets == targets and t.cells == cells
    assert t.target_near.get("soap", {}).get("sink", 0) == near_sink


def test_the_shipped_table_reads_and_favours_what_its_scenes_show():
    from lcom_plugins.environments.household.cooccurrence import DEFAULT_TABLE

    t = CooccurrenceTable.load(DEFAULT_TABLE)
    assert t.radius == 1 and sum(t.targets.values()) > 1000
    lifts = t.lift("soap")
    assert max(lifts, key=lifts.get) == "sink" and math.isfinite(lifts["sink"])


@pytest.mark.slow
def test_the_shipped_table_is_the_default_commands_output(tmp_path):
    from lcom_plugins.environments.household.cooccurrence import DEFAULT_TABLE, main

    assert main(["--out", str(tmp_path / "t.json")]) == 0
    assert json.loads((tmp_path / "t.json").read_text()) == json.loads(DEFAULT_TABLE.read_text())


def test_hint_correlation_is_refused_where_it_cannot_work(tmp_path):
    import subprocess
    import sys

    base = [sys.executable, "-m", "lcom", "env=grid", "detector=simulated", "planner=greedy", "tasks=1",
            f"hydra.run.dir={tmp_path}/r"]
    for extra, words in ((["hint=correlation", "hint_confidence=0.8"], "no correlation statistics"),
                         (["hint=correlation"], "hint_confidence in (0, 1]"),
                         (["hint=nearby"], "not one of room, correlation")):
        out = subprocess.run(base + extra, capture_output=True, text=True, timeout=120)
        assert out.returncode == 2 and words in out.stderr and "Traceback" not in out.stderr, out.stderr
        assert len(out.stderr.strip().splitlines()) == 1


def test_the_household_environment_gives_a_prior_for_its_tasks_target():
    from lcom_plugins.environments.household.cooccurrence import correlation_prior, landmark_masks, load_table
    from lcom_plugins.environments.household.suites import build_suite

    task = build_suite("smoke", seed=0, n=1)[0]
    scene, category = task.scene, task.info["category"]
    b = correlation_prior(scene, category, 0.8)
    cand = task.grid.candidate_mask
    assert b.shape == (task.grid.n_cells,) and b.sum() == pytest.approx(1.0) and np.all(b[~cand] == 0)
    w = load_table().weights(category, landmark_masks(scene, 1), cand.size)
    # the prior orders the candidate cells as the learned weights do
    assert np.all(np.diff(b[cand][np.argsort(w[cand], kind="stable")]) >= -1e-15)
    assert b[cand].max() > b[cand].min()  # the furniture says something
