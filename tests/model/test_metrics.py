import math

import pytest

from lcom.model.metrics import mean_se, spl_terms, summarise


def test_spl_hand_computed():
    # S = (1, 1, 0), p = (10, 4, 7), l = (5, 8, 3):  5/10, 8/8, 0
    assert spl_terms([True, True, False], [10, 4, 7], [5, 8, 3]) == [0.5, 1.0, 0.0]
    with pytest.raises(ValueError):
        spl_terms([True], [3], [-1])


def test_mean_se():
    m, se = mean_se([1.0, 2.0, 3.0, 4.0])
    assert m == 2.5
    assert se == pytest.approx(math.sqrt(((1.5**2 + 0.5**2) * 2 / 3) / 4))


def test_summary_uses_perfect_runs_for_l_and_repeats_for_se():
    recs = [
        {"task_id": "a", "repeat": 0, "success": True, "actions": 10, "seconds": 1.0, "lower_bound": 4},
        {"task_id": "b", "repeat": 0, "success": False, "actions": 30, "seconds": 3.0, "lower_bound": 6},
        {"task_id": "a", "repeat": 1, "success": True, "actions": 5, "seconds": 1.0, "lower_bound": 4},
        {"task_id": "b", "repeat": 1, "success": True, "actions": 12, "seconds": 2.0, "lower_bound": 6},
    ]
    ref = {("a", 0): {"success": True, "actions": 5}, ("b", 0): {"success": True, "actions": 6},
           ("a", 1): {"success": True, "actions": 5}, ("b", 1): {"success": True, "actions": 6}}
    s = summarise(recs, ref)
    # completion per repeat: 0.5, 1.0 → mean 0.75, se = 0.25
    assert s["completion"] == pytest.approx(0.75) and s["completion_se"] == pytest.approx(0.25)
    # spl per repeat: (0.5 + 0)/2 = 0.25 and (1 + 0.5)/2 = 0.75 → 0.5
    assert s["spl"] == pytest.approx(0.5)
    # geometric: (0.4 + 0)/2 = 0.2 and (0.8 + 0.5)/2 = 0.65 → 0.425
    assert s["spl_geo"] == pytest.approx(0.425)
    assert s["actions"] == pytest.approx((20 + 8.5) / 2)


def test_format_table_aligns_columns_to_the_widest_cell():
    from lcom.model.metrics import format_table

    rows = [{"config": "vild/pouct/evidence", "episodes": 4, "completion": 1.0, "completion_se": 0.0},
            {"config": "a", "episodes": 300, "completion": 0.5, "completion_se": 0.01}]
    lines = format_table(rows).splitlines()
    assert len(lines) == 3
    ends = {line.index(tok) + len(tok) for line, tok in zip(lines, ("completion", "1.000±0.000", "0.500±0.010"))}
    assert len(ends) == 1  # right-aligned under its header
    assert all(line.index(tok) == lines[0].index("episodes") + len("episodes") - len(tok)
               for line, tok in zip(lines[1:], ("4", "300")))


# ---------------------------------------------------------------- mutation testing
def test_spl_needs_a_positive_reference_for_each_success_only():
    assert spl_terms([False, False], [5, 5], [None, 0]) == [0.0, 0.0]  # failures need no reference
    for bad in (None, 0, math.nan):
        with pytest.raises(ValueError, match="positive shortest-path length"):
            spl_terms([True], [3], [bad])
    assert spl_terms([True], [2], [5]) == [1.0]  # fewer actions than the reference: capped at 1
    with pytest.raises(ValueError):
        spl_terms([True, False], [1], [1, 1])  # lengths must match


def test_mean_se_of_none_and_of_one():
    m, se = mean_se([])
    assert math.isnan(m) and math.isnan(se)
    assert mean_se([3.5]) == (3.5, 0.0)
    assert mean_se([1.0, 3.0]) == (2.0, pytest.approx(1.0))  # sample std √2, / √2


def test_summary_of_one_repeat_is_across_episodes():
    recs = [
        {"task_id": "a", "success": True, "actions": 4, "seconds": 2.0, "lower_bound": 4},
        {"task_id": "b", "success": True, "actions": 8, "seconds": 4.0, "lower_bound": 2},
        {"task_id": "c", "success": False, "actions": 9, "seconds": 6.0, "lower_bound": 3},
    ]
    ref = {("a", 0): {"success": True, "actions": 2}, ("b", 0): {"success": False, "actions": 3}}
    s = summarise(recs, ref)
    assert (s["episodes"], s["repeats"], s["errors"]) == (3, 1, 0)
    assert s["completion"] == pytest.approx(2 / 3)
    assert s["completion_se"] == pytest.approx(math.sqrt((2 * (1 / 3) ** 2 + (2 / 3) ** 2) / 2 / 3))
    assert s["actions"] == pytest.approx(7.0) and s["seconds"] == pytest.approx(4.0)
    assert s["seconds_se"] == pytest.approx(math.sqrt(4.0 / 3))
    # geometric: 4/4, 2/8, 0 → 1.25 / 3
    assert s["spl_geo"] == pytest.approx(1.25 / 3)
    # perfect-sensor reference: a → 2/4; b's reference failed and c has none: left out (not zero)
    assert s["spl"] == pytest.approx(0.5) and s["spl_se"] == 0.0
    s = summarise(recs)  # no reference: no spl
    assert math.isnan(s["spl"])


def test_summary_over_repeats_leaves_out_errored_episodes_lengths():
    recs = [
        {"task_id": "a", "repeat": 0, "success": True, "actions": 4, "seconds": 1.0, "lower_bound": 4},
        {"task_id": "b", "repeat": 0, "success": False, "actions": 0, "seconds": 0.0, "lower_bound": 4,
         "error": "boom", "end": "error"},
        {"task_id": "a", "repeat": 1, "success": True, "actions": 8, "seconds": 3.0, "lower_bound": 4},
        {"task_id": "b", "repeat": 1, "success": True, "actions": 4, "seconds": 1.0, "lower_bound": 4},
    ]
    s = summarise(recs)
    assert (s["episodes"], s["repeats"], s["errors"]) == (4, 2, 1)
    assert s["completion"] == pytest.approx(0.75)
    assert s["actions"] == pytest.approx((4 + 6) / 2)  # repeat 0: only a's 4 actions; repeat 1: (8 + 4) / 2
    assert s["seconds"] == pytest.approx((1 + 2) / 2)


def test_format_table_marks_missing_numbers():
    from lcom.model.metrics import format_table

    out = format_table([{"config": "x", "episodes": 2, "completion": 0.5, "completion_se": 0.25,
                         "spl": math.nan, "actions": 3.0}])
    header, row = out.splitlines()
    assert header.split() == ["config", "episodes", "completion", "spl", "spl_geo", "actions", "seconds"]
    assert row.split() == ["x", "2", "0.500±0.250", "n/a", "3.000±0.000"]
