import math

import pytest

from lcom.metrics import mean_se, spl_terms, summarise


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
    from lcom.metrics import format_table

    rows = [{"config": "vild/pouct/evidence", "episodes": 4, "completion": 1.0, "completion_se": 0.0},
            {"config": "a", "episodes": 300, "completion": 0.5, "completion_se": 0.01}]
    lines = format_table(rows).splitlines()
    assert len(lines) == 3
    ends = {line.index(tok) + len(tok) for line, tok in zip(lines, ("completion", "1.000±0.000", "0.500±0.010"))}
    assert len(ends) == 1  # right-aligned under its header
    assert all(line.index(tok) == lines[0].index("episodes") + len("episodes") - len(tok)
               for line, tok in zip(lines[1:], ("4", "300")))
