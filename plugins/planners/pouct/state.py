"""The POMDP state s = (o_d, r) of docs/design.md §2, as an immutable hashable pomdp_py State.

``pose`` is the robot pose index ``flat(x, y) * 4 + θ`` (fully observed),
``target`` the target's flat cell o_d (hidden), ``found`` whether a Find at
o_d has ended the episode (an absorbing state: reward 0 ever after). The hash
is computed once: states are created on every simulated Move.

With a deterministic detector (``problem.repeat_looks_informative`` False) a
simulated state also carries the poses looked from since the root
(``looked``, a frozenset) and whether the action that led to it was a Look
from a spent pose (``repeat``): the observation model returns no
information for such a Look (see :mod:`.transition`). With a simulated
sensor both stay empty/False and the state is the plain (o_d, r, found).
"""

from __future__ import annotations

import pomdp_py

_EMPTY: frozenset = frozenset()


class SearchState(pomdp_py.State):
    __slots__ = ("pose", "target", "found", "looked", "repeat", "succ", "_hash")

    def __init__(self, pose: int, target: int, found: bool = False, looked: frozenset = _EMPTY, repeat: bool = False):
        self.pose = pose
        self.target = target
        self.found = found
        self.looked = looked
        self.repeat = repeat
        self.succ = None  # memoised successors, filled by the transition model
        h = (pose * 1_000_003 + target) * 2 + found
        self._hash = h if not looked and not repeat else hash((h, looked, repeat))

    def __hash__(self) -> int:
        return self._hash

    def __eq__(self, other) -> bool:
        return (
            isinstance(other, SearchState)
            and other._hash == self._hash
            and other.pose == self.pose
            and other.target == self.target
            and other.found == self.found
            and other.looked == self.looked
            and other.repeat == self.repeat
        )

    def __repr__(self) -> str:
        extra = f", looked={sorted(self.looked)}, repeat={self.repeat}" if self.looked or self.repeat else ""
        return f"SearchState(pose={self.pose}, target={self.target}, found={self.found}{extra})"
