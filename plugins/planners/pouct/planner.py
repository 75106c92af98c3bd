"""``planner=pouct``: PO-UCT (pomdp_py) on the search POMDP with lean models.

The paper's planner (docs/design.md §8) keeps PO-UCT with depth 3 and γ = 0.9,
and adds three defaults measured to make it search well (docs/planners/pouct.md):

* a belief-based leaf value (``leaf="value"``): no sampled rollouts;
* a heuristic pomdp_py ``ActionPrior`` (``prior_visits=10``), which starts
  every Move, Look and Find at its heuristic Q, the Finds at simulated
  detections at their exact posterior;
* exploration constant 100.

The paper's settings (c = 10000, rollouts, no prior, tree reuse) are
``conf/experiment/paper_pouct.yaml``. Planning uses the problem's fixed
fan-sensor model (static noise). Root states are sampled from the core's
exact belief, which the core updates with the LCOM after every real look,
so it works unchanged with every detector and every g_L variant.

Budget: ``num_sims`` simulations per step (reproducible) and/or
``planning_time`` seconds per step (whichever ends first; time budgets are
not reproducible). Tree reuse (off by default; the tree's statistics and
priors were built under the static planning noise and the previous root
belief): after each real step the tree is pruned to
the child of the executed action and the real observation (pomdp_py's
``POUCT.update``); when that child was never simulated, or the robot did not
reach the pose the model predicted, the next plan starts a fresh tree.

Seeding: ``reset(problem, seed)`` seeds Python's global ``random`` (pomdp_py
draws from it) and gives the observation model, the belief sampler and the
rollout policy their own ``random.Random`` streams derived from ``seed``.

Deterministic detectors: when ``problem.repeat_looks_informative`` is False
the core skips the belief update of a Look from a pose in ``belief.looked``,
and the planning model agrees: such a Look, or one from a pose looked from
earlier in the simulated history, observes nothing and is valued at its cost
alone (transition, observation, leaf value, action prior, rollout; see
:mod:`.transition` and :mod:`.policy`). With a simulated sensor
(``repeat_looks_informative`` True) the search is exactly as before.

Several targets (docs/design.md §9): with ``search=compiled`` (what ``auto``
picks for the defaults) the planner plans for up to
:data:`.settings.MAX_TARGETS` targets at once (``max_targets``). Given a
:class:`lcom.model.factored.FactoredBelief` with two or more unfound
targets it searches the MOS-style model of :mod:`.compiled_multi` (each
simulation draws every unfound target's cell from its own belief; a Look
observes every unfound target; Find(X, Y) is judged for the target most
likely there); with one target left it plans on that target's belief
exactly as a search for one target. With the pomdp_py loop it plans for one
target and the agent drives it one target after another.

``import pomdp_py`` happens in :meth:`PouctPlanner.reset`, not at import time.
"""

from __future__ import annotations

import gc
import random
from dataclasses import fields
from typing import Any

from lcom.api import Planner

from .settings import MAX_TARGETS, PouctConfig
from .tables import tables_for


class PouctPlanner(Planner):
    """PO-UCT over Moves, Look and a pruned set of Find(X, Y) (see :mod:`.policy`).

    Its options are :attr:`config` (a :class:`.settings.PouctConfig`), read where they are used;
    :attr:`search` is the loop ``search=auto`` resolves to, :attr:`model` the planning model of the
    last :meth:`reset`.
    """

    def __init__(self, **options):
        """Keyword options: the fields of :class:`.settings.PouctConfig` (their defaults and checks live there)."""
        options.pop("name", None)
        try:
            cfg = PouctConfig(**options)
        except TypeError:
            unknown = sorted(set(options) - {f.name for f in fields(PouctConfig)})
            raise TypeError(f"planner=pouct has no option(s) {unknown}; see plugins/planners/pouct/settings.py") from None
        self.config = cfg
        search = cfg.search
        if search == "auto":  # the compiled loop runs both planning models; rollouts and tree reuse run pomdp_py's
            search = "compiled" if cfg.leaf == "value" and not cfg.tree_reuse else "pomdp_py"
        self.search = search
        self.model = None  # the planning model in use, resolved by reset(): static | evidence
        self.evidence_look = None  # the evidence model's bins and per-bin numbers (planning model evidence)
        self.problem = None
        self.last_num_sims = 0
        self.tree_reused = False  # whether the last plan() started from a reused tree
        self.last_root: list = []  # several targets: (action, visits, value, judged target) of the root's actions

    @property
    def max_targets(self) -> int:
        """Targets planned for at once: the compiled loop's :data:`.settings.MAX_TARGETS`, else one."""
        return MAX_TARGETS if self.search == "compiled" else 1

    # ------------------------------------------------------------ lifecycle
    def planning_model_for(self, problem) -> str:
        """``planner.planning_model`` for ``problem``: auto is evidence where the problem has the fitted model."""
        evidence = getattr(problem, "evidence", None)
        model = self.config.planning_model
        if model == "auto":
            return "static" if evidence is None else "evidence"
        if model == "evidence" and evidence is None:
            raise ValueError(
                "planner.planning_model=evidence needs the fitted evidence model of noise=evidence "
                "(problem.evidence is None); run with noise=evidence, or set planning_model: static (or auto, which "
                "also lets the SPL reference episodes, a perfect sensor without evidence model, plan statically)"
            )
        return model

    def reset(self, problem, seed: int) -> None:
        import pomdp_py

        from .belief import RootBelief
        from .policy import HeuristicPrior
        from .reward import SearchRewardModel
        from .search import LeanPOUCT
        from .transition import SearchTransitionModel

        cfg = self.config
        model = self.planning_model_for(problem)
        self.model, self.problem = model, problem
        random.seed(seed)  # pomdp_py draws from the global stream
        master = random.Random(seed)
        rngs = [random.Random(master.getrandbits(64)) for _ in range(3)]  # observation model, policy, root sampler
        gamma = float(problem.discount if cfg.discount is None else cfg.discount)
        self._track = not getattr(problem, "repeat_looks_informative", True)
        models = self._evidence_models if model == "evidence" else self._static_models
        self._tables, self._actions, self._obs, Om, self._policy = models(problem, rngs, gamma)
        T = self._T = SearchTransitionModel(self._tables, track_looks=self._track)
        R = SearchRewardModel(problem.rewards)
        self._prior = HeuristicPrior(self._policy, cfg.prior_visits, cfg.prior_bonus) if cfg.prior_visits > 0 else None
        self._root = RootBelief(rngs[2])
        self._agent = pomdp_py.Agent(self._root, self._policy, T, Om, R)
        self._agent.add_attr("tree", None)
        self._wrong_finds, self._found_before = 0, None  # several targets: the episode's wrong Finds so far
        self._pouct = LeanPOUCT(
            transition=T,
            observation=Om,
            reward=R,
            policy=self._policy,
            max_depth=cfg.max_depth,
            discount_factor=gamma,
            rollout_depth=cfg.rollout_depth,
            leaf=cfg.leaf,
            search=self.search,
            action_prior=self._prior,
            planning_time=-1.0 if cfg.planning_time is None else cfg.planning_time,
            num_sims=-1 if cfg.num_sims is None else cfg.num_sims,
            exploration_const=cfg.exploration_const,
            num_visits_init=cfg.num_visits_init,
            value_init=cfg.value_init,
        )
        self._expected_pose: int | None = None
        self._looks_here, self._last_pose = 0, None
        self.last_num_sims = 0
        self.tree_reused = False

    def _policy_options(self, problem, gamma: float) -> dict:
        """The policy options both planning models take: R, γ, the leaf value's scale, the Look pruning."""
        cfg = self.config
        return dict(rewards=problem.rewards, gamma=gamma, leaf_scale=cfg.leaf_scale,
                    prune_spent_looks=cfg.prune_spent_looks, rollouts=cfg.leaf == "rollout", track_looks=self._track)

    def _static_models(self, problem, rngs, gamma: float):
        """Planning model ``static``: a look simulated with the fixed fan sensor (σ, ε_TPR, ε_TNR) of
        ``problem.planning_noise`` (docs/design.md §4). Returns the tables, action space, observation space,
        observation model and policy."""
        from .actions import ActionSpace
        from .observation import FanObservationModel, ObservationSpace
        from .policy import SearchPolicyModel

        cfg = self.config
        self.evidence_look = None
        t = tables_for(problem)
        actions, space = ActionSpace(t.width), ObservationSpace(t.n_cells)
        policy = SearchPolicyModel(t, actions, rngs[1], cfg.rollout, cfg.rollout_epsilon, cfg.view_fraction,
                                   **self._policy_options(problem, gamma))
        return t, actions, space, FanObservationModel(t, space, rngs[0]), policy

    def _evidence_models(self, problem, rngs, gamma: float):
        """Planning model ``evidence``: a look simulated as (z, confidence bin) from the fitted evidence model
        of ``noise=evidence`` (docs/design.md §4b, docs/planners/pouct.md). Returns what :meth:`_static_models` does."""
        from .actions import ActionSpace
        from .evidence import (
            EvidenceLook,
            EvidenceObservationModel,
            EvidenceObservationSpace,
            EvidencePolicyModel,
            evidence_tables,
        )

        cfg = self.config
        ev = self.evidence_look = EvidenceLook(problem.evidence, problem.delta, cfg.confidence_bins,
                                               cfg.confidence_binning)
        t = evidence_tables(problem, problem.evidence)
        actions, space = ActionSpace(t.width), EvidenceObservationSpace(t.n_cells, ev.n_bins)
        policy = EvidencePolicyModel(t, actions, rngs[1], cfg.rollout, cfg.rollout_epsilon, cfg.view_fraction, ev=ev,
                                     prune_futile_looks=cfg.prune_futile_looks, **self._policy_options(problem, gamma))
        return t, actions, space, EvidenceObservationModel(t, space, rngs[0], ev), policy

    def plan(self, belief, pose):
        if self.problem is None:
            raise RuntimeError("PouctPlanner.plan() called before reset(problem, seed)")
        from pomdp_py.algorithms.po_uct import QNode

        t, agent = self._tables, self._agent
        p = t.pose_index(self.problem.grid.check_pose(pose))
        if self._expected_pose is not None and p != self._expected_pose:
            agent.tree = None  # the robot is not where the model said: the subtree is about another pose
        self.last_root = []
        if hasattr(belief, "beliefs"):  # a FactoredBelief (docs/design.md §9)
            self._found_before = sum(belief.found)
            unfound = belief.unfound()
            if len(unfound) > 1:
                return self._plan_targets(belief, p)
            belief = belief.beliefs[unfound[0]]  # one target left: the search for one target, unchanged
        probs = belief.probs
        self._root.set(probs, p)
        width = t.width
        cfg = self.config
        finds = [y * width + x for x, y in belief.top_k(cfg.find_top_k) if probs[y * width + x] >= cfg.find_min_prob]
        spent = frozenset(t.pose_index(q) for q in getattr(belief, "looked", ())) if self._track else frozenset()
        self._T.root_spent = spent
        self._policy.set_root(probs, finds, len(agent.history), p, spent)
        if self._prior is not None and cfg.prior_bonus > 0:
            skip = self._last_pose == p and self._looks_here >= cfg.max_look_repeats
            self._policy.root_preferred = self._policy.rate_action(probs, pose, skip)
        tree = agent.tree
        self.tree_reused = tree is not None
        if tree is not None:  # a reused root lacks Finds for cells that became likely since
            prior = {} if self._prior is None else dict(self._policy.prior_values(self._root.random(), agent.history))
            for a in self._policy.get_all_actions(None, agent.history):
                if a not in tree:
                    q = prior.get(a)
                    tree[a] = QNode(cfg.num_visits_init, cfg.value_init) if q is None else QNode(cfg.prior_visits, q)
        # The search allocates thousands of tree nodes and no reference cycles
        # that need collecting mid-plan; the cyclic GC's passes over the growing
        # heap cost about a quarter of the plan time. Pause it for the search.
        gc_was_enabled = gc.isenabled()
        gc.disable()
        try:
            action = self._pouct.plan(agent)
        finally:
            if gc_was_enabled:
                gc.enable()
        self.last_num_sims = self._pouct.last_num_sims
        self._expected_pose = p
        return action.core

    def _plan_targets(self, belief, p: int):
        """PO-UCT over several unfound targets (:mod:`.multi`); the compiled loop only."""
        if self.search != "compiled":
            raise ValueError(f"planner=pouct plans for several targets with search=compiled only (this one runs "
                             f"{self.search!r}: leaf=rollout or tree_reuse); use the defaults, or multi=sequential")
        from .multi import plan_multi

        self._agent.tree = None
        gc_was_enabled = gc.isenabled()
        gc.disable()
        try:
            action = plan_multi(self, belief, p, self._wrong_finds)
        finally:
            if gc_was_enabled:
                gc.enable()
        self._expected_pose = p
        return action.core

    def update(self, action: Any, detection, belief, pose) -> None:
        if self.problem is None:
            raise RuntimeError("PouctPlanner.update() called before reset(problem, seed)")
        from .actions import LOOK, MOVE

        t, agent = self._tables, self._agent
        a = self._actions.from_core(action)
        if a.kind == MOVE:
            obs = self._obs.none
        elif a.kind == LOOK and self._track and getattr(belief, "looked", {}).get(pose, 0) > 1:
            obs = self._obs.none  # a repeated view: the core did not count it, nor does the model
        elif a.kind == LOOK:
            cell = None if detection is None else detection.cell
            flat = None if cell is None else int(cell[1]) * t.width + int(cell[0])
            if self.evidence_look is not None:  # (z, the bin of the real confidence)
                b = self.evidence_look.bin_of(detection.confidence) if detection is not None else 0
                obs = self._obs.of_detection(flat, b)
            else:
                obs = self._obs.of_detection(flat)
        else:
            obs = self._obs.not_found  # the runner only continues after a failed Find
            if hasattr(belief, "beliefs") and self._found_before is not None and sum(belief.found) == self._found_before:
                self._wrong_finds += 1  # several targets: no target was found by it, so it was wrong
        q = t.pose_index(pose)
        self._looks_here = self._looks_here + 1 if (a.kind == LOOK and self._last_pose == q) else int(a.kind == LOOK)
        self._last_pose = q
        prev = self._expected_pose
        if prev is not None and a.kind == MOVE:
            self._expected_pose = t.next_pose[prev * 4 + a.arg]
        agent.update_history(a, obs)
        reached = t.pose_index(pose) == self._expected_pose
        if self.config.tree_reuse and agent.tree is not None and reached:
            self._pouct.update(agent, a, obs)  # prune to the observed child, or None if never simulated
        else:
            agent.tree = None
