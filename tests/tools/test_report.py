"""lcom.tools.report: per-run means and paired differences, against hand-made runs."""

import json

import pytest

from lcom.tools import report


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


def write_episodes(path, noise, episodes, planner="greedy", ref_success=None):
    """A run folder from (task_id, success, actions) triples; the perfect reference takes 5 actions and
    succeeds unless ``ref_success`` says otherwise for that task."""
    path.mkdir(parents=True)
    with (path / "episodes.jsonl").open("w") as f:
        for task, s, a in episodes:
            base = {"task_id": task, "repeat": 0, "env": "grid", "detector": "simulated", "planner": planner,
                    "noise": noise, "lower_bound": 4}
            f.write(json.dumps({**base, "role": "main", "success": s, "actions": a, "seconds": 0.1}) + "\n")
            ok = True if ref_success is None else ref_success.get(task, True)
            f.write(json.dumps({**base, "role": "perfect", "success": ok, "actions": 5, "seconds": 0.1}) + "\n")
    return path


def table_rows(text):
    return [[c.strip() for c in line.strip("|").split("|")] for line in text.splitlines()[2:]]


def test_an_explicit_baseline_pairs_every_run_against_it(tmp_path, capsys):
    a = write_episodes(tmp_path / "a", "static", [("t0", True, 10), ("t1", False, 100)])
    write_episodes(tmp_path / "runs" / "0", "evidence", [("t0", True, 5), ("t1", True, 40)])
    write_episodes(tmp_path / "runs" / "1", "calibrated", [("t0", True, 10), ("t1", True, 20)])
    csv_path = tmp_path / "t.csv"
    assert report.main([str(tmp_path / "runs"), "--baseline", str(a), "--csv", str(csv_path)]) == 0
    rows = table_rows(capsys.readouterr().out)
    assert [r[0].split(" ")[0] for r in rows] == ["simulated/greedy/evidence", "simulated/greedy/calibrated"]
    assert all(r[8] == "simulated/greedy/static (2 pairs)" for r in rows)
    # Δ actions by hand: evidence (5 − 10, 40 − 100) → −32.5; calibrated (0, −80) → −40
    assert rows[0][12].startswith("-32.500") and rows[1][12].startswith("-40.000")
    import csv

    table = {r["run"].split(" ")[0]: r for r in csv.DictReader(csv_path.open())}
    assert {k: float(r["d_actions"]) for k, r in table.items()} == {"simulated/greedy/evidence": -32.5,
                                                                     "simulated/greedy/calibrated": -40.0}
    ev = table["simulated/greedy/evidence"]
    assert ev["episodes"] == "2" and float(ev["actions"]) == 22.5 and float(ev["actions_se"]) == pytest.approx(17.5)
    assert ev["vs"] == "simulated/greedy/static (2 pairs)"


def test_the_default_baseline_is_the_static_run_of_the_same_detector_and_planner(tmp_path):
    write_episodes(tmp_path / "runs" / "0", "static", [("t0", True, 10)], planner="greedy")
    write_episodes(tmp_path / "runs" / "1", "static", [("t0", True, 30)], planner="pouct")
    write_episodes(tmp_path / "runs" / "2", "evidence", [("t0", True, 6)], planner="greedy")
    write_episodes(tmp_path / "runs" / "3", "evidence", [("t0", True, 20)], planner="pouct")
    rows = {r["run"].split(" ")[0]: r for r in report.rows(report.find_runs([str(tmp_path / "runs")]))}
    assert rows["simulated/greedy/evidence"]["vs"].startswith("simulated/greedy/static")
    assert rows["simulated/greedy/evidence"]["d_actions"] == -4
    assert rows["simulated/pouct/evidence"]["vs"].startswith("simulated/pouct/static")
    assert rows["simulated/pouct/evidence"]["d_actions"] == -10
    assert rows["simulated/greedy/static"]["vs"] is None  # a static run has no baseline of its own


def test_only_the_episodes_both_runs_finished_are_paired_and_a_failed_reference_drops_spl(tmp_path):
    a = report.load_run(write_episodes(tmp_path / "a", "static", [("t0", True, 10), ("t1", True, 10), ("t2", True, 8)],
                                       ref_success={"t1": False}) / "episodes.jsonl")
    b = report.load_run(write_episodes(tmp_path / "b", "evidence", [("t0", True, 5), ("t1", True, 20)])
                        / "episodes.jsonl")
    d = report.paired(b, a)
    assert d["pairs"] == 2  # t2 only in a
    assert d["actions"] == pytest.approx(((5 - 10) + (20 - 10)) / 2)
    # SPL: a's reference for t1 failed (no l_i there): only t0 pairs, S·l/max(p, l) = 5/5 − 5/10
    assert d["spl"] == pytest.approx(0.5)


def test_every_table_row_has_the_headers_cells_and_several_folders_or_a_file_are_read(tmp_path):
    a = write_episodes(tmp_path / "a", "static", [("t0", True, 10), ("t1", False, 100)])
    b = write_episodes(tmp_path / "b", "evidence", [("t0", True, 5), ("t1", True, 40)])
    runs = report.find_runs([str(a), str(b / "episodes.jsonl")])
    assert [r["meta"]["noise"] for r in runs] == ["static", "evidence"]
    text = report.report(runs)
    rows = table_rows(text)
    assert all(len(r) == len(report.HEADER) for r in rows)
    static, evidence = rows
    assert static[1] == "2" and static[2] == "0.500 ± 0.500" and static[8:] == ["–"] * 5
    assert static[3] == "0.250 ± 0.250"  # SPL: (5/10 + 0) / 2, with the perfect-sensor references
    assert evidence[2] == "1.000 ± 0.000" and evidence[8] == "simulated/greedy/static (2 pairs)"
    c = write_episodes(tmp_path / "c", "dynamic_sigma", [("t0", True, 10)], ref_success={"t0": False})
    (c / "run_config.json").write_text(json.dumps({"detector": {"calibration": {"static": {"tpr": 0.6}}}}))
    no_ref = table_rows(report.report(report.find_runs([str(c)])))[0]
    assert no_ref[3] == "–" and no_ref[7] == "0.600/?/?"  # no SPL without a reference; a missing statistic


def test_a_simulated_sensor_imitating_a_detector_reports_that_detectors_statistics(tmp_path):
    from lcom.run.config import detector_calibration

    a = write_episodes(tmp_path / "a", "evidence", [("t0", True, 10)])
    (a / "run_config.json").write_text(json.dumps({"detector": {"name": "simulated", "profile": "vild"}}))
    st = report.load_run(a / "episodes.jsonl")["detector_stats"]
    want = detector_calibration("vild")["static"]
    assert st == {k: float(want[k]) for k in ("tpr", "tnr", "sigma")}


def test_the_plot_shows_completion_and_spl_on_a_unit_axis_and_the_csv_names_every_se(tmp_path, monkeypatch):
    import csv

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    write_run(tmp_path / "runs" / "0", "static", [True, False], [10, 100])
    write_run(tmp_path / "runs" / "1", "evidence", [True, True], [5, 40])
    seen = {}
    monkeypatch.setattr(plt.Figure, "savefig", lambda fig, path, **kw: seen.update(fig=fig, path=path))
    monkeypatch.setattr(plt, "close", lambda fig=None: None)
    assert report.main([str(tmp_path / "runs"), "--plot", str(tmp_path / "b.png")]) == 0
    fig = seen["fig"]
    (ax1, ax2) = fig.axes
    assert ax1.get_title() == "task completion" and ax2.get_title() == "SPL"
    assert ax1.get_ylim() == (0.0, 1.0) and ax2.get_ylim() == (0.0, 1.0)
    assert [round(p.get_height(), 6) for p in ax1.patches] == [0.5, 1.0]
    assert tuple(fig.get_size_inches()) == (6.0, 3.8)  # two runs: the minimum width
    out = tmp_path / "t.csv"
    assert report.main([str(tmp_path / "runs"), "--csv", str(out)]) == 0
    header = next(csv.reader(out.open()))
    assert "d_completion_se" in header and "d_spl_se" in header and "completion_se" in header


def test_help_describes_the_module(capsys):
    with pytest.raises(SystemExit):
        report.main(["--help"])
    first = report.__doc__.split("\n\n")[0]
    assert " ".join(first.split())[:40] in " ".join(capsys.readouterr().out.split())


@pytest.mark.parametrize("option", ["--plot", "--csv", "--markdown"])
@pytest.mark.parametrize("where", ["/proc/x.out", "/nonexistent/dir/x.out", "__DIR__"])
def test_an_output_that_cannot_be_written_is_one_line_before_any_run_is_read(tmp_path, capsys, monkeypatch,
                                                                                option, where):
    run = write_run(tmp_path / "a", "static", [True], [10])
    where = str(tmp_path) if where == "__DIR__" else where
    read = []
    monkeypatch.setattr(report, "find_runs", lambda dirs: read.append(dirs) or [])
    assert report.main([str(run), option, where]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1 and err.startswith(f"error: {option} {where}") and read == []


def test_a_write_that_fails_after_the_check_is_still_one_line(tmp_path, capsys, monkeypatch):
    run = write_run(tmp_path / "a", "static", [True], [10])

    def full(*a, **k):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(report, "plot", full)
    assert report.main([str(run), "--plot", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err
    assert err == f"error: --plot {tmp_path / 'x.png'}: cannot write (No space left on device)\n"


def test_the_command_with_an_unwritable_plot_exits_2_in_one_line(tmp_path):
    import subprocess
    import sys

    run = write_run(tmp_path / "a", "static", [True], [10])
    for option in ("--plot", "--csv"):
        r = subprocess.run([sys.executable, "-m", "lcom.report", str(run), option, "/proc/x.png"],
                           capture_output=True, text=True, timeout=120)
        assert r.returncode == 2 and "Traceback" not in r.stderr
        assert r.stderr.strip().splitlines() == [f"error: {option} /proc/x.png: cannot write in /proc "
                                                 "(No such file or directory); give another path"]


def test_unreadable_lines_are_named_not_skipped_silently(tmp_path, capsys):
    run = write_run(tmp_path / "a", "static", [True, False], [10, 20])  # its last line is torn
    lines = (run / "episodes.jsonl").read_text().split("\n")
    lines[1] = lines[1][:30]  # and a middle one cut
    (run / "episodes.jsonl").write_text("\n".join(lines))
    assert report.main([str(run)]) == 0
    out, err = capsys.readouterr()
    # the cut line is named; the unterminated last one is not (a run may still be writing it)
    assert err == (f"warning: {run / 'episodes.jsonl'}: 1 unreadable line (line 2) left out; a rerun of "
                   "`python -m lcom` in that directory moves it to episodes.corrupt.jsonl and reruns its episode\n")
    assert "| 2 |" in out  # both main episodes are still there (the cut line was a reference's)


def test_a_missing_folder_is_named(tmp_path, capsys):
    assert report.main([str(tmp_path / "nope")]) == 2
    assert capsys.readouterr().err == f"error: {tmp_path / 'nope'} does not exist; pass a run directory of " \
                                      "`python -m lcom` (or a multirun folder)\n"


def test_runs_of_several_targets_are_labelled_with_their_count_and_mode(tmp_path):
    def several(path, multi):
        write_episodes(path, "evidence", [("t0", True, 10), ("t1", False, 30)])
        lines = [json.loads(x) for x in (path / "episodes.jsonl").read_text().splitlines()]
        (path / "episodes.jsonl").write_text("".join(json.dumps({**r, "targets": 2}) + "\n" for r in lines))
        (path / "run_config.json").write_text(json.dumps({"multi": multi, "targets": 2}))
        return report.load_run(path / "episodes.jsonl")

    joint, seq = several(tmp_path / "j", "joint"), several(tmp_path / "s", "sequential")
    one = report.load_run(write_episodes(tmp_path / "one", "evidence", [("t0", True, 10)]) / "episodes.jsonl")
    assert report.label(joint) == "simulated/greedy/evidence/2 targets joint"
    assert report.label(seq) == "simulated/greedy/evidence/2 targets sequential"
    assert report.label(one) == "simulated/greedy/evidence"


def test_paper_puts_the_seed_papers_numbers_beside_the_runs_it_reported(tmp_path, capsys):
    runs = []
    for i, (det, noise) in enumerate((("hu", "static"), ("hu", "dynamic_tpr"), ("vild", "dynamic_tnr"),
                                      ("vild", "evidence"), ("simulated", "static"))):
        p = write_run(tmp_path / "runs" / str(i), noise, [True, False], [10, 20])
        text = (p / "episodes.jsonl").read_text().replace('"detector": "simulated"', f'"detector": "{det}"')
        (p / "episodes.jsonl").write_text(text)
        runs.append(p)
    assert report.main([str(tmp_path / "runs"), "--paper"]) == 0
    lines = [x for x in capsys.readouterr().out.splitlines() if x.startswith("| ")]
    assert lines[0].endswith("| paper (AI2-THOR) completion / SPL |")
    cells = {x.split(" | ")[0][2:].split(" (")[0]: x.rsplit(" | ", 1)[1].rstrip(" |") for x in lines[1:]}
    assert cells == {"hu/greedy/static": "0.460 / 0.300", "hu/greedy/dynamic_tpr": "0.660 / 0.450",
                     "vild/greedy/dynamic_tnr": "0.578 / 0.340", "vild/greedy/evidence": "–",
                     "simulated/greedy/static": "–"}
    assert report.main([str(tmp_path / "runs")]) == 0
    assert "AI2-THOR" not in capsys.readouterr().out  # only when asked
