"""Task suites fixed by seed: ``paper``, ``large``, ``big`` (and ``smoke`` for quick checks).

A suite is a list of scenes, each with a few targets; a :class:`lcom.plugin.interfaces.Task`
per (scene, target) carries the grid, a start pose on a free cell, the target's
cell, the referring expression (unique in the scene, with viewpoint relations
relative to the start pose) and the :class:`~.scene.Scene` itself.

Scene seeds are derived from ``(suite, seed, index)`` by hashing, so suites and
the dataset builder's training scenes (namespace ``dataset``) never share a
scene, and ``tasks(n, seed)`` returns the first ``n`` tasks of the same list.
"""

from __future__ import annotations

import hashlib
import random
from dataclasses import dataclass

import numpy as np

from lcom.api import FREE, Pose, Task, group_tasks

from . import assets as cat_lib
from . import language
from .generate import check_objects, generate_scene
from .scene import ROOM_TYPES, Scene


@dataclass(frozen=True)
class SuiteSpec:
    """``scenes`` scenes of ``size``×``size`` cells with ``targets`` targets each."""

    scenes: int
    targets: int
    size: int
    description: str


SUITES: dict[str, SuiteSpec] = {
    "paper": SuiteSpec(15, 2, 16, "15 rooms (4x4 m, 16x16 cells) x 2 targets = 30 tasks, as the paper"),
    "large": SuiteSpec(100, 3, 16, "100 rooms x 3 targets = 300 tasks"),
    "big": SuiteSpec(10, 2, 64, "10 houses of 16x16 m (64x64 cells, several rooms) x 2 targets"),
    "smoke": SuiteSpec(2, 1, 12, "2 small rooms x 1 target, for quick checks"),
}


class UnknownSuiteError(ValueError):
    pass


def suite_spec(name: str) -> SuiteSpec:
    try:
        return SUITES[name]
    except KeyError:
        raise UnknownSuiteError(f"unknown task suite {name!r}; valid suites: {', '.join(SUITES)}") from None


def derive_seed(*parts) -> int:
    """A stable 31-bit seed from any hashable parts (Python's hash() is salted per process)."""
    h = hashlib.sha256(":".join(str(p) for p in parts).encode()).digest()
    return int.from_bytes(h[:4], "little") & 0x7FFFFFFF


def _distractor_score(scene: Scene, i: int) -> int:
    o = scene.objects[i]
    return sum((p.category == o.category) + (p.colour == o.colour) for j, p in enumerate(scene.objects) if j != i)


def pick_start(scene: Scene, target: int, rng: random.Random, min_dist: float = 1.5) -> Pose:
    """A start pose on a free cell with no object, at least ``min_dist`` metres from the target if possible."""
    cells = scene.gridmap.cells
    occupied = {tuple(o.cell) for o in scene.objects}
    free = [(int(x), int(y)) for y, x in np.argwhere(cells == FREE) if (int(x), int(y)) not in occupied]
    tx, ty = scene.objects[target].pos[:2]
    res = scene.resolution
    far = [c for c in free if ((c[0] + 0.5) * res - tx) ** 2 + ((c[1] + 0.5) * res - ty) ** 2 >= min_dist ** 2]
    x, y = rng.choice(far or free)
    return Pose(x, y, rng.randrange(4))


def target_filter(split: str | None):
    """Which objects may be targets for a split selector (None / ``all``: any; else the split's catalogued assets)."""
    if split in (None, "all"):
        return None
    cat_lib.check_split(split)
    return lambda o: bool(o.asset) and cat_lib.in_split(cat_lib.asset(o.asset), split)


def scene_tasks(scene: Scene, k: int, rng: random.Random, prefix: str, fan=None, split: str | None = None
                ) -> list[Task]:
    """``k`` tasks in ``scene``: targets with distractors first, each with a unique expression.

    With ``fan`` (a :class:`lcom.model.fan.FanParams`), targets must lie in the fan
    region V of at least one pose reachable from the start. With ``split``, only
    catalogued assets of that split are targets (:func:`target_filter`).
    """
    allowed = target_filter(split)
    order = list(range(len(scene.objects)))
    rng.shuffle(order)
    order.sort(key=lambda i: -min(_distractor_score(scene, i), 2))
    grid = scene.gridmap
    table = None
    if fan is not None:
        from lcom.api import FanTable

        table = FanTable(grid, fan)
    out: list[Task] = []
    for i in order:
        if len(out) >= k:
            break
        if allowed is not None and not allowed(scene.objects[i]):
            continue
        start = pick_start(scene, i, rng)
        cell = tuple(scene.objects[i].cell)
        if table is not None:
            from lcom.api import bfs, poses_seeing

            dist, _ = bfs(grid, start)
            seen = poses_seeing(table, cell)
            if not (seen.size and (dist[seen] >= 0).any()):
                continue
        expr = language.refer(scene, i, pose=start, rng=rng)
        if expr is None:
            continue
        o = scene.objects[i]
        out.append(Task(
            task_id=f"{prefix}-t{len(out)}", grid=grid, start=start, target_cell=(int(cell[0]), int(cell[1])),
            language=expr, scene=scene,
            info={"target_index": i, "category": o.category, "colour": o.colour, "size": o.size,
                  "support": scene.support_noun(o), "room_type": scene.rooms[o.room].type, "scene_seed": scene.seed,
                  **({"asset": o.asset, "split": cat_lib.asset(o.asset)["split"]} if o.asset else {})},
        ))
    return out


def build_suite(name: str, seed: int = 0, n: int | None = None, fan=None, objects: str = "primitives",
                split: str = "all", world: str = "procedural", targets: int = 1) -> list[Task]:
    """The first ``n`` tasks (None: all) of suite ``name`` fixed by ``seed``.

    ``targets`` ≥ 2: each room draws max(its targets, ``targets``) distinct objects and groups
    them into tasks of ``targets`` objects each (:func:`lcom.run.episode.group_tasks`).

    ``objects`` / ``split``: the scenes' objects (:func:`.generate.generate_scene`) and, for
    ``assets`` / ``mixed``, the split the targets come from; ``world``: the rooms' look. The
    rooms are those of the primitive suite; only the objects and the looks change.
    """
    spec = suite_spec(name)
    check_objects(objects)
    split_targets = split if objects != "primitives" else None
    types = list(ROOM_TYPES)
    out: list[Task] = []
    for s in range(spec.scenes):
        if n is not None and len(out) >= n:
            break
        sseed = derive_seed("suite", name, seed, s)
        # the paper's four room categories in turn (one type per house in `big`)
        room_type = types[s % 4] if spec.size <= 22 else None
        tag = "" if objects == "primitives" else f"-{objects}-{split}"
        scene = generate_scene(sseed, spec.size, spec.size, room_type=room_type, name=f"{name}-{seed}-{s:03d}{tag}",
                               objects=objects, split=split, world=world)
        rng = random.Random(derive_seed("targets", name, seed, s))
        room = scene_tasks(scene, max(spec.targets, targets), rng, f"household-{name}{tag}-{seed}-{s:03d}", fan=fan,
                           split=split_targets)
        out.extend(room if targets == 1 else group_tasks(room, targets))
    return out if n is None else out[:n]
