"""The 3D POMDP's actions and path costs: T as the 2D Move plus tilt and height steps, and the separable
path costs against a brute-force Dijkstra over every 3D pose."""

import heapq

import numpy as np
import pytest

from lcom.model.actions import Look, Move
from lcom.model.fan import FanParams
from lcom.model.frustum import FrustumParams, FrustumTable, Pose3
from lcom.model.noise import NoiseParams
from lcom.model.problem3d import Find3, Height, Rewards3, SearchProblem3D, Tilt, frustum_params
from lcom.model.voxels import random_room

ACTIONS = [Move(d) for d in range(4)] + [Tilt(True), Tilt(False), Height(True), Height(False)]


@pytest.fixture(scope="module")
def problem():
    vmap = random_room(3, width=9, height=8)
    return SearchProblem3D(FrustumTable(vmap, FrustumParams(max_range=2.0)), NoiseParams(0.827, 0.7, 0.9))


def test_actions_print_as_the_paper_writes_them():
    assert [str(a) for a in (Tilt(True), Tilt(False), Height(True), Height(False), Find3(1, 2, 3))] == \
        ["Tilt(up)", "Tilt(down)", "Stand", "Crouch", "Find(1,2,3)"]
    assert Find3(1, 2, 3).voxel == (1, 2, 3)


def test_step_moves_as_in_2d_and_tilts_and_crouches_within_the_camera_s_settings(problem):
    free = problem.grid.free_poses()
    p2 = next(iter(free))
    pose = Pose3(p2.x, p2.y, p2.theta, 1, 1)  # pitch 0°, standing
    for d in range(4):
        m = problem.grid.move(p2, d)
        assert problem.step(pose, Move(d)) == Pose3(m.x, m.y, m.theta, 1, 1)
    assert problem.step(pose, Tilt(True)).pitch == 0  # up: +30°
    assert problem.step(pose._replace(pitch=0), Tilt(True)).pitch == 0  # the top: no change
    assert problem.step(pose, Tilt(False)).pitch == 2  # down: −20°
    assert problem.step(pose._replace(pitch=3), Tilt(False)).pitch == 3
    assert problem.step(pose, Height(False)).height == 0 and problem.step(pose, Height(True)).height == 1
    assert problem.step(pose, Look()) == pose
    assert problem.start_pose(p2) == pose


def dijkstra(problem, start):
    """Cheapest costs to every pose by Dijkstra over T, one pose at a time."""
    r = problem.rewards
    cost = {start: 0.0}
    heap = [(0.0, tuple(start))]
    while heap:
        c, p = heapq.heappop(heap)
        p = Pose3(*p)
        if c > cost[p]:
            continue
        for a in ACTIONS:
            q = problem.step(p, a)
            w = abs(r.move if isinstance(a, Move) else r.tilt if isinstance(a, Tilt) else r.height)
            if q != p and c + w < cost.get(q, np.inf):
                cost[q] = c + w
                heapq.heappush(heap, (c + w, tuple(q)))
    return cost


def test_path_costs_are_the_cheapest_paths_and_their_first_steps_lead_there(problem):
    t = problem.table
    p2 = sorted(problem.grid.free_poses())[5]
    start = Pose3(p2.x, p2.y, p2.theta, 2, 0)
    cost, steps, first = problem.path_costs(start)
    truth = dijkstra(problem, start)
    for i in range(t.n_poses):
        pose = t.pose_of(i)
        want = truth.get(pose, np.inf)
        assert cost[i] == want, pose
        if np.isfinite(want) and pose != start:
            # the first action is on a cheapest path: from where it leads, the rest costs the remainder
            nxt = problem.step(start, problem.action_of(int(first[i])))
            assert nxt != start and dijkstra_from(problem, nxt, pose) == want - truth_step(problem, first[i])
        if not np.isfinite(want):
            assert steps[i] == -1 and first[i] == -1
    assert first[t.pose_index(start)] == -1 and steps[t.pose_index(start)] == 0


def truth_step(problem, code):
    r = problem.rewards
    return abs(r.move) if code < 4 else abs(r.tilt) if code < 6 else abs(r.height)


_cache: dict = {}


def dijkstra_from(problem, a, b):
    if a not in _cache:
        _cache[a] = dijkstra(problem, a)
    return _cache[a].get(b, np.inf)


def test_lower_bound_is_the_fewest_actions_to_a_view_of_the_voxel_plus_look_and_find(problem):
    t = problem.table
    start = Pose3(4, 4, 0, 1, 1)  # the middle of the room's larger part
    _, steps, _ = problem.path_costs(start)
    reach = np.flatnonzero(steps >= 0)
    seen = np.unique(np.concatenate([t.indices[t.indptr[i] : t.indptr[i + 1]] for i in reach]))
    voxel = problem.vmap.unflat(int(seen[len(seen) // 2]))
    poses = [i for i in range(t.n_poses) if t.contains(t.pose_of(i), voxel) and steps[i] >= 0]
    assert problem.lower_bound(start, voxel) == min(steps[i] for i in poses) + 2
    assert problem.lower_bound(start, problem.vmap.unflat(int(np.flatnonzero(t.view_counts() == 0)[0]))) == -1


def test_rewards_and_the_camera_of_a_fan_are_checked():
    with pytest.raises(ValueError, match="costs <= 0"):
        Rewards3(tilt=1.0)
    assert frustum_params(FanParams(fov_deg=70, max_range=3.0)).hfov_deg == 70
    with pytest.raises(ValueError, match="fan.fov_deg < 180"):
        frustum_params(FanParams(fov_deg=270))
