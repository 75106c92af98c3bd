"""``planner=pouct``: PO-UCT (pomdp_py) on the search POMDP with lean models.

The paper's planner (docs/design.md §8) keeps PO-UCT with depth 3 and γ = 0.9,
and adds three defaults measured to make it search well (docs/pouct.md):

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

``import pomdp_py`` happens in :meth:`PouctPlanner.reset`, not at import time.
"""

from __future__ import annotations

import gc
import math
import random
from typing import Any

from lcom.interfaces import Planner

from .tables import ROLLOUTS, tables_for

# the search loop (see .search): compiled (numba, arrays), fast (Python over pomdp_py's tree), pomdp_py's own;
# auto: compiled where it applies (leaf=value, no tree reuse), else fast
SEARCHES = ("auto", "compiled", "fast", "pomdp_py")
LEAVES = ("value", "rollout")
# the model the simulated looks follow: static (the paper's fixed σ, ε_TPR, ε_TNR), evidence (the fitted
# (z, c) model of noise=evidence, the confidence in bins; docs/pouct.md), auto: evidence when the problem has it
PLANNING_MODELS = ("auto", "static", "evidence")


class PouctPlanner(Planner):
    """PO-UCT over Moves, Look and a pruned set of Find(X, Y) (see :mod:`.policy`)."""

    def __init__(
        self,
        max_depth: int = 3,
        exploration_const: float = 100.0,
        num_sims: int | None = 2000,
        planning_time: float | None = None,
        discount: float | None = None,
        find_top_k: int = 3,
        find_min_prob: float = 0.3,
        rollout: str = "heuristic",
        rollout_epsilon: float = 0.2,
        rollout_depth: int = 10,
        view_fraction: float = 0.8,
        num_visits_init: int = 0,
        value_init: float = 0.0,
        tree_reuse: bool = False,
        leaf: str = "value",
        prior_visits: int = 10,
        leaf_scale: float = 0.5,
        prior_bonus: float = 0.0,
        max_look_repeats: int = 3,
        prune_spent_looks: bool = True,
        search: str = "auto",
        planning_model: str = "auto",
        confidence_bins: int = 3,
        confidence_binning: str = "info",
        prune_futile_looks: bool = True,
    ):
        if isinstance(max_depth, bool) or not isinstance(max_depth, int) or max_depth < 1:
            raise ValueError(f"max_depth must be an integer >= 1 (the paper uses 3), got {max_depth!r}")
        if num_sims is None and planning_time is None:
            raise ValueError("the planner needs a budget: set num_sims (reproducible) or planning_time (seconds)")
        if num_sims is not None and (isinstance(num_sims, bool) or not isinstance(num_sims, int) or num_sims < 1):
            raise ValueError(f"num_sims must be a positive integer or null, got {num_sims!r}")
        if planning_time is not None and not (float(planning_time) > 0 and math.isfinite(float(planning_time))):
            raise ValueError(f"planning_time must be a positive number of seconds or null, got {planning_time!r}")
        if not (float(exploration_const) >= 0 and math.isfinite(float(exploration_const))):
            raise ValueError(f"exploration_const must be a finite number >= 0, got {exploration_const!r}")
        if discount is not None and not 0.0 < float(discount) <= 1.0:
            raise ValueError(f"discount must be in (0, 1] or null (take the problem's), got {discount!r}")
        if isinstance(find_top_k, bool) or not isinstance(find_top_k, int) or find_top_k < 1:
            raise ValueError(f"find_top_k must be an integer >= 1, got {find_top_k!r}")
        if not 0.0 <= float(find_min_prob) <= 1.0:
            raise ValueError(f"find_min_prob must be a probability in [0, 1], got {find_min_prob!r}")
        if rollout not in ROLLOUTS:
            raise ValueError(f"unknown rollout {rollout!r}; choose one of {', '.join(ROLLOUTS)}")
        if not 0.0 <= float(rollout_epsilon) <= 1.0:
            raise ValueError(f"rollout_epsilon must be a probability in [0, 1], got {rollout_epsilon!r}")
        if isinstance(rollout_depth, bool) or not isinstance(rollout_depth, int) or rollout_depth < 0:
            raise ValueError(f"rollout_depth must be an integer >= 0 (steps past max_depth), got {rollout_depth!r}")
        if not 0.0 < float(view_fraction) <= 1.0:
            raise ValueError(f"view_fraction must be in (0, 1], got {view_fraction!r}")
        if isinstance(num_visits_init, bool) or not isinstance(num_visits_init, int) or num_visits_init < 0:
            raise ValueError(f"num_visits_init must be an integer >= 0, got {num_visits_init!r}")
        if leaf not in LEAVES:
            raise ValueError(f"unknown leaf {leaf!r}; choose one of {', '.join(LEAVES)}")
        if isinstance(prior_visits, bool) or not isinstance(prior_visits, int) or prior_visits < 0:
            raise ValueError(f"prior_visits must be an integer >= 0 (0: no action prior), got {prior_visits!r}")
        if not 0.0 < float(leaf_scale) <= 1.0:
            raise ValueError(f"leaf_scale must be in (0, 1], got {leaf_scale!r}")
        if not (float(prior_bonus) >= 0 and math.isfinite(float(prior_bonus))):
            raise ValueError(f"prior_bonus must be a finite number >= 0, got {prior_bonus!r}")
        if isinstance(max_look_repeats, bool) or not isinstance(max_look_repeats, int) or max_look_repeats < 1:
            raise ValueError(f"max_look_repeats must be an integer >= 1, got {max_look_repeats!r}")
        if search not in SEARCHES:
            raise ValueError(f"unknown search {search!r}; choose one of {', '.join(SEARCHES)}")
        if planning_model not in PLANNING_MODELS:
            raise ValueError(f"unknown planning_model {planning_model!r}; choose one of {', '.join(PLANNING_MODELS)}")
        if isinstance(confidence_bins, bool) or not isinstance(confidence_bins, int) or confidence_bins < 1:
            raise ValueError(f"confidence_bins must be an integer >= 1, got {confidence_bins!r}")
        from .evidence import BINNINGS

        if confidence_binning not in BINNINGS:
            raise ValueError(f"unknown confidence_binning {confidence_binning!r}; choose one of {', '.join(BINNINGS)}")
        if search == "compiled" and planning_model == "evidence":
            raise ValueError("search='compiled' supports planning_model='static' only; "
                             "set search: fast (or auto) for planning_model: evidence")
        if search == "compiled" and (leaf != "value" or tree_reuse):
            raise ValueError(
                "search='compiled' supports leaf='value' without tree_reuse; "
                f"got leaf={leaf!r}, tree_reuse={tree_reuse!r}: set search='fast' (or 'auto')"
            )
        self._search_auto = search == "auto"
        if search == "auto":
            search = "fast" if planning_model == "evidence" else ("compiled" if leaf == "value" and not tree_reuse else "fast")
        self.search = search  # for planning_model=auto, reset() may switch compiled to fast (evidence)
        self._search_static = search
        self.planning_model = planning_model
        self.confidence_bins = confidence_bins
        self.confidence_binning = confidence_binning
        self.prune_futile_looks = bool(prune_futile_looks)
        self.model = None  # the planning model in use, resolved by reset(): static | evidence
        self.evidence_look = None  # the evidence model's bins and per-bin numbers (planning model evidence)
        self.prune_spent_looks = bool(prune_spent_looks)
        self.prior_bonus = float(prior_bonus)
        self.max_look_repeats = max_look_repeats
        self.leaf = leaf
        self.leaf_scale = float(leaf_scale)
        self.prior_visits = prior_visits
        self.max_depth = max_depth
        self.exploration_const = float(exploration_const)
        self.num_sims = num_sims
        self.planning_time = None if planning_time is None else float(planning_time)
        self.discount = None if discount is None else float(discount)
        self.find_top_k = find_top_k
        self.find_min_prob = float(find_min_prob)
        self.rollout = rollout
        self.rollout_epsilon = float(rollout_epsilon)
        self.rollout_depth = rollout_depth
        self.view_fraction = float(view_fraction)
        self.num_visits_init = num_visits_init
        self.value_init = float(value_init)
        self.tree_reuse = bool(tree_reuse)
        self.problem = None
        self.last_num_sims = 0
        self.tree_reused = False  # whether the last plan() started from a reused tree

    # ------------------------------------------------------------ lifecycle
    def reset(self, problem, seed: int) -> None:
        import pomdp_py

        from .actions import ActionSpace
        from .belief import RootBelief
        from .observation import FanObservationModel, ObservationSpace
        from .policy import HeuristicPrior, SearchPolicyModel
        from .reward import SearchRewardModel
        from .search import LeanPOUCT
        from .transition import SearchTransitionModel

        evidence = getattr(problem, "evidence", None)
        model = self.planning_model
        if model == "auto":
            model = "static" if evidence is None else "evidence"
        if model == "evidence" and evidence is None:
            raise ValueError(
                "planner.planning_model=evidence needs the fitted evidence model of noise=evidence "
                "(problem.evidence is None); run with noise=evidence, or set planning_model: static (or auto, which "
                "also lets the SPL reference episodes, a perfect sensor without evidence model, plan statically)"
            )
        search = self._search_static
        if model == "evidence" and search == "compiled":
            if not self._search_auto:
                raise ValueError("search='compiled' supports the static planning model only, and the problem has "
                                 "noise=evidence (planning_model auto -> evidence): set search: fast (or auto), "
                                 "or planning_model: static")
            search = "fast"
        self.search, self.model = search, model
        self.problem = problem
        random.seed(seed)  # pomdp_py draws from the global stream
        master = random.Random(seed)
        rngs = [random.Random(master.getrandbits(64)) for _ in range(3)]
        gamma = problem.discount if self.discount is None else self.discount
        kw = dict(rewards=problem.rewards, gamma=float(gamma), leaf_scale=self.leaf_scale,
                  prune_spent_looks=self.prune_spent_looks, rollouts=self.leaf == "rollout")
        self._track = not getattr(problem, "repeat_looks_informative", True)
        if model == "evidence":
            from .evidence import (
                EvidenceLook,
                EvidenceObservationModel,
                EvidenceObservationSpace,
                EvidencePolicyModel,
                evidence_tables,
            )

            ev = self.evidence_look = EvidenceLook(evidence, problem.delta, self.confidence_bins, self.confidence_binning)
            t = self._tables = evidence_tables(problem, evidence)
            self._actions = ActionSpace(t.width)
            self._obs = EvidenceObservationSpace(t.n_cells, ev.n_bins)
            Om = EvidenceObservationModel(t, self._obs, rngs[0], ev)
            self._policy = EvidencePolicyModel(t, self._actions, rngs[1], self.rollout, self.rollout_epsilon,
                                               self.view_fraction, track_looks=self._track, ev=ev,
                                               prune_futile_looks=self.prune_futile_looks, **kw)
        else:
            self.evidence_look = None
            t = self._tables = tables_for(problem)
            self._actions = ActionSpace(t.width)
            self._obs = ObservationSpace(t.n_cells)
            Om = FanObservationModel(t, self._obs, rngs[0])
            self._policy = SearchPolicyModel(t, self._actions, rngs[1], self.rollout, self.rollout_epsilon,
                                             self.view_fraction, track_looks=self._track, **kw)
        T = self._T = SearchTransitionModel(t, track_looks=self._track)
        R = SearchRewardModel(problem.rewards)
        self._prior = HeuristicPrior(self._policy, self.prior_visits, self.prior_bonus) if self.prior_visits > 0 else None
        self._root = RootBelief(rngs[2])
        self._agent = pomdp_py.Agent(self._root, self._policy, T, Om, R)
        self._agent.add_attr("tree", None)
        self._pouct = LeanPOUCT(
            transition=T,
            observation=Om,
            reward=R,
            policy=self._policy,
            max_depth=self.max_depth,
            discount_factor=float(gamma),
            rollout_depth=self.rollout_depth,
            leaf=self.leaf,
            search=self.search,
            action_prior=self._prior,
            planning_time=-1.0 if self.planning_time is None else self.planning_time,
            num_sims=-1 if self.num_sims is None else self.num_sims,
            exploration_const=self.exploration_const,
            num_visits_init=self.num_visits_init,
            value_init=self.value_init,
        )
        self._expected_pose: int | None = None
        self._looks_here, self._last_pose = 0, None
        self.last_num_sims = 0
        self.tree_reused = False

    def plan(self, belief, pose):
        if self.problem is None:
            raise RuntimeError("PouctPlanner.plan() called before reset(problem, seed)")
        from pomdp_py.algorithms.po_uct import QNode

        t, agent = self._tables, self._agent
        p = t.pose_index(self.problem.grid.check_pose(pose))
        if self._expected_pose is not None and p != self._expected_pose:
            agent.tree = None  # the robot is not where the model said: the subtree is about another pose
        probs = belief.probs
        self._root.set(probs, p)
        width = t.width
        finds = [y * width + x for x, y in belief.top_k(self.find_top_k) if probs[y * width + x] >= self.find_min_prob]
        spent = frozenset(t.pose_index(q) for q in getattr(belief, "looked", ())) if self._track else frozenset()
        self._T.root_spent = spent
        self._policy.set_root(probs, finds, len(agent.history), p, spent)
        if self._prior is not None and self.prior_bonus > 0:
            skip = self._last_pose == p and self._looks_here >= self.max_look_repeats
            self._policy.root_preferred = self._policy.rate_action(probs, pose, skip)
        tree = agent.tree
        self.tree_reused = tree is not None
        if tree is not None:  # a reused root lacks Finds for cells that became likely since
            prior = {} if self._prior is None else dict(self._policy.prior_values(self._root.random(), agent.history))
            for a in self._policy.get_all_actions(None, agent.history):
                if a not in tree:
                    q = prior.get(a)
                    tree[a] = QNode(self.num_visits_init, self.value_init) if q is None else QNode(self.prior_visits, q)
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
        q = t.pose_index(pose)
        self._looks_here = self._looks_here + 1 if (a.kind == LOOK and self._last_pose == q) else int(a.kind == LOOK)
        self._last_pose = q
        prev = self._expected_pose
        if prev is not None and a.kind == MOVE:
            self._expected_pose = t.next_pose[prev * 4 + a.arg]
        agent.update_history(a, obs)
        reached = t.pose_index(pose) == self._expected_pose
        if self.tree_reuse and agent.tree is not None and reached:
            self._pouct.update(agent, a, obs)  # prune to the observed child, or None if never simulated
        else:
            agent.tree = None
