"""Cost of record=true: seconds per action of the same household searches with and without MCAP logging.

    python benchmarks/bench_recording.py [--detector vild] [--tasks 3] [--rounds 2]

Runs ``python -m lcom``'s batch in-process, alternating record=false and
record=true ``--rounds`` times (the searches are seeded, so both do the same
actions), and prints the seconds per action of each, the overhead ratio,
and the log size per Look. On a busy machine the two wall times are noisy,
so it also times the recorder's own calls (episode, frame, step) inside the
recorded runs: their share of those runs' time is the overhead measured
directly. Target: overhead ≤ 10 % of an action's time.
"""

from __future__ import annotations

import argparse
import json
import shutil
import tempfile
import time
from pathlib import Path

IN_RECORDER = [0.0]


def _timed(fn):
    def wrapped(*a, **kw):
        t = time.perf_counter()
        try:
            return fn(*a, **kw)
        finally:
            IN_RECORDER[0] += time.perf_counter() - t

    return wrapped


def once(detector: str, tasks: int, record: bool) -> tuple[float, int, int, int]:
    from lcom.run import app
    from lcom.run.config import compose

    out = Path(tempfile.mkdtemp(prefix="lcom_bench_rec_"))
    cfg = compose(["env=household", f"detector={detector}", f"tasks={tasks}", "spl_reference=false", "quiet=true",
                   f"record={str(record).lower()}"])
    t = time.perf_counter()
    app.run(cfg, output_dir=str(out))
    seconds = time.perf_counter() - t
    recs = [json.loads(x) for x in (out / "episodes.jsonl").read_text().splitlines()]
    actions = sum(r["actions"] for r in recs)
    looks = sum(r["looks"] for r in recs)
    size = sum(p.stat().st_size for p in (out / "recordings").glob("*.mcap")) if record else 0
    shutil.rmtree(out, ignore_errors=True)
    return seconds, actions, looks, size


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--detector", default="vild")
    p.add_argument("--tasks", type=int, default=3)
    p.add_argument("--rounds", type=int, default=2)
    a = p.parse_args()
    from lcom.run.recording import Recorder

    for name in ("episode", "frame", "step", "close"):
        setattr(Recorder, name, _timed(getattr(Recorder, name)))
    once(a.detector, 1, False)  # warm-up: weights, MiniLM, the renderer
    res = {False: [0.0, 0], True: [0.0, 0]}
    size = looks = 0
    for _ in range(a.rounds):
        for record in (False, True):
            s, n, lk, sz = once(a.detector, a.tasks, record)
            res[record][0] += s
            res[record][1] += n
            if record:
                size, looks = size + sz, looks + lk
    per = {k: v[0] / v[1] * 1000 for k, v in res.items()}
    print(f"detector={a.detector}, {a.tasks} tasks x {a.rounds} rounds, {res[False][1]} actions each way")
    print(f"  record=false: {per[False]:.2f} ms/action;  record=true: {per[True]:.2f} ms/action")
    print(f"  wall-time difference: {per[True] / per[False] - 1:+.1%} of an action;  "
          f"log: {size / max(looks, 1) / 1e6:.2f} MB per Look")
    share = IN_RECORDER[0] / res[True][0]
    print(f"  time inside the recorder: {IN_RECORDER[0] / res[True][1] * 1000:.2f} ms/action = {share:.1%} of the "
          f"recorded runs (target <= 10%)")


if __name__ == "__main__":
    main()
