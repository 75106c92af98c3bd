"""Per-action latency of a household search, end to end and by stage, for each detector.

    python benchmarks/bench_latency.py [--detectors hu,vild] [--planners pouct,viewpoint] [--tasks 4] [--threads 2]
                                       [--warmup 10]

Runs ``python -m lcom``'s own batch (env=household, each planner of ``--planners``, the
default noise) with timers wrapped around each stage of a step:

  * ``render``:  the environment's observe (MuJoCo RGB-D)
  * ``detect``:  the detector (h_L: network / proposals, mask, projection)
  * ``g_L``:     confidence → noise
  * ``belief``:  the observation likelihood over all cells (LCOM or the evidence model) + the update
  * ``plan``:    the planner's plan + update
  * ``action``:  one whole action, from one plan() call to the next (a Look runs all
                 stages, a Move only plan), over all actions
  * ``look``:    one whole Look action

It prints p50 and p95 (ms) per stage after ``--warmup`` actions, and, as the
ratio against a baseline measured in the same run, each stage's share of a
Look. Targets: action p95 ≤ 50 ms with detector=hu, ≤ 100 ms with
detector=vild, on 2 cores. SPL's perfect-sensor reference runs are off.
"""

from __future__ import annotations

import argparse
import os
import time
from collections import defaultdict

import numpy as np


def _timed(fn, bucket, times):
    def timed(*a, **kw):
        t = time.perf_counter()
        try:
            return fn(*a, **kw)
        finally:
            times[bucket].append((time.perf_counter() - t) * 1000)

    return timed


def measure(detector: str, tasks: int, seed: int, extra: list[str], planner: str = "pouct") -> dict:
    from lcom.run import app
    from lcom.run.config import compose

    cfg = compose(["env=household", f"detector={detector}", f"planner={planner}", f"tasks={tasks}", f"seed={seed}",
                   "spl_reference=false", "quiet=true", "resume=false", *extra])
    times: dict[str, list[float]] = defaultdict(list)
    marks: list[list] = []  # [start of a plan() call, the action it returned]
    run_episode = app.run_episode

    def instrumented(task, env, det, planner, noise, problem, seed, limits, trace, lcom, prior, *rest, **kw):
        # the objects of this episode, wrapped per instance (the built classes stay untouched)
        plan = planner.plan

        def timed_plan(belief, pose):
            marks.append([time.perf_counter(), None])
            t = time.perf_counter()
            action = plan(belief, pose)
            times["plan"].append((time.perf_counter() - t) * 1000)
            marks[-1][1] = type(action).__name__
            return action

        planner.plan = timed_plan
        planner.update = _timed(planner.update, "plan_update", times)
        env.observe = _timed(env.observe, "render", times)
        det.detect = _timed(det.detect, "detect", times)
        lcom.likelihood = _timed(lcom.likelihood, "belief", times)
        noise_call = _timed(noise.__call__, "g_L", times)
        try:
            return run_episode(task, env, det, planner, _NoiseProxy(noise, noise_call), problem, seed, limits,
                               trace, lcom, prior, *rest, **kw)
        finally:
            marks.append([time.perf_counter(), "end"])
            for obj, name in ((planner, "plan"), (planner, "update"), (env, "observe"), (det, "detect"),
                              (lcom, "likelihood")):
                obj.__dict__.pop(name, None)

    from lcom.model.belief import Belief
    from lcom.model.observation_model import EvidenceModel

    patched = [(Belief, "update", "belief_update"), (EvidenceModel, "likelihood", "belief")]
    saved = [(cls, name, getattr(cls, name)) for cls, name, _ in patched]
    for cls, name, bucket in patched:
        fn = getattr(cls, name)
        setattr(cls, name, _timed(fn, bucket, times))
    app.run_episode = instrumented
    try:
        out_dir = os.path.join("/tmp", f"lcom_bench_latency_{detector}_{planner}_{os.getpid()}")
        app.run(cfg, output_dir=out_dir)
    finally:
        app.run_episode = run_episode
        for cls, name, fn in saved:
            setattr(cls, name, fn)
    actions, kinds = [], []
    for (t0, kind), (t1, _) in zip(marks, marks[1:]):
        if kind != "end":  # the time from one plan() call to the next is one action (or its episode's end)
            actions.append((t1 - t0) * 1000)
            kinds.append(kind)
    return {"times": times, "actions": actions, "kinds": kinds, "noise": cfg.noise.mode}


class _NoiseProxy:
    """The run's noise model with a timed __call__ (g_L); every other attribute passes through."""

    def __init__(self, noise, call):
        self._noise, self._call = noise, call

    def __call__(self, *a, **kw):
        return self._call(*a, **kw)

    def __getattr__(self, name):
        return getattr(self._noise, name)


def pct(x, q):
    return float(np.percentile(x, q)) if len(x) else float("nan")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--detectors", default="hu,vild")
    p.add_argument("--planners", default="pouct", help="comma-separated planners, each measured in turn")
    p.add_argument("--tasks", type=int, default=4)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--warmup", type=int, default=10, help="actions dropped from the front of each stage")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("overrides", nargs="*", help="extra key=value overrides for python -m lcom")
    a = p.parse_args()
    import torch

    torch.set_num_threads(a.threads)
    targets = {"hu": 50.0, "vild": 100.0}
    for det, planner in [(d, pl) for d in a.detectors.split(",") for pl in a.planners.split(",")]:
        r = measure(det, a.tasks, a.seed, [*a.overrides, f"detector.num_threads={a.threads}"]
                    if det in ("hu", "vild") else a.overrides, planner=planner)
        t, w = r["times"], a.warmup
        belief = [x + y for x, y in zip(t["belief"], t["belief_update"])]
        looks = [x for x, k in zip(r["actions"], r["kinds"]) if k == "Look"]
        stages = {"render": t["render"][w:], "detect": t["detect"][w:], "g_L": t["g_L"][w:], "belief": belief[w:],
                  "plan": [x for x in t["plan"][w:]], "action": r["actions"][w:], "look": looks[w // 2:]}
        print(f"detector={det} (noise {r['noise']}), household, {planner}, {a.tasks} tasks, {a.threads} threads: "
              f"{len(r['actions'])} actions ({len(looks)} looks)")
        print(f"  {'stage':<8} {'n':>5} {'p50 ms':>8} {'p95 ms':>8} {'share of a Look (p50)':>22}")
        look50 = pct(stages["look"], 50)
        for k, v in stages.items():
            share = pct(v, 50) / look50 if k not in ("action", "look") else float("nan")
            print(f"  {k:<8} {len(v):5d} {pct(v, 50):8.2f} {pct(v, 95):8.2f} {share:22.2f}")
        if det in targets:
            p95 = pct(stages["action"], 95)
            print(f"  action p95 {p95:.1f} ms, target {targets[det]:.0f} ms: {'met' if p95 <= targets[det] else 'NOT met'}")


if __name__ == "__main__":
    main()
