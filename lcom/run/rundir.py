"""A run directory of ``python -m lcom``: one writer, readable lines, nothing deleted.

What a run directory holds and how :func:`lcom.run.app.run` treats it:

* ``episodes.jsonl``: one finished episode a line, appended and fsynced at
  once, keyed by (role, task_id, repeat). A rerun skips the keys already there
  (``resume``).
* ``run_config.json``: the resolved config of those episodes; a rerun with
  another config is refused, never mixed (:func:`check_resume`).
* ``run.lock``: while a run writes the directory it holds an exclusive
  ``flock`` on this file, which names its pid, host and start time. A second
  run in the same directory is refused naming that owner, or with
  ``resume=wait`` waits for it and then resumes. The kernel drops the lock of a
  killed process, so the file such a process leaves behind is stale: the next
  run takes it over and says so.
* ``episodes.corrupt.jsonl``: the lines of ``episodes.jsonl`` that did not
  parse as an episode (a line cut by a kill, a disk error). On resume they are
  moved here, ``episodes.jsonl`` is rewritten atomically (write, fsync,
  rename) and their episodes run again.
* ``resume=false`` moves the earlier run's files aside with a timestamp
  (``episodes.<UTC time>.jsonl`` ...) instead of deleting them.
"""

from __future__ import annotations

import json
import os
import socket
import sys
import time
from pathlib import Path
from typing import Callable, Iterable

EPISODES = "episodes.jsonl"
CONFIG = "run_config.json"
SUMMARY = "summary.csv"
CORRUPT = "episodes.corrupt.jsonl"
LOCK = "run.lock"
#: what ``resume=false`` moves aside (files get the timestamp before their suffix, folders after their name)
EARLIER_RUN = (EPISODES, CONFIG, SUMMARY, CORRUPT, "recordings", "viz")


class RunDirError(ValueError):
    """A run directory that this run cannot write (locked, another config, not creatable), with what to do."""


def say(msg: str) -> None:
    """A one-line note about the user's run directory (stderr: stdout carries the results table)."""
    print(msg, file=sys.stderr, flush=True)


# ---------------------------------------------------------------------------------------------- episodes


def parse_record(line: bytes | str) -> dict | None:
    """One line of ``episodes.jsonl`` as its record, or None when it is not an episode (torn, garbled)."""
    try:
        r = json.loads(line)
    except ValueError:  # JSONDecodeError and UnicodeDecodeError (a line cut inside a character)
        return None
    if not isinstance(r, dict) or not all(k in r for k in ("role", "task_id", "repeat")):
        return None
    try:
        hash((r["role"], r["task_id"], r["repeat"]))
    except TypeError:
        return None
    return r


def episode_key(r: dict) -> tuple:
    return (r["role"], r["task_id"], r["repeat"])


def read_episodes(path: Path, bad: list[int] | None = None) -> dict[tuple, dict]:
    """The finished episodes of an ``episodes.jsonl`` by (role, task_id, repeat).

    Blank lines are ignored; a line that is not an episode is skipped and, when
    ``bad`` is given, its line number (from 1) is appended to it, unless it is
    an unterminated last line (a run still writing it, or killed while it did).
    A later line of the same key wins.
    """
    done: dict[tuple, dict] = {}
    path = Path(path)
    if not path.exists():
        return done
    with path.open("rb") as f:
        for n, line in enumerate(f, 1):
            if not line.strip():
                continue
            r = parse_record(line)
            if r is None:
                if bad is not None and line.endswith(b"\n"):
                    bad.append(n)
                continue
            done[episode_key(r)] = r
    return done


def _fsync_dir(d: Path) -> None:
    try:
        fd = os.open(d, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:  # some file systems cannot sync a directory; the rename is still atomic
        pass
    finally:
        os.close(fd)


def write_atomic(path: Path, data: bytes) -> None:
    """Replace ``path`` by ``data`` so that a crash leaves the old file or the new one, never a mix."""
    tmp = path.with_name(path.name + ".tmp")
    with tmp.open("wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    _fsync_dir(path.parent)


def repair_episodes(path: Path, note: Callable[[str], None] = say) -> int:
    """Move the lines of ``episodes.jsonl`` that are not episodes to ``episodes.corrupt.jsonl``.

    The bad lines are appended (and fsynced) to the corrupt file first, then the
    good lines are written back atomically, so a crash in between loses nothing.
    A last line without its newline (a killed job's) that parses is kept. One
    line to ``note`` says what moved. Returns the number of lines moved.
    """
    return _repair(Path(path), note)[0]


def _repair(path: Path, note: Callable[[str], None]) -> tuple[int, dict[tuple, dict]]:
    """:func:`repair_episodes`, also returning the episodes by key (the file is parsed once)."""
    done: dict[tuple, dict] = {}
    if not path.exists():
        return 0, done
    data = path.read_bytes()
    if not data:
        return 0, done
    lines = data.split(b"\n")
    torn_tail = lines[-1] != b""  # the file does not end with a newline
    good, bad = [], []
    for n, line in enumerate(lines, 1):
        if not line.strip():
            continue
        r = parse_record(line)
        if r is None:
            bad.append((n, line))
        else:
            good.append(line)
            done[episode_key(r)] = r  # a later line of the same key wins, as in read_episodes
    if not bad and not torn_tail:
        return 0, done
    if bad:
        corrupt = path.with_name(CORRUPT)
        with corrupt.open("ab") as f:
            f.write(b"".join(line + b"\n" for _, line in bad))
            f.flush()
            os.fsync(f.fileno())
    write_atomic(path, b"".join(line + b"\n" for line in good))
    if bad:
        where = ", ".join(str(n) for n, _ in bad[:5]) + (" ..." if len(bad) > 5 else "")
        note(f"warning: {path}: {len(bad)} unreadable line{'s' * (len(bad) > 1)} (line {where}) moved to "
             f"{CORRUPT}; {'their episodes run' if len(bad) > 1 else 'its episode runs'} again")
    return len(bad), done


# ------------------------------------------------------------------------------------------------ config


def check_resume(out: Path, fingerprint: dict, has_episodes: bool) -> None:
    """Refuse to resume a run directory whose episodes came from another config; remember this one.

    A directory without episodes takes any config (a run that failed before its first episode leaves
    only its run_config.json: nothing to mix).
    """
    path = Path(out) / CONFIG
    if path.exists() and has_episodes:
        try:
            old = json.loads(path.read_text(encoding="utf-8"))
        except ValueError:
            old = None
        if old != fingerprint:
            keys = (sorted(k for k in set(old) | set(fingerprint) if old.get(k) != fingerprint.get(k))
                    if isinstance(old, dict) else ["everything: its run_config.json does not parse"])
            raise RunDirError(
                f"{out} holds episodes of another config (differs in {', '.join(keys)}); "
                "pick a new hydra.run.dir, or pass resume=false to start this one afresh (the old files are kept)"
            )
    elif has_episodes:
        raise RunDirError(
            f"{out} holds episodes but no {CONFIG}, so their config is unknown; "
            "pick a new hydra.run.dir, or pass resume=false to start afresh (the old files are kept)"
        )
    write_atomic(path, json.dumps(fingerprint, indent=1, sort_keys=True).encode("utf-8"))


def move_aside(out: Path, note: Callable[[str], None] = say, stamp: str | None = None) -> list[Path]:
    """Rename the earlier run's files (:data:`EARLIER_RUN`) to ``<stem>.<UTC time><suffix>``; never delete.

    Returns the new paths; one line to ``note`` names them.
    """
    out = Path(out)
    present = [out / name for name in EARLIER_RUN if (out / name).exists()]
    if not present:
        return []
    stamp = stamp or time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
    n_episodes = len({k[1:] for k in read_episodes(out / EPISODES) if k[0] == "main"})  # (task, repeat) pairs
    for k in range(1000):  # a second resume=false within the same second gets its own name
        tag = stamp if k == 0 else f"{stamp}-{k}"
        moved = [p.with_name(f"{p.name}.{tag}" if p.is_dir() else f"{p.stem}.{tag}{p.suffix}") for p in present]
        if not any(m.exists() for m in moved):
            break
    for p, m in zip(present, moved):
        os.replace(p, m)
    _fsync_dir(out)
    what = ", ".join(f"{p.name} -> {m.name}" for p, m in zip(present, moved))
    note(f"resume=false: moved the earlier run's files aside ({n_episodes} episode{'s' * (n_episodes != 1)}): {what}")
    return moved


def prepare(out: Path, fingerprint: dict, resume, note: Callable[[str], None] = say) -> dict[tuple, dict]:
    """Ready a locked run directory for this run; returns the episodes already done (empty unless resuming).

    ``resume=false`` moves the earlier run aside; otherwise unreadable lines are
    moved to ``episodes.corrupt.jsonl`` (their episodes are not done) and a
    directory of another config is refused.
    """
    out = Path(out)
    if resume is False:
        move_aside(out, note)
    _, done = _repair(out / EPISODES, note)
    check_resume(out, fingerprint, bool(done))
    return done


def resume_note(done: dict, wanted: Iterable[tuple]) -> str | None:
    """"resuming: 4 of 4 episodes already done (same config)", counting (task, repeat) pairs of this run.

    ``wanted`` are this invocation's (role, task_id, repeat) keys; a pair is done when all its roles are.
    None when the directory held no episode.
    """
    if not done:
        return None
    pairs: dict[tuple, bool] = {}
    for role, task_id, repeat in wanted:
        pairs[(task_id, repeat)] = pairs.get((task_id, repeat), True) and (role, task_id, repeat) in done
    n = sum(pairs.values())
    return f"resuming: {n} of {len(pairs)} episode{'s' * (len(pairs) != 1)} already done (same config)"


# -------------------------------------------------------------------------------------------------- lock


def _describe(owner: dict | None) -> str:
    if not owner:
        return "another process"
    since = f", since {owner['since']}" if owner.get("since") else ""
    return f"pid {owner.get('pid', '?')} on host {owner.get('host', '?')}{since}"


def _read_owner(fd: int) -> dict | None:
    try:
        os.lseek(fd, 0, os.SEEK_SET)
        raw = os.read(fd, 4096)
        owner = json.loads(raw) if raw.strip() else None
    except (OSError, ValueError):
        return None
    return owner if isinstance(owner, dict) else None


class RunLock:
    """One writer per run directory: an exclusive ``flock`` on ``<dir>/run.lock`` (docstring of this module).

    ``with RunLock(out, wait=False):`` creates ``out`` if needed and takes the
    lock, or raises :class:`RunDirError` naming the owner; ``wait=True`` blocks
    until the owner is done (one line says whom it waits for). On exit the lock
    file is removed, then released.
    """

    def __init__(self, out: Path, wait: bool = False, note: Callable[[str], None] = say):
        self.out, self.wait, self.note = Path(out), bool(wait), note
        self.path = self.out / LOCK
        self.fd: int | None = None
        self.took_over: dict | None = None  # the owner a stale lock named, when this run took it over

    def __enter__(self) -> RunLock:
        self.acquire()
        return self

    def __exit__(self, *exc) -> None:
        self.release()

    def acquire(self) -> None:
        import fcntl

        try:
            self.out.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise RunDirError(f"cannot create the run directory {self.out} ({e.strerror or e}); "
                              "pick a writable hydra.run.dir (or output_dir)") from None
        announced = False
        while True:
            try:
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            except OSError as e:
                raise RunDirError(f"cannot write the run directory {self.out} ({e.strerror or e}); "
                                  "pick a writable hydra.run.dir (or output_dir)") from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                owner = self._owner_of_busy(fd)
                if not self.wait:
                    os.close(fd)
                    raise RunDirError(
                        f"{self.out} is being written by {_describe(owner)}; let it finish, pass resume=wait "
                        "to wait for it and then resume, or pick another hydra.run.dir") from None
                if not announced:
                    self.note(f"waiting for {_describe(owner)}, which is writing {self.out} (resume=wait)")
                    announced = True
                fcntl.flock(fd, fcntl.LOCK_EX)  # blocks until the owner releases (or dies)
            except OSError as e:  # a file system without flock: run unlocked rather than not at all
                self.note(f"warning: cannot lock {self.path} ({e.strerror or e}); "
                          "make sure no other run writes this directory")
                os.close(fd)
                return
            # the owner removes the file before releasing: a lock on a removed file locks nothing
            try:
                same = os.stat(self.path).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
            if not same:
                os.close(fd)
                continue
            stale = _read_owner(fd)
            if stale:  # a file that names an owner but whose lock was free: that owner died holding it
                self.took_over = stale
                self.note(f"taking over the lock of {self.out} from {_describe(stale)}, which is no longer running")
            me = {"pid": os.getpid(), "host": socket.gethostname(),
                  "since": time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime())}
            os.ftruncate(fd, 0)
            os.pwrite(fd, json.dumps(me).encode("utf-8"), 0)
            os.fsync(fd)
            self.fd = fd
            return

    def _owner_of_busy(self, fd: int) -> dict | None:
        """The owner a held lock file names (the owner writes it just after locking: allow it a moment)."""
        for _ in range(20):
            owner = _read_owner(fd)
            if owner:
                return owner
            time.sleep(0.01)
        return None

    def release(self) -> None:
        if self.fd is None:
            return
        try:
            os.unlink(self.path)
        except FileNotFoundError:
            pass
        finally:
            os.close(self.fd)  # closing drops the flock
            self.fd = None
