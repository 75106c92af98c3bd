"""pomdp_py Actions mirroring :mod:`lcom.model.actions`, interned so that tree lookups are cheap.

Every action exists once per episode (:class:`ActionSpace` hands out the
same object for the same action), so equality and hashing are by identity,
with CPython's C-level ``object`` slots: PO-UCT looks actions up in its tree
nodes ~100 times per simulation, and a Python-level ``__hash__`` alone cost
a fifth of the search time. ``key`` is a unique small int (for sorting and
printing). Each action knows the core action it stands for (``core``):
``plan()`` returns core actions. ``kind`` is MOVE, LOOK or FIND; ``arg`` the direction or the flat
cell of a Find.
"""

from __future__ import annotations

import pomdp_py

from lcom.api import LOOK as CORE_LOOK
from lcom.api import MOVES as CORE_MOVES
from lcom.api import Find, Look, Move

MOVE, LOOK, FIND = 0, 1, 2


class PlanAction(pomdp_py.Action):
    __slots__ = ("kind", "arg", "core", "key")

    # Identity semantics at C speed (the objects are interned by ActionSpace).
    __hash__ = object.__hash__
    __eq__ = object.__eq__
    __ne__ = object.__ne__

    def __init__(self, kind: int, arg: int, core):
        self.kind, self.arg, self.core = kind, arg, core
        self.key = arg if kind == MOVE else (4 if kind == LOOK else 5 + arg)

    def __repr__(self) -> str:
        return str(self.core)

    __str__ = __repr__


class ActionSpace:
    """The interned actions of one map: 4 Moves, Look, and Find(c) for each cell c."""

    def __init__(self, width: int):
        self.width = width
        self.moves = tuple(PlanAction(MOVE, m.direction, m) for m in CORE_MOVES)
        self.look = PlanAction(LOOK, -1, CORE_LOOK)
        self._finds: dict[int, PlanAction] = {}

    def find(self, flat: int) -> PlanAction:
        a = self._finds.get(flat)
        if a is None:
            a = PlanAction(FIND, flat, Find(flat % self.width, flat // self.width))
            self._finds[flat] = a
        return a

    def from_core(self, action) -> PlanAction:
        """The planner's action for a core :mod:`lcom.model.actions` action."""
        if isinstance(action, Move):
            return self.moves[int(action.direction)]
        if isinstance(action, Look):
            return self.look
        if isinstance(action, Find):
            return self.find(int(action.y) * self.width + int(action.x))
        raise TypeError(f"not an lcom action: {action!r}; expected Move, Look or Find")
