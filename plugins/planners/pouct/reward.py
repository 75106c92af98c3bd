"""R(s, a) of docs/design.md §2: Move −2, Look −1, Find +1000 at o_d and −1000 elsewhere.

After the episode has ended (``found``) every action earns 0.
"""

from __future__ import annotations

import pomdp_py

from lcom.api import Rewards

from .actions import FIND, MOVE


class SearchRewardModel(pomdp_py.RewardModel):
    def __init__(self, rewards: Rewards):
        self.move, self.look = float(rewards.move), float(rewards.look)
        self.success, self.failure = float(rewards.find_success), float(rewards.find_failure)

    def sample(self, state, action, next_state, **kwargs) -> float:
        if state.found:
            return 0.0
        kind = action.kind
        if kind == MOVE:
            return self.move
        if kind == FIND:
            return self.success if action.arg == state.target else self.failure
        return self.look

    def argmax(self, state, action, next_state, **kwargs) -> float:
        return self.sample(state, action, next_state)
