"""T(s, a, s') of DESIGN.md §2: deterministic.

Move(d): turn to d, step one cell if it is free (a table lookup). Look: the
identity. Find(c): the identity, except Find at o_d, which ends the episode
(``found``, absorbing). The object is static, so o_d never changes.
"""

from __future__ import annotations

import pomdp_py

from .actions import FIND, MOVE
from .state import SearchState
from .tables import SearchTables


class SearchTransitionModel(pomdp_py.TransitionModel):
    def __init__(self, tables: SearchTables):
        self.next_pose = tables.next_pose

    def sample(self, state, action, **kwargs):
        if state.found:
            return state
        kind = action.kind
        if kind == MOVE:
            succ = state.succ
            if succ is None:
                succ = state.succ = [None] * 5
            nxt = succ[action.arg]
            if nxt is None:
                nxt = succ[action.arg] = SearchState(self.next_pose[state.pose * 4 + action.arg], state.target)
            return nxt
        if kind == FIND and action.arg == state.target:
            succ = state.succ
            if succ is None:
                succ = state.succ = [None] * 5
            if succ[4] is None:
                succ[4] = SearchState(state.pose, state.target, True)
            return succ[4]
        return state  # states are immutable: Look and a failed Find share the object

    def probability(self, next_state, state, action, **kwargs) -> float:
        return 1.0 if next_state == self.sample(state, action) else 0.0

    def argmax(self, state, action, **kwargs):
        return self.sample(state, action)
