"""The policy model: which actions the tree considers, the leaf value, the action prior, the rollout policy.

**Leaf value and action prior** (the defaults): :meth:`SearchPolicyModel.leaf_value`
values a leaf from the root belief without sampling, and :class:`HeuristicPrior`
(a pomdp_py ``ActionPrior``) starts each new node's actions at heuristic Q
values (:meth:`SearchPolicyModel.prior_values`), its Finds at the exact
posterior of the simulated looks (:meth:`SearchPolicyModel.find_prob`). See
docs/planners/pouct.md, "How it searches".

**Find(X, Y) kept tractable.** The paper's action space has a Find for every
candidate cell — hundreds of actions per tree node, almost all of them a
sure −1000. The tree instead considers, at each node,

    Moves ∪ {Look} ∪ {Find(c) : c among the ``find_top_k`` most probable cells of
    the root belief, with b(c) ≥ ``find_min_prob``}
        ∪ {Find(z) : z a detection earlier in the simulated history},

so "look, see the object at z, Find(z)" stays plannable for any z while a
node has at most 5 + k + depth actions. Cells outside that set have too
little belief for a Find to pay (a Find at c is worth 2·b(c)·1000 − 1000 in
expectation), and with the paper's exploration constant every action of a
node is tried about equally often, so each hopeless Find in the set would
drag the node's value estimate towards −1000.

**Rollout policy** (``leaf="rollout"`` only; ``rollout="heuristic"``): with probability
ε a uniformly random Move or Look; otherwise, after a simulated detection,
Find the most probable cell of a small rollout belief once it holds at least
``find_threshold`` of the mass, else Look again. The rollout belief covers
the root's 16 most probable cells and the first detected cell, and each
later look multiplies it by the planning model's p(z | o, r) (Find(z) after
one detection would hit the exact cell only ~1 time in 5 at σ ≈ 0.8). Without a detection:
Look when the pose sees a high-belief view; else the Move that
leads towards the nearest such view (a direction field from a reverse BFS
over poses, computed once per plan). "High-belief views" are the poses whose
fan region holds at least ``view_fraction`` of the best view's belief mass.
``rollout="random"`` is pomdp_py's uniform random rollout over the node's
actions, for comparison.

**Deterministic detectors** (``track_looks``: the problem's
``repeat_looks_informative`` is False). A Look from a spent pose — one in the
real belief's ``looked`` (``set_root(spent=...)``) or looked from earlier in
the simulated history (``state.looked``) — carries no information, so it is
valued as its cost alone: its view is left out of the value tables (V walks
to unspent views only), the leaf value at a spent pose is the walk on, the
prior of such a Look is R_look + γ · (walk on), the rollout does not choose
it (and gets nothing from one an ε step takes), and the rate heuristic
(``prior_bonus``) skips spent views. Such a Look leads back to the same
state at cost R_look, so it is worse than whatever follows it (unless every
policy is worth less than looking forever, R_look / (1 − γ)); with
``prune_spent_looks`` (the default) a tree node at a spent pose does not
offer it at all, so that the noise of the simulated returns cannot make the
root pick it. Once spent Looks are gone, a Move into a wall the robot already
faces (the same state at cost R_move) became the planner's way to stall
until the leaf (seen on env=household), so such no-op Moves are pruned too.
With a simulated sensor nothing changes.
"""

from __future__ import annotations

import random

import numpy as np
import pomdp_py

from .actions import LOOK, MOVE, ActionSpace
from .rollout import HeuristicRollout
from .sensor import static_sensor
from .tables import ROLLOUTS, SearchTables
from .values import BeliefValues


class SearchPolicyModel(BeliefValues, HeuristicRollout, pomdp_py.RolloutPolicy):
    """The tree's policy model: its action sets (:mod:`.policy`), values (:mod:`.values`) and rollout (:mod:`.rollout`)."""

    def __init__(
        self,
        tables: SearchTables,
        actions: ActionSpace,
        rng: random.Random,
        rollout: str = "heuristic",
        epsilon: float = 0.2,
        view_fraction: float = 0.8,
        find_threshold: float = 0.5,
        rewards=None,
        gamma: float = 0.9,
        leaf_scale: float = 0.5,
        track_looks: bool = False,
        prune_spent_looks: bool = True,
        rollouts: bool = True,
    ):
        if rollout not in ROLLOUTS:
            raise ValueError(f"unknown rollout {rollout!r}; choose one of {', '.join(ROLLOUTS)}")
        self.t, self.actions, self.rng = tables, actions, rng
        self.rollout_kind, self.epsilon, self.view_fraction = rollout, float(epsilon), float(view_fraction)
        self.rollouts = bool(rollouts)  # False (leaf="value"): no rollout runs, so no direction field per plan
        self.find_threshold = float(find_threshold)
        self.gamma = float(gamma)
        self.leaf_scale = float(leaf_scale)
        self.track_looks = bool(track_looks)
        self.spent_views: frozenset = frozenset()  # pose indices of the real belief's looked views (track_looks)
        # no Look at a spent pose and no Move that leaves the pose unchanged (deterministic detector only)
        self.prune_noops = self.track_looks and bool(prune_spent_looks)
        self._no_look: dict[tuple, tuple] = {}
        from lcom.api import Rewards

        r = Rewards() if rewards is None else rewards  # the one place the paper's rewards are written down
        self.r_move, self.r_look = float(r.move), float(r.look)
        self.r_find, self.r_fail = float(r.find_success), float(r.find_failure)
        self._explore = actions.moves + (actions.look,)
        self._base = self._explore
        self._base_cells: frozenset = frozenset()
        self.find_cells = np.zeros(0, dtype=np.int64)  # the root's Find candidates, in action order
        self.root_len = 0  # length of the real history at the root: the tree's own steps come after it
        self._root_pose = 0
        self.root_preferred = None  # the rate heuristic's action at the root (HeuristicPrior)
        self._with_extra: dict[tuple, tuple] = {}
        self._dist: list[int] = []
        self._toward: list[int] = []
        self._cands: list[tuple[int, int, int, float]] = []
        self.root_probs = np.zeros(0)
        self.set_sensor(static_sensor(tables))  # the paper's fixed sensor; EvidencePolicyModel sets its own

    # ------------------------------------------------------------ per plan
    def set_root(
        self, probs: np.ndarray, find_cells: list[int], history_len: int, pose: int = 0, spent=frozenset()
    ) -> None:
        """Fix the root's Find candidates, value tables and the rollout's direction field for one plan.

        ``spent``: pose indices already looked from (used only with ``track_looks``).
        """
        a = self.actions
        self._root_pose = pose
        self.spent_views = frozenset(spent) if self.track_looks else frozenset()
        self._post_cache: dict = {}
        self._lik1: dict = {}
        self._factors: dict = {}
        self._wcache: dict = {}
        self._move_q: dict = {}
        self._probs_list = probs.tolist()
        self._base = self._explore + tuple(a.find(c) for c in find_cells)
        self._base_cells = frozenset(find_cells)
        self.find_cells = np.asarray(find_cells, dtype=np.int64)
        self.root_len = history_len
        self._with_extra = {}
        self._no_look = {}
        self.root_probs = probs
        self._value_tables(probs)
        if self.rollouts and self.rollout_kind == "heuristic":
            self._direction_field(probs)
            w = self.t.width
            top = np.argsort(-probs, kind="stable")[:16]
            self._cands = [(int(c), int(c) % w, int(c) // w, float(probs[c])) for c in top if probs[c] > 0]

    # ------------------------------------------------------------ leaf value
    def get_all_actions(self, state=None, history=None):
        """A(h): Moves, Look, the root's Find candidates, Find at detections since the root.

        With ``prune_spent_looks`` and a deterministic detector, no Look at a spent pose.
        """
        acts = self._actions_of(history)
        if self.prune_noops:
            p, spent = self._node_spent(state, history)
            return self._pruned(acts, p, spent)
        return acts

    def actions_from(self, state, looks):
        """:meth:`get_all_actions` at a node with ``state`` and the looks ((pose, z, b) triples) since the root."""
        acts = self._actions_from(looks)
        if self.prune_noops:
            p = state.pose
            return self._pruned(acts, p, p in self.spent_views or p in state.looked)
        return acts

    def _pruned(self, acts, p: int, spent: bool):
        key = (acts, p, spent)
        out = self._no_look.get(key)
        if out is None:
            nxt = self._next
            out = self._no_look[key] = tuple(
                a for a in acts
                if not (a.kind == LOOK and spent) and not (a.kind == MOVE and nxt[p * 4 + a.arg] == p)
            )
        return out

    def _node_spent(self, state, history) -> tuple[int, bool]:
        """(pose, whether a Look there repeats an earlier one), from the state or the history replayed."""
        if state is not None:
            return state.pose, state.pose in self.spent_views or state.pose in state.looked
        q, looked = self._root_pose, set()
        if history is not None:
            nxt = self._next
            for i in range(self.root_len, len(history)):
                a = history[i][0]
                if a.kind == MOVE:
                    q = nxt[q * 4 + a.arg]
                elif a.kind == LOOK:
                    looked.add(q)
        return q, q in self.spent_views or q in looked

    def _actions_of(self, history):
        if history is None or len(history) <= self.root_len:
            return self._base
        return self._actions_from(tuple((None, o.z) for _, o in history[self.root_len :] if o.z >= 0))

    def _actions_from(self, looks):
        """The base actions plus Find at each detection (z ≥ 0) among ``looks``, in first-seen order.

        A look is a tuple whose second item is z ((pose, z, b); ``_actions_of`` passes (None, z)): only z is read.
        """
        if not looks:
            return self._base
        base = self._base_cells
        extra = tuple(lk[1] for lk in looks if lk[1] >= 0 and lk[1] not in base)
        if not extra:
            return self._base
        acts = self._with_extra.get(extra)
        if acts is None:
            seen: list[int] = []
            for z in extra:
                if z not in seen:
                    seen.append(z)
            acts = self._base + tuple(self.actions.find(z) for z in seen)
            self._with_extra[extra] = acts
        return acts


class HeuristicPrior(pomdp_py.ActionPrior):
    """pomdp_py ActionPrior: every new node starts each Move, Look and root Find at its heuristic Q.

    Q(Move d) = R_move + γ V(T(p, d)), Q(Look) = the look value with the
    node's own looks folded in, Q(Find c) = b(c) R_find + (1 − b(c)) R_fail
    (see :meth:`SearchPolicyModel.prior_values`), each worth ``visits``
    pseudo-visits. The search then refines them with real simulations: an
    action whose simulated returns beat the heuristic overtakes it after a
    few dozen visits. Find(z) at a simulated detection gets no prior (UCB
    tries it first).
    """

    def __init__(self, policy: SearchPolicyModel, visits: int, bonus: float = 0.0):
        self.policy, self.visits, self.bonus = policy, int(visits), float(bonus)

    def get_preferred_actions(self, state, history):
        n, policy = self.visits, self.policy
        out = [(a, n, q) for a, q in policy.prior_values(state, history)]
        pref = policy.root_preferred
        if pref is not None and (history is None or len(history) <= policy.root_len):
            out = [(a, n, q + self.bonus if a is pref else q) for a, n, q in out]
        return out

    def preferred_from(self, state, looks, failed):
        """:meth:`get_preferred_actions` at a node below the root, given its looks and failed Finds."""
        n = self.visits
        return [(a, n, q) for a, q in self.policy.prior_values_from(state, looks, failed)]
