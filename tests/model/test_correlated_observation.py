"""A correlated object's detections update the target's belief (COS-POMDP; lcom.model.correlation,
docs/design.md §10): the ring convolution against a brute-force sum over joint (x_T, x_C) states, a perfect
sensor by hand, a NULL for C, the learned object pairs against a recount, the agent's Look and the refusals."""

from __future__ import annotations

import numpy as np
import pytest

from lcom.model.belief import Belief
from lcom.model.correlation import (
    CooccurrenceTable,
    CorrelatedObject,
    CorrelationKernel,
    correlated_likelihood,
)
from lcom.model.observation_model import LCOM
from lcom.plugin.testing import small_problem


def _cheb(w: int, n: int) -> np.ndarray:
    idx = np.arange(n)
    x, y = idx % w, idx // w
    return np.maximum(np.abs(x[:, None] - x[None, :]), np.abs(y[:, None] - y[None, :]))


def _kernel_matrix(k: CorrelationKernel, cand: np.ndarray, w: int) -> np.ndarray:
    """Pr(x_C = y | x_T = x, C present) written out cell by cell (the module docstring's definition)."""
    n = cand.size
    d = np.minimum(_cheb(w, n), k.rings.size - 1)
    K = np.zeros((n, n))
    for x in range(n):
        for y in range(n):
            ring = (d[x] == d[x, y]) & cand
            if cand[y]:
                K[x, y] = k.rings[d[x, y]] / ring.sum()
        K[x] /= K[x].sum()
    return K


def test_the_update_is_the_sum_over_joint_target_and_correlated_states():
    rng = np.random.default_rng(3)
    w, h = 7, 6
    n = w * h
    cand = rng.random(n) > 0.25
    ell, ell_absent = rng.random(n), 0.2
    k = CorrelationKernel(0.65, rng.dirichlet(np.ones(5)))
    prior = rng.random(n) * cand
    prior /= prior.sum()
    # brute force: the joint belief over (x_T, x_C ∈ cells ∪ {absent}), multiplied by Pr(z_C | x_C), marginalised
    K = _kernel_matrix(k, cand, w)
    joint = np.concatenate([prior[:, None] * k.present * K, prior[:, None] * (1 - k.present)], axis=1)
    joint *= np.concatenate([ell, [ell_absent]])[None, :]
    reference = joint.sum(axis=1) / joint.sum()
    L = correlated_likelihood(ell, ell_absent, k, cand, w, h)
    post = prior * L / (prior * L).sum()
    np.testing.assert_allclose(post, reference, rtol=1e-12, atol=1e-15)


def test_several_looks_at_c_are_the_exact_joint_posterior_not_a_product_of_single_updates():
    from lcom.model.correlation import CorrelatedEvidence

    rng = np.random.default_rng(4)
    w, h = 6, 5
    n = w * h
    cand = rng.random(n) > 0.2
    k = CorrelationKernel(0.7, rng.dirichlet(np.ones(4)))
    K = _kernel_matrix(k, cand, w)
    looks = [(rng.random(n), float(rng.random())) for _ in range(4)]
    ev = CorrelatedEvidence(k, cand, w, h)
    b = np.where(cand, 1.0, 0.0)
    joint = np.concatenate([b[:, None] * k.present * K, b[:, None] * (1 - k.present)], axis=1)
    naive = b.copy()
    for ell, absent in looks:
        b = b * ev.update(ell, absent)
        b /= b.sum()
        joint = joint * np.concatenate([ell, [absent]])[None, :]  # C is static: one state, every look
        naive = naive * correlated_likelihood(ell, absent, k, cand, w, h)
        naive /= naive.sum()
        np.testing.assert_allclose(b, joint.sum(axis=1) / joint.sum(), rtol=1e-10, atol=1e-14)
    # treating the looks as independent (a product of single-look updates) is another, wrong, posterior
    assert np.abs(naive - b).max() > 1e-3


def test_a_perfect_sighting_of_c_puts_the_target_within_the_kernels_radius():
    problem = small_problem()
    grid = problem.grid
    cand = grid.candidate_mask
    y0 = int(np.flatnonzero(cand)[40])
    ell = np.zeros(grid.n_cells)
    ell[y0] = 1.0  # a perfect sensor: C is at y0 and nowhere else; absent is ruled out
    k = CorrelationKernel(1.0, np.array([0.0, 1.0, 0.0, 0.0]))  # C stands exactly one cell from T
    L = correlated_likelihood(ell, 0.0, k, cand, grid.width, grid.height)
    b = Belief(grid)
    b.update(L)
    d = _cheb(grid.width, grid.n_cells)[y0]
    assert b.probs[d != 1].sum() == pytest.approx(0.0, abs=1e-15)
    assert np.all(b.probs[(d == 1) & cand] > 0)
    # by hand: L(x) = h(1)/|R_1(x)| for x one cell from y0, so cells with fewer candidate neighbours gain
    ring1 = (_cheb(grid.width, grid.n_cells) == 1) & cand[None, :]
    for x in np.flatnonzero((d == 1) & cand):
        assert L[x] == pytest.approx(1.0 / ring1[x].sum())


def test_a_null_for_c_lowers_the_target_near_the_cells_c_would_have_been_seen_at():
    problem = small_problem()
    grid, lcom = problem.grid, LCOM(problem)
    pose = (1, 1, 1)
    view = problem.view(pose)
    from lcom.model.noise import NoiseParams

    ell = lcom.likelihood(pose, None, NoiseParams(0.827, 0.8, 0.9))  # C's NULL: unlikely where C is in view
    outside = np.setdiff1d(np.arange(grid.n_cells), view)
    k = CorrelationKernel(0.9, np.array([0.6, 0.3, 0.1]))  # C near T
    L = correlated_likelihood(ell, float(ell[outside[0]]), k, grid.candidate_mask, grid.width, grid.height)
    b = Belief(grid)
    before = b.probs.copy()
    b.update(L)
    cand = grid.candidate_mask
    in_v = np.zeros(grid.n_cells, bool)
    in_v[view] = True
    far = cand & (np.min(_cheb(grid.width, grid.n_cells)[:, view], axis=1) > 2)
    assert np.all(b.probs[in_v & cand] < before[in_v & cand])
    assert np.all(b.probs[far] > before[far])


def test_the_learned_pairs_are_the_nearest_distances_in_the_same_room():
    from lcom_plugins.environments.household.cooccurrence import learn
    from lcom_plugins.environments.household.generate import generate_scene
    from lcom_plugins.environments.household.scene import ROOM_TYPES
    from lcom_plugins.environments.household.suites import derive_seed

    t = learn(4, seed=5)
    counts: dict = {}
    radii: dict = {}
    for i in range(4):
        s = generate_scene(derive_seed("cooccurrence", 5, i), 16, 16, room_type=list(ROOM_TYPES)[i % 4])
        for a in s.objects:
            radii.setdefault(a.category, []).append(a.radius)
            for c in {o.category for o in s.objects if o.room == a.room and o.category != a.category}:
                d = min(max(abs(o.cell[0] - a.cell[0]), abs(o.cell[1] - a.cell[1]))
                        for o in s.objects if o.category == c and o.room == a.room)
                bins = counts.setdefault(a.category, {}).setdefault(c, [0] * (t.max_distance + 1))
                bins[min(d, t.max_distance)] += 1
    assert t.pair_distance == counts
    for cat, row in t.pair_distance.items():
        assert cat not in row
        for c, bins in row.items():
            assert 0 < sum(bins) <= t.targets[cat]  # at most one nearest C per T object
            k = t.kernel(cat, c)
            assert k.rings.sum() == pytest.approx(1.0) and 0 < k.present < 1 and np.all(k.rings > 0)
    assert t.object_radius == {c: round(sum(v) / len(v), 4) for c, v in sorted(radii.items())}
    assert learn(4, seed=5).to_dict() == t.to_dict()  # the command's output is reproducible
    for cat in t.pair_distance:
        other = t.choose_correlated(cat)
        if other is not None:
            assert t.object_radius[other] > t.object_radius[cat] and t.near_rate(cat, other) > 0


def test_the_shipped_table_has_the_object_pairs_and_round_trips(tmp_path):
    from lcom_plugins.environments.household.cooccurrence import DEFAULT_TABLE

    t = CooccurrenceTable.load(DEFAULT_TABLE)
    assert t.pair_distance["soap"] and t.choose_correlated("soap") is not None
    t.save(tmp_path / "t.json")
    assert CooccurrenceTable.load(tmp_path / "t.json").to_dict() == t.to_dict()


class _TwoExpressionDetector:
    """An image detector that answers T's and C's expressions with fixed detections and counts its calls."""

    needs_images = True

    def __init__(self, det_t, det_c):
        self.dets, self.calls = {"T": det_t, "C": det_c}, []

    def reset(self, task, seed):
        pass

    def detect(self, frame, language, problem):
        self.calls.append(language)
        return self.dets["T" if language == "the soap" else "C"]

    def detect_many(self, frame, expressions, problem):
        self.calls.append(list(expressions))
        return [self.dets["T" if e == "the soap" else "C"] for e in expressions]


def test_the_agent_asks_for_t_and_c_on_one_frame_and_applies_both_updates():
    from lcom.model.actions import Look
    from lcom.model.noise import Calibration, NoiseModel, NoiseParams
    from lcom.plugin.interfaces import Detection, Frame, Task
    from lcom.run.agent import SearchAgent

    problem = small_problem()
    grid = problem.grid
    pose = (1, 1, 1)
    view = problem.view(pose)
    zc = grid.unflat(int(view[len(view) // 2]))
    det_t, det_c = Detection(None, 0.1), Detection(tuple(zc), 0.9)

    class LookPlanner:
        def reset(self, problem, seed):
            pass

        def plan(self, belief, pose):
            return Look()

        def update(self, *a):
            pass

    noise = NoiseModel(Calibration(NoiseParams(0.827, 0.6, 0.9), 0.5), "static")
    k = CorrelationKernel(0.8, np.array([0.5, 0.3, 0.2]))
    co = CorrelatedObject("box", "the box", k, None)
    task = Task("t", grid, pose, tuple(grid.unflat(int(np.flatnonzero(grid.candidate_mask)[-1]))), "the soap")
    det = _TwoExpressionDetector(det_t, det_c)
    agent = SearchAgent(problem, task, det, LookPlanner(), noise, correlated=co)
    agent.act()
    rec = agent.observe(Frame(pose=pose))
    assert det.calls == [["the soap", "the box"]]
    assert rec["correlated"] == {"category": "box", "z": list(zc), "c": 0.9}
    # the same belief by hand: T's NULL through the LCOM, C's detection through the kernel
    lcom = LCOM(problem)
    params = noise(0.9, is_null=False)
    ell = lcom.likelihood(pose, tuple(zc), params)
    outside = np.setdiff1d(np.arange(grid.n_cells), view)
    b = Belief(grid)
    b.update(correlated_likelihood(ell, float(ell[outside[0]]), k, grid.candidate_mask, grid.width, grid.height))
    b.update(lcom.likelihood(pose, None, noise(0.1, is_null=True)))
    np.testing.assert_allclose(agent.belief.probs, b.probs, rtol=1e-12)
    # a second look from another pose: the belief is the joint posterior of both looks at C
    pose2 = (8, 8, 3)
    view2 = problem.view(pose2)
    zc2 = grid.unflat(int(view2[0]))
    det.dets["C"] = Detection(tuple(zc2), 0.8)
    agent.pose = grid.check_pose(pose2)
    agent.act()
    agent.observe(Frame(pose=pose2))
    ell2 = lcom.likelihood(pose2, tuple(zc2), noise(0.8, is_null=False))
    out2 = np.setdiff1d(np.arange(grid.n_cells), view2)
    b = Belief(grid)
    b.update(correlated_likelihood(ell * ell2, float(ell[outside[0]] * ell2[out2[0]]), k, grid.candidate_mask,
                                   grid.width, grid.height))
    b.update(lcom.likelihood(pose, None, noise(0.1, is_null=True)))
    b.update(lcom.likelihood(pose2, None, noise(0.1, is_null=True)))
    np.testing.assert_allclose(agent.belief.probs, b.probs, rtol=1e-9)
    # without the correlated object the same look is T's NULL alone: C's update moved the belief
    plain = SearchAgent(problem, task, _TwoExpressionDetector(det_t, det_c), LookPlanner(), noise)
    plain.act()
    assert plain.observe(Frame(pose=pose)).get("correlated", "absent") == "absent"
    assert np.abs(plain.belief.probs - agent.belief.probs).max() > 1e-3


def test_the_household_environment_names_c_and_its_nearest_cell():
    from lcom_plugins.environments.household.cooccurrence import correlated_object
    from lcom_plugins.environments.household.suites import build_suite

    for task in build_suite("paper", seed=0, n=6):
        co = correlated_object(task.scene, task.info, "auto")
        target = task.scene.objects[task.info["target_index"]]
        assert co is not None and co.category != target.category and co.expression.startswith("the ")
        same = [o for o in task.scene.objects if o.category == co.category and o.room == target.room]
        if co.cell is None:
            assert not same
        else:
            tx, ty = target.cell
            nearest = min(max(abs(o.cell[0] - tx), abs(o.cell[1] - ty)) for o in same)
            assert max(abs(co.cell[0] - tx), abs(co.cell[1] - ty)) == nearest
        assert correlated_object(task.scene, task.info, target.category) is None  # T is not its own C


def test_correlated_is_refused_where_it_cannot_work(tmp_path):
    import subprocess
    import sys

    base = [sys.executable, "-m", "lcom", "detector=simulated", "planner=greedy", "tasks=1",
            f"hydra.run.dir={tmp_path}/r"]
    for extra, words in ((["env=grid", "correlated=auto"], "no object co-occurrence statistics"),
                         (["env=household", "correlated=sofa2"], "is not a category of env=household"),
                         (["env=household", "correlated=auto", "targets=2"], "use targets=1 or correlated=none")):
        out = subprocess.run(base + extra, capture_output=True, text=True, timeout=120)
        assert out.returncode == 2 and words in out.stderr and "Traceback" not in out.stderr, out.stderr
        assert len(out.stderr.strip().splitlines()) == 1


def test_a_household_run_records_c_in_its_looks(tmp_path):
    import json

    from lcom.run.app import run
    from lcom.run.config import compose

    cfg = compose(["env=household", "env.suite=smoke", "detector=simulated", "detector.profile=vild",
                   "noise=evidence", "planner=greedy", "tasks=2", "spl_reference=false", "correlated=auto",
                   "quiet=true"])
    run(cfg, str(tmp_path))
    recs = [json.loads(x) for x in (tmp_path / "episodes.jsonl").read_text().splitlines()]
    looks = [s for r in recs for s in r["trace"] if s["action"] == "Look"]
    assert all(not r.get("error") for r in recs) and looks
    assert all("correlated" in s for s in looks)
    seen = [s["correlated"] for s in looks if s["correlated"] is not None]
    assert all(set(c) == {"category", "z", "c"} for c in seen)
