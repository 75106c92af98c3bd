"""lcom.model.actions: the action types and the text a trace prints for each (read back by lcom.tools.replay)."""

from lcom.model.actions import LOOK, MOVES, Find, Look, Move
from lcom.model.grid import Direction
from lcom.tools.replay import parse_action


def test_the_trace_text_of_each_action():
    assert [str(m) for m in MOVES] == ["Move(N)", "Move(E)", "Move(S)", "Move(W)"]
    assert str(LOOK) == "Look" and LOOK == Look()
    assert str(Find(3, 1)) == "Find(3,1)"
    assert Find(3, 1).cell == (3, 1)


def test_moves_are_one_per_direction_in_direction_order():
    assert MOVES == tuple(Move(d) for d in (Direction.N, Direction.E, Direction.S, Direction.W))


def test_trace_text_round_trips_through_replay():
    for a in [*MOVES, LOOK, Find(0, 7), Find(12, 3)]:
        assert parse_action(str(a)) == a
