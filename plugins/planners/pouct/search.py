"""pomdp_py's POUCT with a rollout that does not grow the tree.

pomdp_py 1.3.5's ``POUCT._rollout`` adds a tree node, expanded with every
action, at each rollout step. POMCP (Silver & Veness 2010) adds one node per
simulation — the leaf, which pomdp_py's ``_simulate`` already adds — and
rolls out with the rollout policy alone. This subclass keeps pomdp_py's tree
search, UCB1 and backups untouched and overrides only ``_rollout``: same
depth bound and discounting, no node creation, and the models are called
directly (``T``, ``R``, ``O`` of this package) instead of through
``sample_generative_model``.
"""

from __future__ import annotations

import pomdp_py


class LeanPOUCT(pomdp_py.POUCT):
    def __init__(self, *, transition, observation, reward, policy, max_depth: int, discount_factor: float, **kw):
        super().__init__(max_depth=max_depth, discount_factor=discount_factor, rollout_policy=policy, **kw)
        self._lean = (transition.sample, observation.sample, reward.sample, policy.rollout_action)
        self._depth, self._gamma = int(max_depth), float(discount_factor)
        self._policy = policy

    def _rollout(self, state, history, root, depth):
        """Σ_k γ^k R(s_k, a_k) along the rollout policy, from ``depth`` up to ``max_depth``."""
        if self._policy.rollout_kind != "heuristic":
            return self._random_rollout(state, history, depth)
        T, O, R, pick = self._lean
        gamma, max_depth = self._gamma, self._depth
        last_z = history[-1][1].z if history else -2
        total, disc = 0.0, 1.0
        while depth < max_depth and not state.found:
            a = pick(state, last_z)
            nxt = T(state, a)
            total += disc * R(state, a, nxt)
            last_z = O(nxt, a).z
            disc *= gamma
            depth += 1
            state = nxt
        return total

    def _random_rollout(self, state, history, depth):
        T, O, R, _ = self._lean
        policy, gamma, max_depth = self._policy, self._gamma, self._depth
        total, disc = 0.0, 1.0
        while depth < max_depth and not state.found:
            a = policy.rollout(state, history)
            nxt = T(state, a)
            total += disc * R(state, a, nxt)
            history = history + ((a, O(nxt, a)),)
            disc *= gamma
            depth += 1
            state = nxt
        return total
