"""The 3D visible volume against a brute-force ray caster, on hand-built scenes, and against the 2D fan."""

import math

import numpy as np
import pytest

from lcom.model.fan import FanParams, FanTable
from lcom.model.frustum import FrustumParams, FrustumTable, Pose3, segment_voxels
from lcom.model.grid import WALL, GridMap, Pose
from lcom.model.voxels import VoxelMap, VoxelMapError, random_room


def segment_enters(a, b, box_lo) -> bool:
    """Does the segment a → b (voxel units) meet the open unit box at ``box_lo`` in a piece of positive length?
    The slab method, one axis at a time."""
    lo, hi = 0.0, 1.0
    for ax in range(3):
        d = b[ax] - a[ax]
        if d == 0:
            if not box_lo[ax] < a[ax] < box_lo[ax] + 1:
                return False
            continue
        t1, t2 = (box_lo[ax] - a[ax]) / d, (box_lo[ax] + 1 - a[ax]) / d
        lo, hi = max(lo, min(t1, t2)), min(hi, max(t1, t2))
    return hi - lo > 1e-9


def clear_line_of_sight(vmap: VoxelMap, cam, target) -> bool:
    """No occupied voxel other than the target is entered by the segment from the camera to the target's centre."""
    end = (target[0] + 0.5, target[1] + 0.5, target[2] + 0.5)
    ranges = [range(max(0, math.floor(min(cam[i], end[i]))),
                    min(lim, math.floor(max(cam[i], end[i])) + 1))
              for i, lim in enumerate((vmap.grid.width, vmap.grid.height, vmap.levels))]
    for x in ranges[0]:
        for y in ranges[1]:
            for k in ranges[2]:
                if (x, y, k) != tuple(target) and vmap.occupied[k, y, x] and segment_enters(cam, end, (x, y, k)):
                    return False
    return True


def brute_force_volume(vmap: VoxelMap, table: FrustumTable, pose: Pose3, cache: dict) -> set:
    """V(pose) from the definition, one holdable voxel at a time; the frustum read in the camera frame of
    lcom.model.camera (OpenCV axes: x right, y down, z forward)."""
    p = table.params
    g = vmap.grid
    if g.cells[pose.y, pose.x] != 0:
        return set()
    T_cam_world = np.linalg.inv(table.camera(pose))
    cam_m = np.array([(pose.x + 0.5) * g.resolution, (pose.y + 0.5) * g.resolution, p.heights[pose.height]])
    cam_v = (pose.x + 0.5, pose.y + 0.5, p.heights[pose.height] / vmap.level_height)
    out = set()
    for k, y, x in np.argwhere(vmap.holdable).tolist():
        centre = np.array([(x + 0.5) * g.resolution, (y + 0.5) * g.resolution, (k + 0.5) * vmap.level_height])
        if not p.min_range - 1e-9 <= np.linalg.norm(centre - cam_m) <= p.max_range + 1e-9:
            continue
        xc, yc, zc = (T_cam_world @ np.append(centre, 1.0))[:3]
        if zc <= 0 or abs(math.degrees(math.atan2(xc, zc))) > p.hfov_deg / 2 + 1e-7 \
                or abs(math.degrees(math.atan2(-yc, zc))) > p.vfov_deg / 2 + 1e-7:
            continue
        key = (pose.x, pose.y, pose.height, x, y, k)
        if key not in cache:
            cache[key] = clear_line_of_sight(vmap, cam_v, (x, y, k))
        if cache[key]:
            out.add((x, y, k))
    return out


def volume(table: FrustumTable, pose: Pose3) -> set:
    return {tuple(v) for v in table.vmap.coords(table.voxels(pose)).tolist()}


@pytest.mark.parametrize("seed, levels, level_height, heights", [
    (0, 8, 0.25, (0.6, 1.1)), (1, 8, 0.25, (0.6, 1.1)), (2, 8, 0.25, (0.6, 1.1)), (3, 8, 0.25, (0.6, 1.1)),
    (4, 16, 0.125, (0.5, 0.75)),  # cameras exactly on level boundaries, thin levels
    (5, 4, 0.5, (0.25, 2.5)),  # a camera at a level's centre, one above the top of the map
])
def test_matches_the_brute_force_ray_caster_on_random_rooms(seed, levels, level_height, heights):
    vmap = random_room(seed, width=9, height=8, levels=levels, level_height=level_height)
    params = FrustumParams(max_range=1.75, min_range=0.3, heights=heights)
    table = FrustumTable(vmap, params)
    cache, seen = {}, 0
    rng = np.random.default_rng(seed)
    free = np.argwhere(vmap.grid.cells == 0)
    for y, x in free[rng.choice(len(free), size=min(8, len(free)), replace=False)].tolist():
        for t in range(4):
            for pi in range(len(params.pitches_deg)):
                for hi in range(len(params.heights)):
                    pose = Pose3(x, y, t, pi, hi)
                    want = brute_force_volume(vmap, table, pose, cache)
                    assert volume(table, pose) == want, pose
                    seen += len(want)
    assert seen > 100 and not all(cache.values())  # something was seen, something was hidden


def test_the_segment_walk_is_exact_through_edges_and_corners():
    # a diagonal through a corner enters neither side; a level boundary crossed at a cell boundary
    cells, valid = segment_voxels(np.array([[2, 2, 0], [3, 0, 0], [0, 2, 3], [1, 1, 2]]), 0.5)
    walk = [[tuple(c) for c, ok in zip(row, v) if ok] for row, v in zip(cells.tolist(), valid)]
    assert walk[0] == [(0, 0, 0), (1, 1, 0)]
    assert walk[1] == [(0, 0, 0), (1, 0, 0), (2, 0, 0)]
    assert walk[2] == [(0, 0, 0), (0, 0, 1), (0, 1, 1), (0, 1, 2), (0, 2, 2)]  # z crosses 1 at t=1/6, 2 at 1/2
    assert walk[3] == [(0, 0, 0), (0, 0, 1), (1, 1, 1)]  # x, y and z=2 meet in one corner at t = 1/2


def corridor(text: str, furniture_height=0.75, shelves=None, levels=8) -> VoxelMap:
    return VoxelMap.from_grid(GridMap.from_text(text), furniture_height, levels=levels, shelves=shelves)


def test_a_table_top_hides_the_floor_under_it_from_above_not_from_a_crouch():
    # three shelf cells with one board at 0.5 m (level 2) make a table: the floor under it is free and holdable
    vmap = corridor("##########\n#........#\n#...===..#\n##########", shelves={(x, 1): [0.5] for x in (4, 5, 6)})
    table = FrustumTable(vmap, FrustumParams(heights=(0.3, 1.1), pitches_deg=(0.0, -45.0), max_range=2.0))
    assert vmap.holdable[0, 1, 5] and vmap.holdable[3, 1, 5] and not vmap.holdable[1, 1, 5]
    crouch, stand = Pose3(1, 1, 1, 0, 0), Pose3(3, 1, 1, 1, 1)
    assert (5, 1, 0) in volume(table, crouch)  # a crouching camera looks under the board
    assert (5, 1, 3) in volume(table, stand)  # a standing one looking down sees its top
    assert (5, 1, 0) not in volume(table, stand)  # ... and the board hides the floor under it


def test_a_tall_cabinet_hides_the_floor_behind_it_and_a_low_box_only_its_shadow():
    g = GridMap.from_text("##########\n#....=...#\n##########")
    params = FrustumParams(pitches_deg=(-45.0,), heights=(1.1,), max_range=2.0)
    seen = volume(FrustumTable(VoxelMap.from_grid(g, 1.8), params), Pose3(1, 1, 1))
    assert {(3, 1, 0), (4, 1, 0)} <= seen and not seen & {(6, 1, 0), (7, 1, 0)}
    assert not any(v[0] == 5 for v in seen)  # 1.8 m rounds up to 8 levels of 0.25: no top to hold anything
    seen = volume(FrustumTable(VoxelMap.from_grid(g, 0.25), params), Pose3(1, 1, 1))
    assert {(5, 1, 1), (7, 1, 0)} <= seen and (6, 1, 0) not in seen


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_one_level_at_pitch_zero_is_the_2d_fan_on_a_map_of_walls(seed):
    # the camera at the level's centre: every segment stays in that slab and crosses the 2D fan's cells
    rng = np.random.default_rng(seed)
    cells = (rng.random((12, 12)) < 0.18).astype(np.int8) * WALL
    cells[6, 6] = 0
    g = GridMap(cells)
    fan = FanTable(g, FanParams(fov_deg=90, min_range=0.5, max_range=2.0))
    vmap = VoxelMap.from_grid(g, levels=1)
    table = FrustumTable(vmap, FrustumParams(hfov_deg=90, vfov_deg=10, min_range=0.5, max_range=2.0,
                                             pitches_deg=(0.0,), heights=(0.125,)))
    for pose in g.free_poses():
        assert table.voxels(Pose3(*pose)).tolist() == fan.cells(pose).tolist(), pose


def test_poses_round_trip_and_bad_poses_are_refused():
    vmap = random_room(5, width=6, height=5, levels=4)
    table = FrustumTable(vmap, FrustumParams(max_range=1.0))
    assert table.n_poses == vmap.n_cells * 4 * 4 * 2
    for i in range(0, table.n_poses, 7):
        assert table.pose_index(table.pose_of(i)) == i
    wall = Pose3(0, 0, 0, 0, 0)
    assert table.size(wall) == 0 and table.voxels(wall).size == 0
    for bad in (Pose3(9, 0, 0), Pose3(1, 1, 4), Pose3(1, 1, 0, 4), Pose3(1, 1, 0, 0, 2)):
        with pytest.raises(VoxelMapError, match="pitch index 0..3 and a height index 0..1"):
            table.voxels(bad)
    with pytest.raises(ValueError):
        table.indices[0] = 0
    counts = np.zeros(vmap.n_voxels, dtype=int)
    for i in range(table.n_poses):
        v = table.indices[table.indptr[i] : table.indptr[i + 1]]
        assert list(v) == sorted(set(v.tolist()))
        counts[v] += 1
    assert table.view_counts().tolist() == counts.tolist()
    assert not counts[~vmap.holdable_mask].any()
    assert table.nbytes == table.indptr.nbytes + table.indices.nbytes


def test_frustum_params_are_checked():
    for bad, msg in ((dict(hfov_deg=180), "hfov_deg"), (dict(vfov_deg=0), "vfov_deg"),
                     (dict(min_range=2.0, max_range=1.0), "min_range"), (dict(pitches_deg=(90.0,)), "pitches_deg"),
                     (dict(pitches_deg=()), "pitches_deg"), (dict(heights=(0.0,)), "heights")):
        with pytest.raises(ValueError, match=msg):
            FrustumParams(**bad)


def test_a_camera_above_the_top_level_sees_down_into_the_map():
    g = GridMap.from_text("#####\n#...#\n#####")
    table = FrustumTable(VoxelMap.from_grid(g, levels=2), FrustumParams(heights=(0.8,), pitches_deg=(-45.0,),
                                                                          min_range=0.1, max_range=1.5))
    assert volume(table, Pose3(1, 1, 1)) == {(2, 1, 0), (3, 1, 0)}
    assert volume(table, Pose(1, 1, 1)) == {(2, 1, 0), (3, 1, 0)}  # a 2D pose: pitch 0 and height 0 by index
