"""pomdp_py's POUCT with a rollout that does not grow the tree and looks further ahead.

pomdp_py 1.3.5's ``POUCT._rollout`` adds a tree node, expanded with every
action, at each rollout step, and stops at the tree's depth bound. POMCP
(Silver & Veness 2010) adds one node per simulation — the leaf, which
pomdp_py's ``_simulate`` already adds — and rolls out with the rollout
policy alone, to the discount horizon. This subclass keeps pomdp_py's tree
search, UCB1 and backups untouched and overrides only ``_rollout``:

* no node creation;
* the rollout runs ``rollout_depth`` steps past the tree's bound
  (``max_depth``), or until a Find succeeds. With depth 3 alone, a target
  five Moves away is beyond every simulated Look, all actions then look
  alike, and the cheapest (Look) wins wherever the robot stands;
* the heuristic rollout steps on plain ints — the same T (``next_pose``
  table), R (this problem's rewards) and fan-sensor sampler
  (``FanObservationModel.sample_look``) as the tree, without allocating
  states.

* a simulation that reaches the depth bound on an existing path is
  evaluated by a rollout from there, instead of pomdp_py's 0: with
  deterministic Moves the top of the tree fills up after a few hundred
  simulations, and from then on pomdp_py would credit no path with anything
  beyond 4 steps (``_simulate`` is overridden for that one check only and
  hands every other call to pomdp_py's).

``rollout_depth=0`` restores pomdp_py's horizon and its leaf values.

With a deterministic detector (the policy's ``track_looks``) the heuristic
rollout keeps the set of poses looked from (the real belief's spent views,
the tree path's ``state.looked``, its own looks): it does not choose a Look
from a spent pose, and one taken by an ε step costs R_look and observes
nothing.
"""

from __future__ import annotations

import pomdp_py

from .actions import LOOK, MOVE


class LeanPOUCT(pomdp_py.POUCT):
    def __init__(
        self, *, transition, observation, reward, policy, max_depth: int, discount_factor: float,
        rollout_depth: int = 0, leaf: str = "rollout", **kw,
    ):
        super().__init__(max_depth=max_depth, discount_factor=discount_factor, rollout_policy=policy, **kw)
        self._leaf_value = policy.leaf_value if leaf == "value" else None
        self._T, self._O, self._R, self._policy = transition, observation, reward, policy
        self._max_depth_ = int(max_depth)
        self._horizon = int(max_depth) + int(rollout_depth)
        self._gamma = float(discount_factor)

    def _simulate(self, state, history, root, parent, observation, depth):
        if depth > self._max_depth_:
            if self._leaf_value is not None:
                return self._leaf_value(state, history)
            if self._horizon > depth:
                return self._rollout(state, history, root, depth)
        return pomdp_py.POUCT._simulate(self, state, history, root, parent, observation, depth)

    def _rollout(self, state, history, root, depth):
        """Σ_k γ^k R(s_k, a_k) along the rollout policy, from ``depth`` up to ``max_depth + rollout_depth``.

        With ``leaf="value"`` a new node is valued by the belief heuristic
        instead (:meth:`SearchPolicyModel.leaf_value`): no sampling, so no
        variance from the rollout.
        """
        if self._leaf_value is not None:
            return self._leaf_value(state, history)
        if self._policy.rollout_kind != "heuristic":
            return self._random_rollout(state, history, depth)
        if state.found:
            return 0.0
        pick, look = self._policy.rollout_step, self._O.sample_look
        detect, find, look_action = self._policy.detection_update, self._policy.actions.find, self._policy.actions.look
        next_pose, R = self._T.next_pose, self._R
        r_move, r_look, r_win, r_lose = R.move, R.look, R.success, R.failure
        gamma, horizon = self._gamma, self._horizon
        pose, target = state.pose, state.target
        last_z = history[-1][1].z if history else -2
        post = None  # the rollout's belief over candidate cells, after its first detection
        total, disc = 0.0, 1.0
        track = self._policy.track_looks
        spent = set(self._policy._spent) | set(state.looked) if track else None
        while depth < horizon:
            if last_z >= 0 or (post is not None and last_z == -1):
                post, cell = detect(post, pose, last_z)
                if cell >= 0:
                    a = find(cell)
                elif track and pose in spent:  # looking again here would repeat: move on
                    a = pick(pose, last_z, True)
                else:
                    a = look_action
            else:
                a = pick(pose, last_z, True) if track and pose in spent else pick(pose, last_z)
            kind = a.kind
            if kind == MOVE:
                pose = next_pose[pose * 4 + a.arg]
                total += disc * r_move
                last_z = -2
            elif kind == LOOK:
                total += disc * r_look
                if track:
                    if pose in spent:
                        last_z = -2  # a repeated view: no information
                    else:
                        spent.add(pose)
                        last_z = look(pose, target).z
                else:
                    last_z = look(pose, target).z
            elif a.arg == target:  # FIND at o_d: the episode ends
                return total + disc * r_win
            else:
                total += disc * r_lose
                last_z, post = -3, None
            disc *= gamma
            depth += 1
        return total

    def _random_rollout(self, state, history, depth):
        T, Om, R, policy = self._T, self._O, self._R, self._policy
        gamma, horizon = self._gamma, self._horizon
        total, disc = 0.0, 1.0
        while depth < horizon and not state.found:
            a = policy.rollout(state, history)
            nxt = T.sample(state, a)
            total += disc * R.sample(state, a, nxt)
            history = history + ((a, Om.sample(nxt, a)),)
            disc *= gamma
            depth += 1
            state = nxt
        return total

