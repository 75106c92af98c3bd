"""lcom.tools.pictures: the belief replayed from a trace equals the run's, step by step; PNG strip and GIF."""

import json

import pytest

from lcom.run.app import run
from lcom.run.config import compose
from lcom.tools import pictures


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


# ----------------------------------------------------------------------------- by hand
import math  # noqa: E402
import shutil  # noqa: E402

import numpy as np  # noqa: E402

from lcom.tools.pictures import PictureError  # noqa: E402


@pytest.fixture(scope="module")
def one_run(tmp_path_factory):
    """One finished grid episode (8x8 room, 36 candidate cells) with its run_config.json."""
    d = tmp_path_factory.mktemp("run")
    run(compose(["env=grid", "detector=simulated", "planner=greedy", "tasks=1", "quiet=true", "spl_reference=false",
                 "env.width=8", "env.height=8", "env.n_tasks=1"]), output_dir=str(d))
    return d


def _copy(src, tmp_path):
    dst = tmp_path / "run"
    shutil.copytree(src, dst)
    return dst


def _rewrite(run_dir, fn):
    p = run_dir / "episodes.jsonl"
    recs = [json.loads(x) for x in p.read_text().splitlines()]
    p.write_text("".join(json.dumps(r) + "\n" for r in fn(recs)))


def test_load_names_what_is_missing(one_run, tmp_path):
    d = _copy(one_run, tmp_path)
    with pytest.raises(PictureError, match=r"no episode 'grid-0-000' \(repeat 1\) in .*; it has grid-0-000$"):
        pictures.replay(d, repeat=1)
    rec = json.loads((d / "episodes.jsonl").read_text().splitlines()[0])
    _rewrite(d, lambda rs: [{**rec, "task_id": f"t{i}"} for i in range(9)])
    with pytest.raises(PictureError, match=r"it has t0, t1, t2, t3, t4, t5, t6, t7 \.\.\.$"):
        pictures.replay(d, "nope")
    _rewrite(d, lambda rs: [{**rec, "task_id": f"t{i}"} for i in range(8)])
    with pytest.raises(PictureError, match=r"it has t0, t1, t2, t3, t4, t5, t6, t7$"):
        pictures.replay(d, "nope")
    _rewrite(d, lambda rs: [{**rec, "trace": []}])
    with pytest.raises(PictureError, match=r"episode 'grid-0-000' has no trace \(run with traces=true\)"):
        pictures.replay(d)
    _rewrite(d, lambda rs: [{**rec, "role": "perfect"}])  # only the SPL reference's episode: nothing to picture
    with pytest.raises(PictureError, match="holds no finished episode"):
        pictures.replay(d)
    _rewrite(d, lambda rs: [rec, {**rec, "task_id": "second"}])
    assert pictures.replay(d)["record"]["task_id"] == "grid-0-000"  # no --task: the first episode
    cfg = json.loads((d / "run_config.json").read_text())
    (d / "run_config.json").write_text(json.dumps({**cfg, "seed": 7}))
    with pytest.raises(PictureError, match="no longer makes task 'grid-0-000' from seed 7"):
        pictures.replay(d, "grid-0-000")


def _by_hand_trace(rec, grid):
    """Find(4,1) fails, a repeated Look, a Move, a Find(1,4) without a reward, a successful Find."""
    pose = next(s["pose"] for s in rec["trace"] if s["action"] == "Look")  # a pose that sees some cells
    look = {"pose": pose, "action": "Look", "z": None, "c": 0.5, "sigma": 1.0, "tpr": 0.5, "tnr": 0.918,
            "repeat": True, "reward": -1.0}
    return [{"pose": pose, "action": "Find(4,1)", "reward": -1000.0}, look, {"pose": pose, "action": "Move(N)"},
            {"pose": pose, "action": "Find(1,4)"}, {"pose": pose, "action": "Find(2,1)", "reward": 1000.0}]


def test_replay_zeroes_failed_finds_at_x_y_and_skips_uninformative_repeats(one_run, tmp_path):
    d = _copy(one_run, tmp_path)
    cfg = json.loads((d / "run_config.json").read_text())
    (d / "run_config.json").write_text(json.dumps({**cfg, "repeat_looks": "skip"}))
    rec = json.loads((d / "episodes.jsonl").read_text().splitlines()[0])
    rep0 = pictures.replay(d)
    grid = rep0["task"].grid
    n = int(grid.candidate_mask.sum())
    assert n == 36 and all(grid.candidate_mask[grid.flat(*c)] for c in [(4, 1), (1, 4), (2, 1)])
    look = next(s["pose"] for s in rec["trace"] if s["action"] == "Look")
    assert len(rep0["fan"].cells(tuple(look))) > 0
    _rewrite(d, lambda rs: [{**rec, "trace": _by_hand_trace(rec, grid)}])
    rep = pictures.replay(d)
    b = rep["beliefs"]
    assert len(b) == 6 and np.allclose(b[0][grid.candidate_mask], 1 / n) and not b[0][~grid.candidate_mask].any()
    assert b[1][grid.flat(4, 1)] == 0 and b[1][grid.flat(1, 4)] > 0  # Find(x=4, y=1), not (1, 4)
    assert np.allclose(b[1][grid.candidate_mask & (np.arange(grid.n_cells) != grid.flat(4, 1))], 1 / (n - 1))
    for later in b[2:]:  # a repeat that is not informative, a Move, a Find without a reward, a success: no change
        assert np.array_equal(later, b[1])
    assert rep["entropy_replayed"] == [round(math.log(n - 1), 6)] * 5
    assert rep["entropy_logged"] == [None] * 5
    # the same trace where repeats are informative (independent): the repeated Look updates the belief
    (d / "run_config.json").write_text(json.dumps({**cfg, "repeat_looks": "independent"}))
    again = pictures.replay(d)
    assert not np.allclose(again["beliefs"][2], b[1]) and np.array_equal(again["beliefs"][1], b[1])


def test_replay_starts_from_the_hint_prior(tmp_path, monkeypatch):
    from lcom.model.hints import Hint, hint_prior
    from lcom_plugins.environments.grid import GridEnvironment

    def hints(self, task):
        g = task.grid
        return [Hint("by the door", (g.flat(*task.target_cell), int(np.flatnonzero(g.candidate_mask)[0])))]

    monkeypatch.setattr(GridEnvironment, "hints", hints, raising=False)
    run(compose(["env=grid", "detector=simulated", "planner=greedy", "tasks=1", "quiet=true", "spl_reference=false",
                 "env.width=8", "env.height=8", "env.n_tasks=1", "hint_confidence=0.5"]), output_dir=str(tmp_path))
    rep = pictures.replay(tmp_path)
    g = rep["task"].grid
    assert np.allclose(rep["beliefs"][0], hint_prior(g, hints(None, rep["task"]), 0.5))
    assert rep["entropy_replayed"] == pytest.approx(rep["entropy_logged"], abs=1e-5)


def test_strip_steps_by_hand():
    def rep(n, looks=()):
        trace = [{"action": "Look", "z": [1, 1]} if i in looks else {"action": "Move(N)"} for i in range(n - 1)]
        return {"beliefs": [None] * n, "record": {"trace": trace}}

    assert pictures.strip_steps(rep(11), 4) == [0, 3, 7, 10]  # linspace(0, 10, 4) = 0, 3.3, 6.7, 10
    assert pictures.strip_steps(rep(11), 1) == [0]
    assert pictures.strip_steps(rep(11), 2) == [0, 10]
    assert pictures.strip_steps(rep(11, looks=(1, 5, 6)), 3) == [0, 2, 10]  # the first detections first
    # detections at trace steps 1, 5, 6 are frames 2, 6, 7; then linspace(0, 10, 6) = 0, 2, 4, ... adds 4
    assert pictures.strip_steps(rep(11, looks=(1, 5, 6)), 6) == [0, 2, 4, 6, 7, 10]
    assert pictures.strip_steps(rep(3), 8) == [0, 1, 2]


def test_draw_puts_the_belief_walls_furniture_fan_robot_detection_and_target_where_they_are(one_run):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from lcom.model.grid import FURNITURE, WALL

    rep = pictures.replay(one_run)
    task, fan, trace = rep["task"], rep["fan"], rep["record"]["trace"]
    g = task.grid
    i = next(k + 1 for k, s in enumerate(trace) if s["action"] == "Look" and s.get("z") is not None)
    fig, ax = plt.subplots()
    try:
        pictures._draw(ax, rep, i)
        assert ax.get_title() == f"t={i}: Look  c={trace[i - 1]['c']:.2f}"
        img, walls = ax.images
        b = rep["beliefs"][i].reshape(g.height, g.width)
        assert np.array_equal(img.get_array().mask, g.cells == WALL) and np.array_equal(img.get_array().data, b)
        assert img.get_clim() == (0, b.max()) and img.origin == "lower"
        assert np.array_equal(~walls.get_array().mask, g.cells == WALL) and walls.get_clim() == (0, 2)
        furniture, view, z, star = ax.collections
        fy, fx = np.nonzero(g.cells == FURNITURE)
        assert sorted(map(tuple, furniture.get_offsets().tolist())) == sorted(zip(fx.tolist(), fy.tolist()))
        pose = tuple(trace[min(i, len(trace) - 1)]["pose"])  # the pose after step i
        cells = sorted(g.unflat(int(c)) for c in fan.cells(pose))
        assert sorted(map(tuple, view.get_offsets().tolist())) == cells
        assert z.get_offsets().tolist() == [trace[i - 1]["z"]] and star.get_offsets().tolist() == [
            list(task.target_cell)]
        (arrow,) = ax.patches  # from 0.35 behind the robot's cell to 0.35 ahead, along its heading
        d = np.array([(0, 1), (1, 0), (0, -1), (-1, 0)][pose[2]])
        along = arrow.get_xy() @ d
        assert along.max() == pytest.approx(np.dot(pose[:2], d) + 0.35)
        assert along.min() == pytest.approx(np.dot(pose[:2], d) - 0.35)
        ax.clear()
        pictures._draw(ax, rep, 0)
        assert ax.get_title() == "t=0: start" and len(ax.collections) == 3  # no detection at the start
        assert np.array_equal(ax.images[0].get_array().data, rep["beliefs"][0].reshape(g.height, g.width))
        ax.clear()
        m = next(k + 1 for k, s in enumerate(trace) if s["action"].startswith("Move"))
        pictures._draw(ax, rep, m)
        assert ax.get_title() == f"t={m}: {trace[m - 1]['action']}" and len(ax.collections) == 3
    finally:
        plt.close(fig)


def test_write_makes_a_strip_of_the_chosen_steps_and_a_gif_of_every_step(one_run, tmp_path, monkeypatch):
    from matplotlib.figure import Figure
    from PIL import Image

    rep = pictures.replay(one_run)
    rep = {**rep, "beliefs": rep["beliefs"][:4], "record": {**rep["record"], "trace": rep["record"]["trace"][:3]}}
    titles = []
    save = Figure.savefig
    monkeypatch.setattr(Figure, "savefig", lambda fig, *a, **kw: (titles.append(
        (fig._suptitle.get_text() if fig._suptitle else None, len(fig.axes))), save(fig, *a, **kw))[1])
    paths = pictures.write(rep, tmp_path / "a" / "b", frames=3)
    assert paths == [tmp_path / "a" / "b" / "grid-0-000-r0.png", tmp_path / "a" / "b" / "grid-0-000-r0.gif"]
    rec = rep["record"]
    assert titles[0] == (f"grid-0-000: \"{rep['task'].language}\" — found in {rec['actions']} actions "
                         "(simulated, dynamic_both)", 3)
    with Image.open(paths[0]) as png:
        assert png.size == (round(1.9 * 3 * 110), round(2.3 * 110))  # 3 panels of 1.9 x 2.3 inches at 110 dpi
    with Image.open(paths[1]) as gif:
        assert gif.size == (256, 272) and gif.n_frames == len(rep["beliefs"])  # 3.2 x 3.4 inches at 80 dpi
        assert gif.info["duration"] == pytest.approx(1000 / 3, abs=10)  # 3 frames a second (GIF keeps 1/100 s)
    assert pictures.write({**rep, "record": {**rec, "repeat": 2}}, tmp_path / "c", frames=1, gif=False) == [
        tmp_path / "c" / "grid-0-000-r2.png"]
    assert sorted(p.name for p in (tmp_path / "c").iterdir()) == ["grid-0-000-r2.png"]
    failed = {**rec, "success": False, "end": "max_steps"}
    pictures.write({**rep, "record": failed}, tmp_path / "d", frames=1, gif=False)
    assert titles[-1][0].split(" — ")[1].startswith("max_steps in ")


def test_main_checks_the_replay_against_the_logged_entropy_and_writes_beside_the_run(one_run, tmp_path, capsys):
    d = _copy(one_run, tmp_path)
    assert pictures.main([str(d), "--frames", "0"]) == 2
    assert capsys.readouterr().err == "error: --frames 0: give at least 1\n"
    assert pictures.main([str(d), "--frames", "2", "--no-gif"]) == 0
    out = capsys.readouterr().out
    assert out == f"{d / 'pictures' / 'grid-0-000-r0.png'}\n" and (d / "pictures" / "grid-0-000-r0.png").exists()
    assert pictures.main([str(d), "--repeat", "3"]) == 2
    assert "(repeat 3)" in capsys.readouterr().err

    def tamper(rs, k, delta):
        t = [dict(s) for s in rs[0]["trace"]]
        t[k]["entropy"] += delta
        return [{**rs[0], "trace": t}]

    _rewrite(d, lambda rs: tamper(rs, 2, 2e-6))  # within the check's 1e-5
    assert pictures.main([str(d), "--no-gif", "--out", str(tmp_path / "p")]) == 0
    capsys.readouterr()
    _rewrite(d, lambda rs: tamper(rs, 2, 1e-3))
    assert pictures.main([str(d), "--no-gif", "--out", str(tmp_path / "q")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: the replayed belief differs from the run's from step 2 (entropy ")
    assert "was the run made by another version of lcom?" in err and not (tmp_path / "q").exists()


def test_a_folder_that_is_not_a_run_directory_is_described_as_the_users_folder(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    assert pictures.main([str(tmp_path / "empty")]) == 2
    err = capsys.readouterr().err
    assert err == (f"error: {tmp_path / 'empty'} is not a run directory of `python -m lcom`: it has no run_config.json "
                   "(a run writes run_config.json beside its episodes.jsonl): pass the folder a run wrote, its "
                   "hydra.run.dir\n")
    for job in ("0", "1"):  # a multirun folder: its jobs are named
        (tmp_path / "sweep" / job).mkdir(parents=True)
        (tmp_path / "sweep" / job / "run_config.json").write_text("{}")
    assert pictures.main([str(tmp_path / "sweep")]) == 2
    assert "it has no run_config.json; its subfolders 0, 1 are run directories: pass one of them" in \
        capsys.readouterr().err
    assert pictures.main([str(tmp_path / "nope")]) == 2
    assert capsys.readouterr().err == (f"error: {tmp_path / 'nope'} is not a folder; pass the run directory of a "
                                       "`python -m lcom` run\n")


def test_an_unreadable_line_is_named_not_skipped_silently(one_run, tmp_path, capsys):
    d = _copy(one_run, tmp_path)
    lines = (d / "episodes.jsonl").read_text().splitlines()
    (d / "episodes.jsonl").write_text("\n".join([lines[0][:50]] + lines) + "\n")
    capsys.readouterr()
    assert pictures.replay(d)["record"]["task_id"] == "grid-0-000"  # the readable episode still replays
    assert capsys.readouterr().err == f"warning: {d / 'episodes.jsonl'}: 1 unreadable line (line 1) left out\n"


# ----------------------------------------------------------------------------- several targets
@pytest.fixture(scope="module")
def two_run(tmp_path_factory):
    """A finished grid run of two targets (joint search, 2 tasks)."""
    d = tmp_path_factory.mktemp("two")
    run(compose(["env=grid", "detector=simulated", "planner=greedy", "tasks=2", "targets=2", "quiet=true",
                 "spl_reference=false"]), output_dir=str(d))
    return d


@pytest.mark.parametrize("extra", [["targets=2", "detector.profile=vild"], ["targets=2", "noise=static"],
                                   ["targets=3", "multi=sequential"]], ids=["evidence", "static", "three-sequential"])
def test_a_run_of_several_targets_replays_to_the_logged_entropy_at_every_step(tmp_path, extra):
    run(compose(["env=grid", "detector=simulated", "planner=greedy", "tasks=2", "quiet=true", "spl_reference=false",
                 *extra]), output_dir=str(tmp_path))
    recs = [json.loads(x) for x in (tmp_path / "episodes.jsonl").read_text().splitlines()]
    for rec in recs:
        rep = pictures.replay(tmp_path, rec["task_id"])
        n = rec["targets"]
        assert n == int(extra[0].split("=")[1])
        assert len(rep["targets"]) == n and all(b.shape == (n, rep["task"].grid.n_cells) for b in rep["beliefs"])
        assert len(rep["beliefs"]) == len(rep["found"]) == len(rec["trace"]) + 1
        assert rep["entropy_replayed"] == pytest.approx(rep["entropy_logged"], abs=1e-5)
        assert rep["found"][0] == [False] * n and rep["found"][-1] == rec["found"]
        assert [c for _, c in rep["targets"]] == [tuple(c) for _, c in rep["task"].pairs]


def _two_by_hand(two_run, tmp_path):
    """The first episode of ``two_run`` with a trace written by hand: a Look for both targets (target 1 seen at z),
    a wrong Find for target 1, a Look for target 1 only, a right Find for target 0."""
    d = _copy(two_run, tmp_path)
    rec = json.loads((d / "episodes.jsonl").read_text().splitlines()[0])
    rep = pictures.replay(d, rec["task_id"])
    fan, g = rep["fan"], rep["task"].grid
    pose = next(s["pose"] for s in rec["trace"] if s["action"] == "Look")
    view = [g.unflat(int(c)) for c in fan.cells(tuple(pose))]
    (_, c0), (_, c1) = rep["targets"]
    z = [list(c) for c in view if c not in (c0, c1)][0]
    wrong = [c for c in (g.unflat(int(i)) for i in np.flatnonzero(g.candidate_mask)) if c not in (c0, c1)][-1]
    trace = [
        {"pose": pose, "action": "Look", "z": [None, z], "c": [0.4, 1.7], "sigma": [1.0, 0.6], "tpr": [0.5, 0.7],
         "tnr": [0.918, 0.918], "repeat": [False, False], "targets": [0, 1], "reward": -1.0},
        {"pose": pose, "action": f"Find({wrong[0]},{wrong[1]})", "target": 1, "reward": -1000.0},
        {"pose": pose, "action": "Look", "z": [None], "c": [0.2], "sigma": [1.0], "tpr": [0.5], "tnr": [0.918],
         "repeat": [True], "targets": [1], "reward": -1.0},
        {"pose": pose, "action": f"Find({c0[0]},{c0[1]})", "target": 0, "reward": 1000.0},
    ]
    _rewrite(d, lambda rs: [{**rec, "trace": trace, "found": [True, False], "success": False, "end": "max_steps"}])
    return d, rec, trace, tuple(pose), tuple(z), wrong


def test_the_factored_replay_by_hand(two_run, tmp_path):
    from lcom.model.belief import Belief
    from lcom.model.noise import NoiseParams
    from lcom.model.observation_model import LCOM

    d, rec, trace, pose, z, wrong = _two_by_hand(two_run, tmp_path)
    cfg = json.loads((d / "run_config.json").read_text())
    (d / "run_config.json").write_text(json.dumps({**cfg, "repeat_looks": "skip"}))
    rep = pictures.replay(d, rec["task_id"])
    g = rep["task"].grid
    lcom = LCOM(_problem_of(d, rep))
    b0, b1 = Belief(g), Belief(g)
    b0.update(lcom.likelihood(pose, None, NoiseParams(1.0, 0.5, 0.918)))
    b1.update(lcom.likelihood(pose, z, NoiseParams(0.6, 0.7, 0.918)))
    f = rep["beliefs"]
    assert np.allclose(f[1][0], b0.probs) and np.allclose(f[1][1], b1.probs)
    b1.zero(wrong)  # the wrong Find was declared for target 1: its belief only
    assert np.allclose(f[2][0], b0.probs) and np.allclose(f[2][1], b1.probs) and f[2][1][g.flat(*wrong)] == 0
    assert np.array_equal(f[3], f[2])  # a repeated Look that is not informative (repeat_looks=skip)
    (_, c0), _ = rep["targets"]
    b1.zero(c0)  # target 0 found at c0: no other target is there
    assert np.allclose(f[4][0], b0.probs) and np.allclose(f[4][1], b1.probs)
    assert rep["found"] == [[False, False]] * 4 + [[True, False]]
    # the joint entropy is the sum over the unfound targets: both, then target 1 alone
    assert rep["entropy_replayed"][:3] == pytest.approx([_h(f[k][0]) + _h(f[k][1]) for k in (1, 2, 3)], abs=1e-6)
    assert rep["entropy_replayed"][3] == pytest.approx(_h(f[4][1]), abs=1e-6)


def _h(p):
    p = p[p > 0]
    return float(-(p * np.log(p)).sum())


def _problem_of(run_dir, rep):
    from omegaconf import OmegaConf

    from lcom.run.factory import build_search

    cfg = OmegaConf.create(json.loads((run_dir / "run_config.json").read_text()))
    search = build_search(cfg, env=False, detector=False, planner=False)
    return search.problem(rep["task"].grid)


def test_draw_gives_each_target_its_own_panel_belief_detection_cell_and_found_marker(two_run, tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    d, rec, trace, pose, z, wrong = _two_by_hand(two_run, tmp_path)
    rep = pictures.replay(d, rec["task_id"])
    g = rep["task"].grid
    (e0, c0), (e1, c1) = rep["targets"]
    fig, ax = plt.subplots()
    try:
        with pytest.raises(ValueError, match="one target a panel: pass k"):
            pictures._draw(ax, rep, 1)
        for k, (expr, cell) in enumerate(rep["targets"]):
            ax.clear()
            pictures._draw(ax, rep, 1, k)  # after the Look for both: target 1 was seen at z, target 0 not
            assert np.array_equal(ax.images[0].get_array().data, rep["beliefs"][1][k].reshape(g.height, g.width))
            star = ax.collections[-1]
            assert star.get_offsets().tolist() == [list(cell)]
            assert [t.get_text() for t in ax.texts] == ["unfound"] and ax.get_ylabel() == expr
            assert len(ax.collections) == (4 if k == 1 else 3)  # a cross for target 1's detection only
            if k == 1:
                assert ax.collections[2].get_offsets().tolist() == [list(z)]
            assert ax.get_title() == f"t=1: Look  c={(0.4, 1.7)[k]:.2f}"
        ax.clear()
        pictures._draw(ax, rep, 3, 0)  # the second Look was for target 1 only: no c for target 0
        assert ax.get_title() == "t=3: Look" and len(ax.collections) == 3
        ax.clear()
        pictures._draw(ax, rep, 4, 0)  # target 0 found: a green star and "found"
        assert [t.get_text() for t in ax.texts] == ["found"]
        assert matplotlib.colors.to_hex(ax.collections[-1].get_facecolor()[0]) == "#22ee22"
        ax.clear()
        pictures._draw(ax, rep, 4, 1)
        assert [t.get_text() for t in ax.texts] == ["unfound"]
        assert matplotlib.colors.to_hex(ax.collections[-1].get_facecolor()[0]) == "#ffffff"
    finally:
        plt.close(fig)


def _found_green(img) -> np.ndarray:
    """Pixels of the found marker's green #22ee22 (the star's fill, the "found" label); a GIF's palette may move it
    a little, the detection cross's #00ff00 stays outside."""
    d = np.abs(np.asarray(img, int) - (0x22, 0xEE, 0x22))
    return (d[..., 0] < 15) & (d[..., 1] < 10) & (d[..., 2] < 15)


def test_write_draws_a_row_per_target_in_the_png_and_side_by_side_panels_in_the_gif(two_run, tmp_path):
    from PIL import Image

    d, rec, trace, pose, z, wrong = _two_by_hand(two_run, tmp_path)
    rep = pictures.replay(d, rec["task_id"])
    png, gif = pictures.write(rep, tmp_path / "out", frames=3)
    assert png.name == f"{rec['task_id']}-r0.png" and gif.name == f"{rec['task_id']}-r0.gif"
    with Image.open(png) as im:
        assert im.size == (round(1.9 * 3 * 110), round(2.3 * 2 * 110))  # 3 steps x 2 targets of 1.9 x 2.3 in
        a = np.asarray(im.convert("RGB"))
    with Image.open(gif) as im:
        assert im.size == (2 * 256, 272) and im.n_frames == len(rep["beliefs"]) == 5  # 3.2 x 3.4 in a target
        gifs = []
        for k in range(im.n_frames):
            im.seek(k)
            gifs.append(np.asarray(im.convert("RGB")))
    # target 0 (the top row, the left panel) is found at the last step, target 1 never: the found marker's
    # green lies in the top row's last panel and in the GIF's last frame's left half only
    green = _found_green(a)
    h, third, w = a.shape[0] // 2, a.shape[1] // 3, gifs[0].shape[1] // 2
    assert green[:h, 2 * third:].sum() > 20 and green[:h, :2 * third].sum() == 0 and green[h:].sum() == 0
    assert _found_green(gifs[-1])[:, :w].sum() > 5 and _found_green(gifs[-1])[:, w:].sum() == 0
    assert not any(_found_green(g).any() for g in gifs[:-1])
    # the same episode with target 1 made a copy of target 0 (belief, cell, found): its lower row is found too
    twin = {**rep, "targets": [rep["targets"][0]] * 2, "beliefs": [np.stack([b[0], b[0]]) for b in rep["beliefs"]],
            "found": [[f[0], f[0]] for f in rep["found"]]}
    png2, gif2 = pictures.write(twin, tmp_path / "twin", frames=3)
    with Image.open(png2) as im:
        b = _found_green(im.convert("RGB"))
    with Image.open(gif2) as im:
        im.seek(im.n_frames - 1)
        t = _found_green(im.convert("RGB"))
    assert b[h:, 2 * third:].sum() > 20 and t[:, w:].sum() > 5


@pytest.mark.parametrize("extra", [[], ["detector.profile=vild", "noise=evidence"]])
def test_a_3d_search_is_replayed_over_voxels_and_drawn_as_its_marginal(tmp_path, extra):
    out = tmp_path / "run3d"
    run(compose(["env=grid", "env.dims=3", "detector=simulated", "planner=greedy", "tasks=1", "seed=3",
                 "quiet=true", *extra]), output_dir=str(out))
    rep = pictures.replay(out)
    rec = rep["record"]
    assert rec["dims"] == 3 and rep["dims"] == 3
    # the replay over voxels is the run's belief: the same entropy after every step
    assert len(rep["entropy_logged"]) == len(rec["trace"]) and rep["entropy_replayed"]
    assert np.allclose(rep["entropy_replayed"], rep["entropy_logged"], atol=1e-5)
    g = rep["task"].grid
    assert all(b.shape == (g.n_cells,) and b.sum() == pytest.approx(1.0) for b in rep["beliefs"])
    # a panel's view footprint is the cells under the pose's visible voxels
    pose = tuple(rec["trace"][0]["pose"])
    cells = rep["fan"].cells(pose)
    assert cells.size and cells.max() < g.n_cells and len(set(cells.tolist())) == cells.size
    paths = pictures.write(rep, tmp_path / "pics", frames=4, gif=False)
    assert [p.suffix for p in paths] == [".png"] and paths[0].stat().st_size > 1000


def test_a_task_past_the_suites_default_count_is_replayed(tmp_path):
    """A run with tasks=N beyond the grid suite's default 30 replays its own tasks, not the default suite's."""
    run(compose(["env=grid", "detector=simulated", "planner=greedy", "tasks=32", "quiet=true", "spl_reference=false",
                 "traces=true"]), output_dir=str(tmp_path))
    rep = pictures.replay(tmp_path, "grid-0-031")
    assert rep["task"].task_id == "grid-0-031"
    assert rep["entropy_replayed"] == pytest.approx(rep["entropy_logged"], abs=1e-5)
