"""lcom.model.navigation: BFS over poses under T, and the geometric SPL lower bound, against hand counts."""

import pytest

from lcom.model.fan import FanParams, FanTable
from lcom.model.grid import GridMap, Pose
from lcom.model.navigation import bfs, geometric_lower_bound, poses_seeing

CORRIDOR = """
#######
#.....#
#######
"""


def idx(g, x, y, t):
    return (y * g.width + x) * 4 + t


def test_bfs_counts_turns_and_steps_as_moves():
    g = GridMap.from_text(CORRIDOR)
    dist, first = bfs(g, Pose(1, 1, 1))  # at the west end, facing east
    assert dist[idx(g, 1, 1, 1)] == 0 and first[idx(g, 1, 1, 1)] == -1
    assert dist[idx(g, 5, 1, 1)] == 4 and first[idx(g, 5, 1, 1)] == 1  # four Moves east
    assert dist[idx(g, 1, 1, 3)] == 1  # Move(W) into the wall only turns
    # facing west at the east end: a Move(W) there steps west, so that pose is never reached
    assert dist[idx(g, 5, 1, 3)] == -1
    assert dist[idx(g, 5, 1, 0)] == 5  # east to the end, then Move(N) only turns (wall)
    assert dist[idx(g, 3, 1, 0)] == 3  # two steps east, then turn north (blocked)


def test_geometric_lower_bound_is_moves_to_the_nearest_seeing_pose_plus_look_and_find():
    g = GridMap.from_text(CORRIDOR)
    fan = FanTable(g, FanParams(fov_deg=90, min_range=0.2, max_range=0.3))  # sees one cell ahead only
    seen = set(poses_seeing(fan, (5, 1)).tolist())
    assert seen == {idx(g, 4, 1, 1)}  # only from the cell west of it, facing east
    assert geometric_lower_bound(fan, Pose(1, 1, 1), (5, 1)) == 3 + 2  # 3 Moves, Look, Find
    assert geometric_lower_bound(fan, Pose(4, 1, 1), (5, 1)) == 2
    # facing west: Move(W) steps to (3, 1), Move(E) back to (4, 1) facing east: 2 Moves, Look, Find
    assert geometric_lower_bound(fan, Pose(4, 1, 3), (5, 1)) == 4
    with pytest.raises(ValueError, match="min_range < max_range"):
        FanParams(min_range=1.0, max_range=0.5)


# ---------------------------------------------------------------- mutation testing
ROOM = """
#####
#...#
#...#
#...#
#####
"""


def test_bfs_first_moves_by_hand():
    g = GridMap.from_text(ROOM)
    dist, first = bfs(g, Pose(2, 2, 1))  # the centre, facing east
    assert len(dist) == len(first) == g.n_cells * 4
    assert (dist[idx(g, 2, 3, 0)], first[idx(g, 2, 3, 0)]) == (1, 0)  # one Move(N)
    assert (dist[idx(g, 2, 1, 2)], first[idx(g, 2, 1, 2)]) == (1, 2)  # one Move(S)
    assert (dist[idx(g, 1, 2, 3)], first[idx(g, 1, 2, 3)]) == (1, 3)  # one Move(W)
    # (3, 3) facing east: only Move(N) then Move(E) ends there (E then N ends facing north): first N = 0
    assert (dist[idx(g, 3, 3, 1)], first[idx(g, 3, 3, 1)]) == (2, 0)
    assert (dist[idx(g, 1, 1, 2)], first[idx(g, 1, 1, 2)]) == (2, 3)  # W then S


def test_no_reachable_pose_sees_the_target():
    g = GridMap.from_text("#######\n#..#..#\n#######")
    fan = FanTable(g, FanParams(fov_deg=90, min_range=0.2, max_range=0.3))
    assert geometric_lower_bound(fan, Pose(1, 1, 1), (5, 1)) == -1  # behind the wall, never seen
    assert geometric_lower_bound(fan, Pose(1, 1, 1), (2, 1)) == 2
