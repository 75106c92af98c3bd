"""benchmarks/mutation_score.py's arithmetic: the per-module estimate, the stratified share, --combine."""

import importlib.util
import json
import math
from pathlib import Path

import pytest

_PATH = Path(__file__).resolve().parents[1] / "benchmarks" / "mutation_score.py"
_spec = importlib.util.spec_from_file_location("mutation_score", _PATH)
ms = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(ms)


def test_estimate_is_the_share_with_a_finite_population_corrected_binomial_se():
    p, se = ms.estimate(8, 10, 110)
    assert p == 0.8 and se == pytest.approx(math.sqrt(0.8 * 0.2 / 10 * (100 / 109)))
    assert ms.estimate(5, 10, 10) == (0.5, 0.0)  # every mutant tested: no sampling error
    assert math.isnan(ms.estimate(0, 0, 0)[0])


def test_stratified_weights_each_module_by_its_mutants_and_skips_empty_ones():
    rows = [{"killed": 9, "mutants": 10, "population": 100}, {"killed": 1, "mutants": 2, "population": 2},
            {"killed": 0, "mutants": 0, "population": 0}]
    share, se, pop = ms.stratified(rows)
    assert pop == 102 and share == pytest.approx((100 * 0.9 + 2 * 0.5) / 102)
    assert se == pytest.approx(100 / 102 * ms.estimate(9, 10, 100)[1])  # the second stratum was tested in full


def test_combine_takes_each_modules_latest_result(tmp_path, capsys):
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    a.write_text(json.dumps({"modules": [{"module": "x", "killed": 1, "mutants": 4, "population": 4},
                                         {"module": "y", "killed": 3, "mutants": 4}]}))
    b.write_text(json.dumps({"modules": [{"module": "x", "killed": 4, "mutants": 4, "population": 4}]}))
    assert ms.combine([str(a), str(b)]) == 0
    out = capsys.readouterr().out
    assert "lcom/ (2 modules, 8 mutants): 87.5 % ± 0.0 killed" in out  # x from b (4/4), y from a (3/4)
    assert "b.json" in out.splitlines()[1] and "a.json" in out.splitlines()[2]


def test_every_mapped_module_and_test_file_exists_under_the_current_layout():
    root = _PATH.parents[1]
    for module in ms.CORE + list(ms.TESTS):
        assert (root / "lcom" / f"{module}.py").is_file(), module
        tests = ms.tests_for(module)
        assert tests[-1] == "tests/model/test_mutations.py"
        assert all((root / t).is_file() for t in tests), (module, tests)
    assert ms.tests_for("model/belief")[0] == "tests/model/test_belief.py"
    every = ms.modules_of_the_core()
    assert "model/belief" in every and "api" in every and "stats" not in every  # lcom/stats.py is a shim
