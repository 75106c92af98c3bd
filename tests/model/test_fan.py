"""Fan regions on hand-drawn maps, and against a brute-force reference."""

import math

import numpy as np
import pytest

from lcom.model.fan import FanParams, FanTable
from lcom.model.grid import WALL, GridMap, Pose


def brute_force_view(grid: GridMap, pose: Pose, p: FanParams) -> set:
    """Straight from docs/design.md §3, one cell at a time; LOS by fine jittered sampling."""
    yaw = [math.pi / 2, 0.0, -math.pi / 2, math.pi][pose.theta]
    out = set()
    for y in range(grid.height):
        for x in range(grid.width):
            if (x, y) == (pose.x, pose.y) or grid.cells[y, x] == WALL:
                continue
            dx, dy = x - pose.x, y - pose.y
            d = math.hypot(dx, dy) * grid.resolution
            if not (p.min_range - 1e-9 <= d <= p.max_range + 1e-9):
                continue
            ang = math.atan2(dy, dx) - yaw
            ang = math.atan2(math.sin(ang), math.cos(ang))
            if abs(ang) > math.radians(p.fov_deg) / 2 + 1e-9:
                continue
            blocked = False
            for t in np.linspace(0, 1, 4001)[1:-1] + 1.234e-6:
                sx, sy = pose.x + 0.5 + dx * t, pose.y + 0.5 + dy * t
                cx, cy = int(math.floor(sx)), int(math.floor(sy))
                if (cx, cy) in ((pose.x, pose.y), (x, y)):
                    continue
                if grid.cells[cy, cx] == WALL:
                    blocked = True
                    break
            if not blocked:
                out.add((x, y))
    return out


def view_set(fan: FanTable, pose: Pose) -> set:
    return {fan.grid.unflat(i) for i in fan.cells(pose)}


def test_open_room_east_view_hand_counted():
    # 7x5 free room, robot at (0, 2) facing east, 90° FOV, range 0.25..0.5 m (1..2 cells)
    g = GridMap(np.zeros((5, 7), dtype=np.int8))
    fan = FanTable(g, FanParams(fov_deg=90, min_range=0.25, max_range=0.5))
    # within 2 cells and ±45°: (1,2), (2,2), (1,1), (1,3) [45° exactly, dist √2 cells]
    assert view_set(fan, Pose(0, 2, 1)) == {(1, 2), (2, 2), (1, 1), (1, 3)}
    assert fan.size(Pose(0, 2, 1)) == 4
    # facing west from the left edge: nothing in the map
    assert fan.size(Pose(0, 2, 3)) == 0


def test_wall_occludes_but_furniture_does_not():
    text = """
.......
...#...
.R.=...
.......
"""
    g = GridMap.from_text(text.replace("R", "."))
    fan = FanTable(g, FanParams(fov_deg=90, min_range=0.25, max_range=1.5))
    # robot at (1, 1) (the 'R'); facing east
    v = view_set(fan, Pose(1, 1, 1))
    assert (3, 1) in v and (4, 1) in v  # furniture cell and the cell behind it: visible
    assert (3, 2) not in v  # the wall itself is not in V
    assert (5, 3) not in v  # behind the wall (ray from (1,1) to (5,3) crosses (3,2))
    assert v == brute_force_view(g, Pose(1, 1, 1), fan.params)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_matches_brute_force_on_random_maps(seed):
    rng = np.random.default_rng(seed)
    cells = (rng.random((12, 12)) < 0.18).astype(np.int8) * WALL
    cells[rng.random((12, 12)) < 0.1] = 1  # some furniture
    cells[6, 6] = 0
    g = GridMap(cells)
    params = FanParams(fov_deg=90, min_range=0.5, max_range=2.0)
    fan = FanTable(g, params)
    free = np.argwhere(g.cells == 0)
    for k in rng.choice(len(free), size=6, replace=False):
        y, x = free[k]
        for t in range(4):
            p = Pose(int(x), int(y), t)
            assert view_set(fan, p) == brute_force_view(g, p, params), p


def test_non_free_poses_have_empty_views_and_views_are_sorted():
    g = GridMap.from_text("#####\n#...#\n#####")
    fan = FanTable(g, FanParams(min_range=0.25, max_range=1.0))
    assert fan.size(Pose(0, 0, 1)) == 0
    v = fan.cells(Pose(1, 1, 1))
    assert list(v) == sorted(v) and len(v) == 2  # (2,1), (3,1)


# ---------------------------------------------------------------- mutation testing
def test_fan_params_bounds():
    for ok in (dict(fov_deg=0.5), dict(fov_deg=360), dict(min_range=0.0, max_range=0.1)):
        FanParams(**ok)
    for bad, msg in ((dict(fov_deg=0), "fov_deg must be in \\(0, 360\\], got 0"), (dict(fov_deg=360.5), "fov_deg"),
                     (dict(min_range=-0.1), "need 0 <= min_range < max_range"),
                     (dict(min_range=1.0, max_range=1.0), "min_range=1.0, max_range=1.0")):
        with pytest.raises(ValueError, match=msg):
            FanParams(**bad)


def test_a_range_shorter_than_a_cell_sees_nothing():
    g = GridMap(np.zeros((3, 3), dtype=np.int8))
    fan = FanTable(g, FanParams(min_range=0.0, max_range=0.1))
    assert all(fan.size(p) == 0 for p in g.free_poses())
    assert fan.view_counts().tolist() == [0] * 9


def test_tables_are_read_only_and_pose_indices_round_trip():
    g = GridMap.from_text("....\n.#..\n....")
    fan = FanTable(g, FanParams(min_range=0.2, max_range=0.8))
    with pytest.raises(ValueError):
        fan.indices[0] = 0
    with pytest.raises(ValueError):
        fan.indptr[1] = 0
    for i in range(g.n_cells * 4):
        assert fan.pose_index(fan.pose_of(i)) == i
    assert fan.pose_of(fan.pose_index(Pose(3, 2, 1))) == Pose(3, 2, 1)


def test_contains_and_view_counts_agree_with_the_cells():
    g = GridMap.from_text("....\n.#..\n....")
    fan = FanTable(g, FanParams(min_range=0.2, max_range=0.8))
    counts = np.zeros(g.n_cells, dtype=int)
    for pose in g.free_poses():
        v = set(fan.cells(pose).tolist())
        for y in range(g.height):
            for x in range(g.width):
                assert fan.contains(pose, (x, y)) == (g.flat(x, y) in v)
        for i in v:
            counts[i] += 1
    assert fan.view_counts().tolist() == counts.tolist()
    assert counts[g.flat(1, 1)] == 0 and counts.sum() > 0  # a wall is never seen
