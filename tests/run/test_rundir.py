"""The run directory (lcom.run.rundir): one writer, unreadable lines moved aside, nothing deleted."""

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time

import pytest

from lcom.run.rundir import (
    CORRUPT,
    LOCK,
    RunDirError,
    RunLock,
    move_aside,
    read_episodes,
    repair_episodes,
    resume_note,
    write_atomic,
)

ARGS = ["env=grid", "detector=simulated", "planner=greedy", "quiet=true"]


def _cmd(out, *extra):
    return [sys.executable, "-m", "lcom", *ARGS, *extra, f"hydra.run.dir={out}"]


def _keys(path):
    return [(r["role"], r["task_id"], r["repeat"]) for r in map(json.loads, path.read_text().splitlines())]


def _rec(task, role="main", repeat=0, **kw):
    return json.dumps({"role": role, "task_id": task, "repeat": repeat, **kw})


# ------------------------------------------------------------------------------------------ reading, repair


def test_read_episodes_keys_by_role_task_repeat_and_reports_unreadable_lines(tmp_path):
    assert read_episodes(tmp_path / "none.jsonl") == {}
    p = tmp_path / "episodes.jsonl"
    p.write_text("\n".join([_rec("a", n=1), _rec("a", "perfect"), "", "   ", _rec("a", repeat=1), _rec("a", n=2),
                            '{"role": "main"}', "[1, 2]", '{"role": "main", "task_id": "b", "rep']))
    bad = []
    done = read_episodes(p, bad)
    assert set(done) == {("main", "a", 0), ("perfect", "a", 0), ("main", "a", 1)}
    assert done[("main", "a", 0)]["n"] == 2  # a later line of the same episode wins
    # no key, not an object (line numbers from 1; blank lines are not bad, nor the unterminated last line:
    # a run may be writing it)
    assert bad == [7, 8]


@pytest.mark.parametrize("before, after, moved", [
    (b"", b"", b""),
    (b'{"role": "m", "task_id": "a", "repeat": 0}\n', None, b""),  # clean: untouched
    # a torn last line (no newline) that does not parse: moved
    (b'{"role": "m", "task_id": "a", "repeat": 0}\n{"ro', b'{"role": "m", "task_id": "a", "repeat": 0}\n', b'{"ro\n'),
    (b'{"ro', b"", b'{"ro\n'),
    # a whole last line whose newline was not written yet: kept, newline added
    (b'{"role": "m", "task_id": "a", "repeat": 0}', b'{"role": "m", "task_id": "a", "repeat": 0}\n', b""),
    # a middle line cut, blank lines, a line cut inside a UTF-8 character
    (b'{"role": "m", "task_id": "a", "repeat": 0}\n{"role": "m", "ta\n\n{"role": "m", "task_id": "b", "repeat": 0}\n',
     b'{"role": "m", "task_id": "a", "repeat": 0}\n{"role": "m", "task_id": "b", "repeat": 0}\n', b'{"role": "m", "ta\n'),
    ('{"role": "m", "task_id": "é", "repeat": 0}\n'.encode()[:-5] + b"\n", b"",
     '{"role": "m", "task_id": "é", "repeat": 0}\n'.encode()[:-5] + b"\n"),
])
def test_repair_moves_exactly_the_unreadable_lines_to_the_corrupt_file(tmp_path, before, after, moved):
    p = tmp_path / "episodes.jsonl"
    p.write_bytes(before)
    ino = p.stat().st_ino
    notes = []
    n = repair_episodes(p, notes.append)
    assert p.read_bytes() == (before if after is None else after)
    corrupt = tmp_path / CORRUPT
    assert (corrupt.read_bytes() if corrupt.exists() else b"") == moved
    assert n == moved.count(b"\n") == len(notes)
    if after is None:
        assert p.stat().st_ino == ino  # a clean file is not rewritten
    assert not list(tmp_path.glob("*.tmp"))


def test_repair_appends_to_the_corrupt_file_and_names_the_lines(tmp_path):
    p = tmp_path / "episodes.jsonl"
    (tmp_path / CORRUPT).write_bytes(b"older\n")
    p.write_text("\n".join([_rec("a"), "x" * 300, _rec("b"), "{", _rec("c")]) + "\n")
    notes = []
    assert repair_episodes(p, notes.append) == 2
    assert (tmp_path / CORRUPT).read_text() == "older\n" + "x" * 300 + "\n{\n"
    assert [k[1] for k in read_episodes(p)] == ["a", "b", "c"]
    assert notes == [f"warning: {p}: 2 unreadable lines (line 2, 4) moved to {CORRUPT}; their episodes run again"]


def test_write_atomic_replaces_the_file_whole(tmp_path):
    p = tmp_path / "f"
    p.write_text("old")
    write_atomic(p, b"new")
    assert p.read_bytes() == b"new" and sorted(x.name for x in tmp_path.iterdir()) == ["f"]


def test_move_aside_renames_the_earlier_run_with_one_stamp_and_never_overwrites(tmp_path):
    (tmp_path / "episodes.jsonl").write_text(_rec("a") + "\n" + _rec("a", "perfect") + "\n" + _rec("b") + "\n")
    (tmp_path / "run_config.json").write_text("{}")
    (tmp_path / "recordings").mkdir()
    (tmp_path / "recordings" / "a_r0.mcap").write_text("m")
    (tmp_path / "other.txt").write_text("kept in place")
    notes = []
    moved = move_aside(tmp_path, notes.append, stamp="T1")
    assert sorted(p.name for p in moved) == ["episodes.T1.jsonl", "recordings.T1", "run_config.T1.json"]
    assert (tmp_path / "recordings.T1" / "a_r0.mcap").read_text() == "m"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["episodes.T1.jsonl", "other.txt", "recordings.T1",
                                                          "run_config.T1.json"]
    assert notes and "(2 episodes)" in notes[0] and "episodes.jsonl -> episodes.T1.jsonl" in notes[0]
    (tmp_path / "episodes.jsonl").write_text("second\n")
    (moved2,) = move_aside(tmp_path, notes.append, stamp="T1")  # the same stamp again: a new name
    assert moved2.name == "episodes.T1-1.jsonl" and (tmp_path / "episodes.T1.jsonl").read_text().count("\n") == 3
    assert move_aside(tmp_path, notes.append) == [] and len(notes) == 2  # nothing left to move: silent


def test_resume_note_counts_task_repeat_pairs_whose_roles_are_all_done():
    wanted = [(r, t, rp) for rp in (0, 1) for t in ("a", "b") for r in ("main", "perfect")]
    assert resume_note({}, wanted) is None
    done = {("main", "a", 0): {}, ("perfect", "a", 0): {}, ("main", "b", 0): {}, ("main", "z", 0): {}}
    assert resume_note(done, wanted) == "resuming: 1 of 4 episodes already done (same config)"
    assert resume_note(done, [("main", "a", 0)]) == "resuming: 1 of 1 episode already done (same config)"


# -------------------------------------------------------------------------------------------------- lock


def test_a_second_writer_is_refused_naming_the_owner_and_the_lock_goes_with_the_first(tmp_path):
    with RunLock(tmp_path / "run") as first:
        owner = json.loads((tmp_path / "run" / LOCK).read_text())
        assert owner["pid"] == os.getpid() and owner["host"] == socket.gethostname() and first.took_over is None
        with pytest.raises(RunDirError, match=rf"is being written by pid {os.getpid()} on host "
                                              rf"{socket.gethostname()}, since .*pass resume=wait"):
            RunLock(tmp_path / "run").acquire()
    assert not (tmp_path / "run" / LOCK).exists()  # released and removed
    with RunLock(tmp_path / "run"):  # free again
        pass


def test_resume_wait_waits_for_the_owner_then_takes_the_lock(tmp_path):
    notes, order = [], []
    first = RunLock(tmp_path)
    first.acquire()

    def second():
        with RunLock(tmp_path, wait=True, note=notes.append):
            order.append("second")

    t = threading.Thread(target=second)
    t.start()
    time.sleep(0.5)
    assert t.is_alive() and order == []  # still waiting
    order.append("first done")
    first.release()
    t.join(timeout=10)
    assert not t.is_alive() and order == ["first done", "second"]
    assert len(notes) == 1 and notes[0].startswith(f"waiting for pid {os.getpid()} on host")


def test_a_stale_lock_of_a_dead_process_is_taken_over_with_a_note(tmp_path):
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    pid = int(dead.stdout)
    (tmp_path / LOCK).write_text(json.dumps({"pid": pid, "host": "elsewhere", "since": "yesterday"}))
    notes = []
    with RunLock(tmp_path, note=notes.append) as lock:
        assert lock.took_over == {"pid": pid, "host": "elsewhere", "since": "yesterday"}
        assert json.loads((tmp_path / LOCK).read_text())["pid"] == os.getpid()
    assert notes == [f"taking over the lock of {tmp_path} from pid {pid} on host elsewhere, since yesterday, "
                     "which is no longer running"]


def test_a_run_directory_that_cannot_be_created_is_one_error(tmp_path):
    (tmp_path / "file").write_text("x")
    with pytest.raises(RunDirError, match="cannot create the run directory .*pick a writable hydra.run.dir"):
        RunLock(tmp_path / "file" / "run").acquire()


def test_the_command_refuses_a_directory_another_run_writes_in_one_line(tmp_path):
    with RunLock(tmp_path / "run"):
        out = subprocess.run(_cmd(tmp_path / "run", "tasks=1"), capture_output=True, text=True, timeout=300)
    assert out.returncode == 2, out.stderr
    lines = [x for x in out.stderr.splitlines() if x.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ") and f"being written by pid {os.getpid()}" in lines[0]
    assert not (tmp_path / "run" / "episodes.jsonl").exists()


@pytest.mark.slow
@pytest.mark.parametrize("wait", [False, True])
def test_two_identical_runs_started_at_once_write_each_episode_once(tmp_path, wait):
    extra = ["tasks=4", "seed=3"] + (["resume=wait"] if wait else [])
    procs = [subprocess.Popen(_cmd(tmp_path / "run", *extra), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True) for _ in range(2)]
    outs = [p.communicate(timeout=300) for p in procs]
    rcs = sorted(p.returncode for p in procs)
    keys = _keys(tmp_path / "run" / "episodes.jsonl")
    assert len(keys) == len(set(keys)) == 4 * 2  # each episode (and its perfect-sensor reference) once
    assert rcs == ([0, 0] if wait else rcs) and rcs in ([0, 0], [0, 2])
    for p, (_, err) in zip(procs, outs):
        if p.returncode == 2:  # the one that came second while the first wrote
            (line,) = [x for x in err.splitlines() if x.strip()]
            assert line.startswith("error: ") and "is being written by pid" in line and "resume=wait" in line
    if wait:  # the later one waited (or came after the end) and then found everything done
        assert any("resuming: 4 of 4 episodes already done (same config)" in err for _, err in outs), outs
    assert not (tmp_path / "run" / LOCK).exists()


@pytest.mark.slow
def test_a_killed_runs_lock_is_taken_over_and_the_rerun_finishes_each_episode_once(tmp_path):
    out = tmp_path / "run"
    jsonl = out / "episodes.jsonl"
    p = subprocess.Popen(_cmd(out, "tasks=6", "seed=2"), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 240
    while p.poll() is None and time.monotonic() < deadline and not (jsonl.exists() and jsonl.read_bytes().count(b"\n")):
        time.sleep(0.01)
    assert p.poll() is None, "the run ended before it could be killed"
    p.send_signal(signal.SIGKILL)
    p.wait(timeout=60)
    assert (out / LOCK).exists()  # left behind by the killed owner
    again = subprocess.run(_cmd(out, "tasks=6", "seed=2"), capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    assert f"from pid {p.pid} on host {socket.gethostname()}" in again.stderr and "taking over" in again.stderr
    assert "resuming: " in again.stderr
    keys = _keys(jsonl)
    assert len(keys) == len(set(keys)) == 12


def test_check_resume_refuses_another_config_only_where_there_are_episodes(tmp_path):
    from lcom.run.rundir import check_resume

    check_resume(tmp_path, {"seed": 1}, has_episodes=False)
    check_resume(tmp_path, {"seed": 2}, has_episodes=False)  # nothing ran under seed 1: nothing to mix
    assert json.loads((tmp_path / "run_config.json").read_text()) == {"seed": 2}
    with pytest.raises(RunDirError, match=r"another config \(differs in seed\)"):
        check_resume(tmp_path, {"seed": 3}, has_episodes=True)
    (tmp_path / "run_config.json").write_text("{not json")
    with pytest.raises(RunDirError, match="differs in everything: its run_config.json does not parse"):
        check_resume(tmp_path, {"seed": 3}, has_episodes=True)


def test_prepare_returns_what_read_episodes_reads_after_the_repair(tmp_path):
    from lcom.run.rundir import prepare

    p = tmp_path / "episodes.jsonl"
    p.write_text("\n".join([_rec("a", n=1), "garbage", _rec("b"), _rec("a", n=2), ""]) + '{"role": "main", "ta')
    (tmp_path / "run_config.json").write_text('{"seed": 1}')
    done = prepare(tmp_path, {"seed": 1}, True, note=lambda m: None)
    assert done == read_episodes(p) and done[("main", "a", 0)]["n"] == 2 and len(done) == 2
    assert (tmp_path / CORRUPT).read_text() == 'garbage\n{"role": "main", "ta\n'


def test_the_command_with_resume_wait_waits_for_the_owner_then_runs(tmp_path):
    lock = RunLock(tmp_path / "run")
    lock.acquire()
    p = subprocess.Popen(_cmd(tmp_path / "run", "tasks=1", "resume=wait"), stdout=subprocess.DEVNULL,
                         stderr=subprocess.PIPE, text=True)
    err: list[str] = []
    reader = threading.Thread(target=lambda: err.extend(p.stderr), daemon=True)
    reader.start()
    try:
        deadline = time.monotonic() + 120
        while p.poll() is None and time.monotonic() < deadline and not any("waiting for" in x for x in err):
            time.sleep(0.05)
        assert p.poll() is None, "".join(err)
        time.sleep(0.5)
        assert not (tmp_path / "run" / "episodes.jsonl").exists()  # still waiting: nothing written
    finally:
        lock.release()
    p.wait(timeout=300)
    reader.join(timeout=10)
    assert p.returncode == 0, "".join(err)
    assert f"waiting for pid {os.getpid()} on host {socket.gethostname()}" in "".join(err)
    assert len(_keys(tmp_path / "run" / "episodes.jsonl")) == 2
