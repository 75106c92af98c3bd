"""Actions of the search POMDP (docs/design.md §2): Move(DIR), Look, Find(X, Y)."""

from __future__ import annotations

from dataclasses import dataclass

from lcom.model.grid import Direction


@dataclass(frozen=True)
class Move:
    """Turn to ``direction``, then step one cell if that cell is free."""

    direction: int

    def __str__(self) -> str:
        return f"Move({Direction(self.direction).name})"


@dataclass(frozen=True)
class Look:
    """Observe from the current pose with the detector."""

    def __str__(self) -> str:
        return "Look"


@dataclass(frozen=True)
class Find:
    """Declare the target at cell (x, y); ends the episode if right."""

    x: int
    y: int

    @property
    def cell(self) -> tuple[int, int]:
        return (self.x, self.y)

    def __str__(self) -> str:
        return f"Find({self.x},{self.y})"


Action = Move | Look | Find
MOVES = tuple(Move(int(d)) for d in Direction)
LOOK = Look()

