"""``env=grid``: search tasks on occupancy grids, with no images.

Maps come from text files (``maps: [path, ...]``, the format of
:mod:`lcom.model.grid`) or from a seeded generator of rooms: border walls, an
interior wall with a doorway, and furniture blocks. Frames carry only the
pose and the privileged target cell, so it pairs with ``detector=simulated``
or ``detector=perfect``: the core runs end to end without a renderer.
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
    GridMap,
    MapError,
    Pose,
    Task,
    bfs,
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

    def __post_init__(self) -> None:
        if isinstance(self.maps, str):
            raise ValueError(f"env.maps must be a list of map files, e.g. env.maps=[{self.maps}], got {self.maps!r}")
        integer("env.width", self.width, 6, " (cells of a generated room)")
        integer("env.height", self.height, 6, " (cells of a generated room)")
        integer("env.n_tasks", self.n_tasks, 1, " (tasks in the suite)")
        integer("env.furniture", self.furniture, 0, " (furniture blocks per room)")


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

    def reset(self, task: Task) -> None:
        self._task = task

    def observe(self, pose: Pose) -> Frame:
        if self._task is None:
            raise RuntimeError("call reset(task) before observe()")
        return Frame(pose=pose, target_cell=self._task.target_cell)


@hookimpl
def lcom_register_environments(register):
    register("grid", GridEnvironment, description="occupancy-grid tasks without images (files or seeded rooms)",
             config=GridConfig)  # a structured config: types checked at compose time, values by GridConfig
