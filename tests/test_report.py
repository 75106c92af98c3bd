"""lcom.report: per-run means and paired differences, against hand-made runs."""

import json

import pytest

from lcom import report


def write_run(path, noise, successes, actions, lower=4):
    path.mkdir(parents=True)
    with (path / "episodes.jsonl").open("w") as f:
        for i, (s, a) in enumerate(zip(successes, actions)):
            base = {"task_id": f"t{i}", "repeat": 0, "env": "grid", "detector": "simulated", "planner": "greedy",
                    "noise": noise, "lower_bound": lower}
            f.write(json.dumps({**base, "role": "main", "success": s, "actions": a, "seconds": 0.1}) + "\n")
            f.write(json.dumps({**base, "role": "perfect", "success": True, "actions": 5, "seconds": 0.1}) + "\n")
        f.write('{"task_id": "torn", "ro')  # a torn last line is not an episode
    return path


def test_paired_differences_by_hand(tmp_path):
    a = report.load_run(write_run(tmp_path / "a", "static", [True, False, True], [10, 100, 20]) / "episodes.jsonl")
    b = report.load_run(write_run(tmp_path / "b", "evidence", [True, True, True], [5, 40, 20]) / "episodes.jsonl")
    d = report.paired(b, a)
    assert d["pairs"] == 3
    assert d["completion"] == pytest.approx(1 / 3)
    assert d["actions"] == pytest.approx((-5 - 60 + 0) / 3)
    # SE of the differences (-5, -60, 0): sample sd / √3
    m = -65 / 3
    sd = (((-5 - m) ** 2 + (-60 - m) ** 2 + (0 - m) ** 2) / 2) ** 0.5
    assert d["actions_se"] == pytest.approx(sd / 3**0.5)
    # SPL terms: l = 5 (perfect), S·l/max(p, l): static (0.5, 0, 0.25), evidence (1, 5/40, 0.25)
    assert d["spl"] == pytest.approx(((1 - 0.5) + (5 / 40) + 0) / 3)
    table = report.report([a, b])
    assert "simulated/greedy/evidence" in table and "(3 pairs)" in table


def test_report_errors(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    assert report.main([str(tmp_path / "empty")]) == 2
    assert "no episodes.jsonl" in capsys.readouterr().err


def test_main_writes_markdown_and_plot(tmp_path, capsys):
    write_run(tmp_path / "runs" / "0", "static", [True, False], [10, 100])
    write_run(tmp_path / "runs" / "1", "evidence", [True, True], [5, 40])
    md, png = tmp_path / "t.md", tmp_path / "bars.png"
    assert report.main([str(tmp_path / "runs"), "--markdown", str(md), "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    assert out == md.read_text() and "(2 pairs)" in out  # the multirun folder: both runs, paired by default
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_csv_has_the_tables_numbers_and_the_detector_statistics(tmp_path):
    import csv

    a = write_run(tmp_path / "runs" / "0", "static", [True, False], [10, 100])
    write_run(tmp_path / "runs" / "1", "evidence", [True, True], [5, 40])
    (a / "run_config.json").write_text(json.dumps({"detector": {"name": "simulated", "profile": None,
                                                                "calibration": {"static": {"tpr": 0.6, "tnr": 0.9,
                                                                                           "sigma": 0.8}}}}))
    out = tmp_path / "t.csv"
    assert report.main([str(tmp_path / "runs"), "--csv", str(out)]) == 0
    rows = {r["run"].split(" ")[0]: r for r in csv.DictReader(out.open())}
    st, ev = rows["simulated/greedy/static"], rows["simulated/greedy/evidence"]
    assert (float(st["detector_tpr"]), float(st["detector_tnr"]), float(st["detector_sigma"])) == (0.6, 0.9, 0.8)
    assert ev["detector_tpr"] == ""  # no run_config.json beside that run
    assert float(st["completion"]) == 0.5 and float(ev["completion"]) == 1.0
    assert float(ev["d_completion"]) == pytest.approx(0.5) and float(ev["d_actions"]) == pytest.approx(-32.5)
    assert float(st["seconds"]) == pytest.approx(0.1)
    assert "0.600/0.900/0.800" in report.report(report.find_runs([str(tmp_path / "runs")]))


def test_a_multiruns_jobs_are_listed_in_numeric_order(tmp_path):
    """Job folders 0, 2, 10 (Hydra's numbering) come in that order, not as strings sort (0, 10, 2)."""
    noises = {0: "static", 2: "dynamic_sigma", 10: "evidence"}
    for job, noise in noises.items():
        write_run(tmp_path / "runs" / str(job), noise, [True], [10])
    runs = report.find_runs([str(tmp_path / "runs")])
    assert [r["meta"]["noise"] for r in runs] == ["static", "dynamic_sigma", "evidence"]
