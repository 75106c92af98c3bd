"""Learn where each object category stands relative to the furniture, from generated training scenes.

    python -m lcom_plugins.environments.household.cooccurrence [--scenes 400] [--seed 0] [--radius 1]
        [--objects primitives|assets|mixed] [--out plugins/environments/household/cooccurrence.json]

Counts, over scenes generated from ``derive_seed("cooccurrence", seed, i)`` (a namespace no task
suite or detector dataset draws from), how often a target of each category lies within ``radius``
cells of each furniture kind, and how often any candidate cell does; and, for every object and every
other category in its room, the Chebyshev distance to the nearest object of that category (with each
category's mean footprint): the table of :class:`lcom.model.correlation.CooccurrenceTable`, whose
prior is ``hint=correlation`` and whose object pairs drive ``correlated=`` (docs/design.md §10). The shipped table is the default command's output; nothing about which
category goes where is written by hand — it is whatever the generator's placement produced.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from lcom.api import CooccurrenceError, CooccurrenceTable, CorrelatedObject, near_mask

from .scene import FURNITURE_KINDS, ROOM_TYPES, Scene

HERE = Path(__file__).resolve().parent
#: the shipped table (the default command's output)
DEFAULT_TABLE = HERE / "cooccurrence.json"


def landmark_masks(scene: Scene, radius: int) -> dict[str, np.ndarray]:
    """n_f for every furniture kind in the scene: flat masks of the cells near a piece of that kind."""
    by_kind: dict[str, list[list[tuple[int, int]]]] = {}
    for f in scene.furniture:
        by_kind.setdefault(f.kind, []).append(f.cells())
    return {k: near_mask(scene.width, scene.height, cells, radius) for k, cells in by_kind.items()}


def learn(scenes: int, seed: int = 0, radius: int = 1, objects: str = "primitives", size: int = 16) -> CooccurrenceTable:
    """The table counted over ``scenes`` generated rooms (the suites' size and room types in turn)."""
    from .generate import generate_scene
    from .suites import derive_seed

    if scenes < 1 or radius < 0:
        raise CooccurrenceError(f"need scenes >= 1 and radius >= 0, got scenes={scenes}, radius={radius}")
    table = CooccurrenceTable(radius=radius, landmarks=sorted(FURNITURE_KINDS),
                              source=f"cooccurrence --scenes {scenes} --seed {seed} --radius {radius} --objects {objects}")
    types = list(ROOM_TYPES)
    radii: dict[str, list[float]] = {}
    for i in range(scenes):
        scene = generate_scene(derive_seed("cooccurrence", seed, i), size, size, room_type=types[i % 4], objects=objects)
        grid = scene.gridmap
        table.add_scene(grid.candidate_mask, landmark_masks(scene, radius),
                        [(o.category, grid.flat(int(o.cell[0]), int(o.cell[1]))) for o in scene.objects])
        table.add_pairs([(o.category, int(o.cell[0]), int(o.cell[1]), int(o.room)) for o in scene.objects])
        for o in scene.objects:
            radii.setdefault(o.category, []).append(float(o.radius))
    table.object_radius = {c: round(sum(v) / len(v), 4) for c, v in sorted(radii.items())}
    return table


_tables: dict[str, CooccurrenceTable] = {}


def load_table(path: str | Path = DEFAULT_TABLE) -> CooccurrenceTable:
    """The table at ``path`` (cached per path: every task of a run reads the same file)."""
    key = str(Path(path).resolve())
    if key not in _tables:
        _tables[key] = CooccurrenceTable.load(path)
    return _tables[key]


def correlation_prior(scene: Scene, category: str, confidence: float, table: CooccurrenceTable | None = None
                      ) -> np.ndarray:
    """b₀ over the scene's cells for a target of ``category`` (:meth:`CooccurrenceTable.prior`)."""
    table = table or load_table()
    return table.prior(scene.gridmap.candidate_mask, landmark_masks(scene, table.radius), category, confidence)


def correlated_object(scene: Scene, info: dict, choice: str, table: CooccurrenceTable | None = None
                      ) -> CorrelatedObject | None:
    """What a search for the task's target (``info``: its category and index) looks for beside it.

    ``choice``: ``auto`` (:meth:`CooccurrenceTable.choose_correlated`) or a category. None where the
    target's category is unknown, the choice is the target's own category, or the pair never shared a
    room in training. C's cell is its object nearest the target in the target's room (None: none there).
    """
    from . import language

    table = table or load_table()
    category = info.get("category")
    if category is None:
        return None
    other = table.choose_correlated(category) if choice == "auto" else choice
    if other is None or other == category:
        return None
    kernel = table.kernel(category, other)
    if kernel is None:
        return None
    cell = None
    t = info.get("target_index")
    j = nearest_in_room(scene, int(t), other) if t is not None else None
    if j is not None:
        cell = (int(scene.objects[j].cell[0]), int(scene.objects[j].cell[1]))
    return CorrelatedObject(other, language.phrase({"category": other}), kernel, cell)


def nearest_in_room(scene: Scene, target: int, category: str) -> int | None:
    """The index of ``category``'s object nearest object ``target`` in its room (Chebyshev distance, then by
    cell); None if the room has none. A search's correlated object C is this one."""
    t = scene.objects[target]
    near = [i for i, o in enumerate(scene.objects) if o.category == category and o.room == t.room]
    if not near:
        return None
    return min(near, key=lambda i: (max(abs(scene.objects[i].cell[0] - t.cell[0]),
                                        abs(scene.objects[i].cell[1] - t.cell[1])), tuple(scene.objects[i].cell)))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m lcom_plugins.environments.household.cooccurrence",
                                description=__doc__.split("\n\n")[0])
    p.add_argument("--scenes", type=int, default=400, help="training scenes to count (default 400)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--radius", type=int, default=1, help="'near': within this many cells (Chebyshev; default 1)")
    p.add_argument("--objects", default="primitives", choices=["primitives", "assets", "mixed"])
    p.add_argument("--out", default=str(DEFAULT_TABLE))
    p.add_argument("--show", nargs="*", metavar="CATEGORY", help="print the lifts p_cf / q_f of these categories")
    a = p.parse_args(argv)
    try:
        table = learn(a.scenes, a.seed, a.radius, a.objects)
        table.save(a.out)
    except (CooccurrenceError, OSError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"wrote {a.out}: {sum(table.targets.values())} objects of {len(table.targets)} categories, "
          f"{table.cells} candidate cells, {a.scenes} scenes")
    for c in a.show or []:
        lifts = sorted(table.lift(c).items(), key=lambda kv: -kv[1])
        print(f"  {c}: " + ", ".join(f"{f} x{v:.2f}" for f, v in lifts[:5]))
        other = table.choose_correlated(c)
        if other is not None:
            print(f"    correlated=auto: {other} (nearest within 2 cells for {table.near_rate(c, other):.2f} of {c})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
