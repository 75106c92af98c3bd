"""The voxel map: extrusion of a grid, shelves, the voxels that can hold an object, indices and errors."""

import numpy as np
import pytest

from lcom.model.grid import FREE, WALL, GridMap
from lcom.model.voxels import VoxelMap, VoxelMapError, random_room

ROOM = """
######
#.=..#
#..=.#
######
"""


def test_extrusion_walls_full_height_furniture_to_its_top_and_what_can_hold_an_object():
    g = GridMap.from_text(ROOM)
    tops = np.zeros(g.cells.shape)
    tops[2, 2] = 0.75  # (2, 2): 3 levels of 0.25 m
    tops[1, 3] = 0.8  # (3, 1): rounds up to 4 levels
    vm = VoxelMap.from_grid(g, tops, levels=8)
    assert vm.occupied[:, 0, 0].all() and vm.occupied[:, 3, 5].all()
    assert vm.occupied[:, 2, 2].tolist() == [True] * 3 + [False] * 5
    assert vm.occupied[:, 1, 3].tolist() == [True] * 4 + [False] * 4
    assert np.flatnonzero(vm.holdable[:, 2, 2]).tolist() == [3]  # on top of the table only
    assert np.flatnonzero(vm.holdable[:, 1, 3]).tolist() == [4]
    assert np.flatnonzero(vm.holdable[:, 1, 1]).tolist() == [0]  # a free cell: the floor
    assert not vm.holdable[:, 0, 0].any()  # a wall holds nothing
    hold = sum(int(vm.holdable[k, y, x]) for k in range(8) for y in range(4) for x in range(6))
    assert hold == vm.holdable_mask.sum() == 6 + 2


def test_shelf_boards_leave_the_levels_between_them_free():
    g = GridMap.from_text(ROOM)
    vm = VoxelMap.from_grid(g, 0.75, levels=8, shelves={(2, 2): [0.0, 0.5, 1.25]})
    assert np.flatnonzero(vm.occupied[:, 2, 2]).tolist() == [0, 2, 5]
    assert np.flatnonzero(vm.holdable[:, 2, 2]).tolist() == [1, 3, 6]
    floor = VoxelMap.from_grid(g, 0.75, levels=8, shelves={(2, 2): [0.6]})
    assert np.flatnonzero(floor.holdable[:, 2, 2]).tolist() == [0, 3]  # under the lowest board: the floor
    tall = VoxelMap.from_grid(g, 5.0, levels=4)
    assert not tall.holdable[:, 2, 2].any()  # taller than the map: nothing on top


def test_indices_and_world_points_round_trip():
    vm = random_room(0, width=7, height=6, levels=5)
    for i in range(vm.n_voxels):
        x, y, k = vm.unflat(i)
        assert vm.flat(x, y, k) == i and i == k * vm.n_cells + y * 7 + x
        assert vm.world_to_voxel(*vm.center(x, y, k)) == (x, y, k)
    idx = np.arange(0, vm.n_voxels, 5)
    assert vm.coords(idx).tolist() == [list(vm.unflat(i)) for i in idx]
    assert np.allclose(vm.centers(idx), [vm.center(*vm.unflat(i)) for i in idx])
    assert vm.center(1, 2, 3) == (0.375, 0.625, 0.875)
    values = np.arange(vm.n_voxels, dtype=float)
    assert vm.marginal(values).tolist() == [sum(values[k * vm.n_cells + c] for k in range(5))
                                            for c in range(vm.n_cells)]


def test_bad_input_is_refused_with_a_reason():
    g = GridMap.from_text(ROOM)
    vm = VoxelMap.from_grid(g, levels=4)
    for call, msg in (
        (lambda: vm.flat(6, 0, 0), r"voxel \(6, 0, 0\) is outside the 6x4x4 map"),
        (lambda: vm.center(0, 0, 4), "outside"),
        (lambda: vm.unflat(vm.n_voxels), "flat voxel index 96 is outside 0 .. 95"),
        (lambda: VoxelMap(g, np.zeros((4, 3, 3), bool)), r"bool array \[levels, 4, 6\]"),
        (lambda: VoxelMap(g, np.zeros((4, 4, 6), int)), "dtype"),
        (lambda: VoxelMap(g, vm.occupied, level_height=0.0), "level_height"),
        (lambda: VoxelMap(g, np.ones((4, 4, 6), bool)), r"cell \(1, 1\) is free in the grid"),
        (lambda: VoxelMap(g, vm.occupied & (np.arange(4) < 3)[:, None, None]), "walls are full height"),
        (lambda: VoxelMap.from_grid(g, levels=0), "levels"),
        (lambda: VoxelMap.from_grid(g, level_height=-1), "level_height"),
        (lambda: VoxelMap.from_grid(g, np.nan), r"furniture cell \(3, 1\) has height nan"),
        (lambda: VoxelMap.from_grid(g, shelves={(1, 1): [0.5]}), r"shelf at \(1, 1\) must stand on a furniture"),
        (lambda: VoxelMap.from_grid(g, levels=4, shelves={(2, 2): [1.0]}), "outside the map's 0 .. 1.0 m"),
        (lambda: random_room(0, width=4), "at least 5x5"),
    ):
        with pytest.raises(VoxelMapError, match=msg):
            call()


def test_random_rooms_are_seeded_and_consistent():
    a, b = random_room(3, width=12, height=10), random_room(3, width=12, height=10)
    assert a == b and hash(a) == hash(b) and a != random_room(4, width=12, height=10)
    for seed in range(20):
        vm = random_room(seed)
        free, wall = vm.grid.cells == FREE, vm.grid.cells == WALL
        assert free.any() and not vm.occupied[:, free].any() and vm.occupied[:, wall].all()
        assert vm.holdable_mask.sum() > free.sum()  # the floor and something on the furniture
