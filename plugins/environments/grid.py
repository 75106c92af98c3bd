"""``env=grid``: search tasks on occupancy grids, with no images.

Maps come from text files (``maps: [path, ...]``, the format of
:mod:`lcom.model.grid`) or from a seeded generator of rooms: border walls, an
interior wall with a doorway, and furniture blocks. Frames carry only the
pose and the privileged target cell, so it pairs with ``detector=simulated``
or ``detector=perfect``: the core runs end to end without a renderer.

``env.dims=3`` (docs/design.md §11) gives the same rooms and starts heights, seeded: each furniture
block is a table or cabinet of one height (0.45–1.5 m) or a shelf with 2–3 boards, and the target
stands on a voxel that can hold it (on the floor, on a surface up to 1.4 m, or higher: a third each
where the room has one a reachable pose can see); frames then carry the target's voxel too.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from lcom.api import (
    FREE,
    FURNITURE,
    WALL,
    Environment,
    FanParams,
    FanTable,
    Frame,
    FrustumTable,
    GridMap,
    MapError,
    Pose,
    Task,
    VoxelMap,
    bfs,
    frustum_params,
    hookimpl,
    join_expressions,
    poses_seeing,
)

from ..checks import RUN_FAN, fan_option, integer

_OBJECTS = ("red mug", "green mug", "blue bowl", "yellow banana", "black remote", "white vase")


def generate_room(width: int, height: int, rng: np.random.Generator, furniture: int = 4) -> GridMap:
    """A walled room with an optional interior wall (with a doorway) and furniture blocks."""
    if width < 6 or height < 6:
        raise MapError(f"generated rooms need at least 6x6 cells, got {width}x{height}")
    c = np.full((height, width), FREE, dtype=np.int8)
    c[0, :] = c[-1, :] = c[:, 0] = c[:, -1] = WALL
    if width >= 10 and rng.random() < 0.7:  # split the room: occlusion matters
        x = int(rng.integers(width // 3, 2 * width // 3))
        c[1:-1, x] = WALL
        door = int(rng.integers(1, height - 3))
        c[door : door + 2, x] = FREE
    for _ in range(furniture):
        fw, fh = int(rng.integers(1, 4)), int(rng.integers(1, 3))
        x0, y0 = int(rng.integers(1, width - fw - 1)), int(rng.integers(1, height - fh - 1))
        block = c[y0 : y0 + fh, x0 : x0 + fw]
        block[block == FREE] = FURNITURE
    return GridMap(c)


@dataclass
class GridConfig:
    """``env=grid``'s options (``env.<key>=value``): type, default, meaning and check in one place."""

    name: str = "grid"
    maps: list[str] | None = field(default_factory=list)  # text map files (lcom.model.grid's format); empty: seeded rooms
    width: int = 16  # generated rooms: cells across (>= 6)
    height: int = 16  # generated rooms: cells down (>= 6)
    n_tasks: int = 30  # tasks in the suite (tasks=null runs them all)
    furniture: int = 4  # furniture blocks per generated room
    fan: Any = RUN_FAN  # the fan the core plans with, to pick targets some reachable pose can see
    dims: int = 2  # 2: the paper's search over cells; 3: heights, shelves and a target voxel (docs/design.md §11)

    def __post_init__(self) -> None:
        if isinstance(self.maps, str):
            raise ValueError(f"env.maps must be a list of map files, e.g. env.maps=[{self.maps}], got {self.maps!r}")
        integer("env.width", self.width, 6, " (cells of a generated room)")
        integer("env.height", self.height, 6, " (cells of a generated room)")
        integer("env.n_tasks", self.n_tasks, 1, " (tasks in the suite)")
        integer("env.furniture", self.furniture, 0, " (furniture blocks per room)")
        if self.dims not in (2, 3) or isinstance(self.dims, bool):
            raise ValueError(f"env.dims must be 2 (cells) or 3 (voxels: heights and shelves), got {self.dims!r}")


class GridEnvironment(Environment):
    """Tasks on grids; rendering returns pose + privileged target only."""

    renders_images = False

    def __init__(self, **options):
        """Keyword options: the fields of :class:`GridConfig` (their defaults and checks live there)."""
        options.pop("name", None)
        cfg = GridConfig(**options)
        self.map_files = list(cfg.maps or [])
        self.width, self.height, self.n_tasks, self.furniture = int(cfg.width), int(cfg.height), int(cfg.n_tasks), \
            int(cfg.furniture)
        self.fan_params = fan_option("env.fan", cfg.fan) or FanParams()
        self.dims = int(cfg.dims)
        self._task: Task | None = None
        for path in self.map_files:
            GridMap.from_file(path)  # fail at construction, naming the file

    def _map(self, i: int, rng: np.random.Generator) -> GridMap:
        if self.map_files:
            return GridMap.from_file(self.map_files[i % len(self.map_files)])
        return generate_room(self.width, self.height, rng, self.furniture)

    def tasks(self, n: int | None, seed: int, targets: int = 1) -> Sequence[Task]:
        """The first ``n`` tasks of the suite fixed by ``seed`` (a prefix: task i depends only on seed and i).

        ``targets`` ≥ 2: each task also has that many distinct objects in distinct cells, each seen
        from some reachable pose; the first target, the map and the start are those of ``targets=1``
        (the others come from a stream of their own).
        """
        n = self.n_tasks if n is None else int(n)
        targets = int(targets)
        if self.dims == 3:
            if targets != 1:
                raise ValueError(f"env.dims=3 searches for one target; use targets=1, got targets={targets}")
            return [self._task3d(i, seed) for i in range(n)]
        if not 1 <= targets <= len(_OBJECTS):
            raise ValueError(f"env=grid draws 1 to {len(_OBJECTS)} targets per task, got targets={targets}")
        out = []
        for i in range(n):
            rng = np.random.default_rng([seed, 7001, i])
            grid = self._map(i, rng)
            fan = FanTable(grid, self.fan_params)
            free = np.argwhere(grid.cells == FREE)
            cand_all = np.flatnonzero(grid.candidate_mask)
            if len(cand_all) < 2:
                raise MapError(f"map {i} has {len(cand_all)} cell(s) that can hold an object; a task needs the robot's "
                               "cell and at least one other free or furniture cell")
            for _ in range(100):
                y, x = free[int(rng.integers(len(free)))]
                start = Pose(int(x), int(y), int(rng.integers(4)))
                dist, _ = bfs(grid, start)
                cand = [c for c in np.flatnonzero(grid.candidate_mask) if c != grid.flat(x, y)]
                target = grid.unflat(int(cand[int(rng.integers(len(cand)))]))
                seen = poses_seeing(fan, target)
                if seen.size and (dist[seen] >= 0).any():
                    break
            else:
                raise MapError(f"map {i} has no target cell that a reachable pose can see")
            name = str(_OBJECTS[i % len(_OBJECTS)])
            if targets == 1:
                out.append(Task(f"grid-{seed}-{i:03d}", grid, start, target, name))
                continue
            pairs = [(name, target)] + self._more_targets(grid, fan, start, target, targets - 1,
                                                         np.random.default_rng([seed, 7002, i]), i)
            out.append(Task(f"grid-{seed}-{i:03d}-n{targets}", grid, start, target,
                            join_expressions([e for e, _ in pairs]), targets=tuple(pairs)))
        return out

    @staticmethod
    def _more_targets(grid: GridMap, fan: FanTable, start: Pose, first, k: int, rng: np.random.Generator,
                      i: int) -> list:
        """``k`` more (object, cell) pairs: objects other than the first, cells distinct, each visible from a
        pose reachable from ``start``."""
        dist, _ = bfs(grid, start)
        taken = {grid.flat(*first), grid.flat(start.x, start.y)}
        cand = [int(c) for c in np.flatnonzero(grid.candidate_mask) if int(c) not in taken]
        rng.shuffle(cand)
        out = []
        for c in cand:
            if len(out) == k:
                break
            cell = grid.unflat(c)
            seen = poses_seeing(fan, cell)
            if seen.size and (dist[seen] >= 0).any():
                out.append((str(_OBJECTS[(i + 1 + len(out)) % len(_OBJECTS)]), cell))
        if len(out) < k:
            raise MapError(f"map {i} has fewer than {k + 1} cells a reachable pose can see; use fewer targets")
        return out

    def _task3d(self, i: int, seed: int) -> Task:
        """Task i of the 3D suite: the 2D suite's room and start, seeded heights and a target voxel
        (task.scene the VoxelMap; task.info the voxel and the FrustumTable it was chosen with)."""
        rng = np.random.default_rng([seed, 7001, i])
        grid = self._map(i, rng)
        free = np.argwhere(grid.cells == FREE)
        y, x = free[int(rng.integers(len(free)))]
        start = Pose(int(x), int(y), int(rng.integers(4)))
        vrng = np.random.default_rng([seed, 7003, i])
        vmap = furnish(grid, vrng)
        table = FrustumTable(vmap, frustum_params(self.fan_params))
        voxel = _visible_target(table, start, vrng)
        if voxel is None:
            raise MapError(f"map {i} has no voxel that a pose reachable from {tuple(start)} can see")
        return Task(f"grid3-{seed}-{i:03d}", grid, start, voxel[:2], str(_OBJECTS[i % len(_OBJECTS)]), scene=vmap,
                    info={"target_voxel": voxel, "frustum": table})

    def reset(self, task: Task) -> None:
        self._task = task

    def observe(self, pose: Pose) -> Frame:
        if self._task is None:
            raise RuntimeError("call reset(task) before observe()")
        return Frame(pose=pose, target_cell=self._task.target_cell, target_voxel=self._task.info.get("target_voxel"))


#: heights (metres) of a furnished block's top, and of the boards a shelf may have
_TOPS = (0.45, 0.75, 1.0, 1.5)
_BOARDS = (0.25, 0.5, 0.75, 1.0, 1.25, 1.5)
HIGH = 1.4  # a target above this (metres, its voxel's centre) is "high": a level camera misses it nearby


def _blocks(grid: GridMap) -> list[list[tuple[int, int]]]:
    """The furniture cells in 4-connected blocks, in row-major order of their first cell."""
    seen = np.zeros(grid.cells.shape, dtype=bool)
    out = []
    for y0, x0 in np.argwhere(grid.cells == FURNITURE):
        if seen[y0, x0]:
            continue
        seen[y0, x0] = True
        stack, block = [(int(x0), int(y0))], []
        while stack:
            x, y = stack.pop()
            block.append((x, y))
            for nx, ny in ((x + 1, y), (x - 1, y), (x, y + 1), (x, y - 1)):
                if grid.in_bounds(nx, ny) and not seen[ny, nx] and grid.cells[ny, nx] == FURNITURE:
                    seen[ny, nx] = True
                    stack.append((nx, ny))
        out.append(sorted(block))
    return out


def furnish(grid: GridMap, rng: np.random.Generator, p_shelf: float = 0.35) -> VoxelMap:
    """The grid's furniture given heights: each block a top of one of _TOPS, or (probability ``p_shelf``) a
    shelf whose cells have 2–3 boards from _BOARDS (VoxelMap.from_grid; 8 levels of 0.25 m)."""
    tops = np.full(grid.cells.shape, 0.75)
    shelves = {}
    for block in _blocks(grid):
        if rng.random() < p_shelf:
            boards = sorted(float(b) for b in rng.choice(_BOARDS, size=int(rng.integers(2, 4)), replace=False))
            shelves.update({cell: boards for cell in block})
        else:
            top = float(rng.choice(_TOPS))
            for x, y in block:
                tops[y, x] = top
    return VoxelMap.from_grid(grid, tops, shelves=shelves)


def _visible_target(table: FrustumTable, start: Pose, rng: np.random.Generator) -> tuple[int, int, int] | None:
    """A holdable voxel some pose reachable from ``start`` sees, off the start's cell: on the floor, on a
    surface up to HIGH, or above it, each kind with equal probability among the kinds the room has."""
    vmap = table.vmap
    n = vmap.n_cells
    dist, _ = bfs(vmap.grid, start)
    idx = np.arange(table.n_poses)
    cell, theta = idx % n, (idx // n // table.n_pitches) % 4
    reach = dist[cell * 4 + theta] >= 0
    seen = np.unique(table.indices[np.repeat(reach, np.diff(table.indptr))])
    seen = seen[seen % n != vmap.grid.flat(start.x, start.y)]
    if not seen.size:
        return None
    z = vmap.centers(seen)[:, 2]
    k = seen // n
    kinds = [s for s in (seen[k == 0], seen[(k > 0) & (z <= HIGH)], seen[z > HIGH]) if s.size]
    pool = kinds[int(rng.integers(len(kinds)))]
    return vmap.unflat(int(pool[int(rng.integers(pool.size))]))


@hookimpl
def lcom_register_environments(register):
    register("grid", GridEnvironment, description="occupancy-grid tasks without images (files or seeded rooms)",
             config=GridConfig)  # a structured config: types checked at compose time, values by GridConfig
