"""The POMDP state s = (o_d, r) of DESIGN.md §2, as an immutable hashable pomdp_py State.

``pose`` is the robot pose index ``flat(x, y) * 4 + θ`` (fully observed),
``target`` the target's flat cell o_d (hidden), ``found`` whether a Find at
o_d has ended the episode (an absorbing state: reward 0 ever after). The hash
is computed once: states are created on every simulated Move.
"""

from __future__ import annotations

import pomdp_py


class SearchState(pomdp_py.State):
    __slots__ = ("pose", "target", "found", "succ", "_hash")

    def __init__(self, pose: int, target: int, found: bool = False):
        self.pose = pose
        self.target = target
        self.found = found
        self.succ = None  # memoised successors, filled by the transition model
        self._hash = (pose * 1_000_003 + target) * 2 + found

    def __hash__(self) -> int:
        return self._hash

    def __eq__(self, other) -> bool:
        return isinstance(other, SearchState) and other._hash == self._hash

    def __repr__(self) -> str:
        return f"SearchState(pose={self.pose}, target={self.target}, found={self.found})"
