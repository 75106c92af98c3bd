"""T(s, a, s') of docs/design.md §2: deterministic.

Move(d): turn to d, step one cell if it is free (a table lookup). Look: the
identity. Find(c): the identity, except Find at o_d, which ends the episode
(``found``, absorbing). The object is static, so o_d never changes.

Deterministic detectors (``track_looks``, set when the problem's
``repeat_looks_informative`` is False): a second look from one pose returns
the first look's observation, and the core does not count it again. The
state then records the poses looked from since the root (``looked``), and a
Look from a pose that is spent — in the real belief's ``looked``
(``root_spent``, set per plan) or in ``state.looked`` — leads to the same
state flagged ``repeat``, whose Look observation carries no information
(:class:`.observation.FanObservationModel`). With a simulated sensor Look
stays the identity, exactly as before.
"""

from __future__ import annotations

import pomdp_py

from .actions import FIND, LOOK, MOVE
from .state import SearchState
from .tables import SearchTables


class SearchTransitionModel(pomdp_py.TransitionModel):
    def __init__(self, tables: SearchTables, track_looks: bool = False):
        self.next_pose = tables.next_pose
        self.track_looks = bool(track_looks)
        self.root_spent: frozenset = frozenset()  # pose indices looked from in the real episode

    def sample(self, state, action, **kwargs):
        if state.found:
            return state
        kind = action.kind
        if kind == MOVE:
            succ = state.succ
            if succ is None:
                succ = state.succ = [None] * 6
            nxt = succ[action.arg]
            if nxt is None:
                nxt = succ[action.arg] = SearchState(
                    self.next_pose[state.pose * 4 + action.arg], state.target, False, state.looked
                )
            return nxt
        if kind == FIND and action.arg == state.target:
            succ = state.succ
            if succ is None:
                succ = state.succ = [None] * 6
            if succ[4] is None:
                succ[4] = SearchState(state.pose, state.target, True)
            return succ[4]
        if kind == LOOK and self.track_looks:
            return self._look(state)
        return state  # states are immutable: Look and a failed Find share the object

    def _look(self, state):
        if state.repeat:
            return state  # already a repeat at this pose: another look is one more
        succ = state.succ
        if succ is None:
            succ = state.succ = [None] * 6
        nxt = succ[5]
        if nxt is None:
            p, looked = state.pose, state.looked
            if p in looked or p in self.root_spent:
                nxt = SearchState(p, state.target, False, looked, True)
            else:
                nxt = SearchState(p, state.target, False, looked | {p})
            succ[5] = nxt
        return nxt

    def is_spent(self, pose: int, looked=()) -> bool:
        """Whether a Look from ``pose`` would repeat an earlier one (always False with a simulated sensor)."""
        return self.track_looks and (pose in self.root_spent or pose in looked)

    def probability(self, next_state, state, action, **kwargs) -> float:
        return 1.0 if next_state == self.sample(state, action) else 0.0

    def argmax(self, state, action, **kwargs):
        return self.sample(state, action)
