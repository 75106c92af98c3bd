"""Procedural household scenes from a seed: rooms split by walls with doorways, furniture, objects.

:func:`generate_scene` is the generator of :mod:`.scene`'s :class:`~.scene.Scene`
descriptions (the format, its validation and conventions live there).
"""

from __future__ import annotations

import math
import random
from collections import deque
from typing import Any

import numpy as np

from lcom.api import FREE, FURNITURE, WALL, GridMap

from . import assets as cat_lib
from . import objects as lib
from .scene import (
    _FLOORS,
    _WALLS,
    FURNITURE_KINDS,
    MAX_ROOM_CELLS,
    RESOLUTION,
    ROOM_TYPES,
    Furniture,
    FurnitureKind,
    ObjectInstance,
    Room,
    Scene,
    SceneError,
    check_room_type,
)


def _split_rooms(x0: int, y0: int, x1: int, y1: int, walls: np.ndarray, rng: random.Random,
                 doors: list[tuple[int, int]]) -> list[tuple[int, int, int, int]]:
    """Recursively split the interior rectangle with one-cell walls that have 3-cell doorways."""
    w, h = x1 - x0 + 1, y1 - y0 + 1
    if max(w, h) + 2 <= MAX_ROOM_CELLS:
        return [(x0, y0, x1, y1)]
    vertical = w >= h
    span = w if vertical else h
    cut = (x0 if vertical else y0) + span // 2 + rng.randint(-span // 8, span // 8)
    if vertical:
        walls[y0:y1 + 1, cut] = True
        d = rng.randint(y0 + 1, y1 - 3)
        for k in range(3):
            walls[d + k, cut] = False
            doors.append((cut, d + k))
        return (_split_rooms(x0, y0, cut - 1, y1, walls, rng, doors)
                + _split_rooms(cut + 1, y0, x1, y1, walls, rng, doors))
    walls[cut, x0:x1 + 1] = True
    d = rng.randint(x0 + 1, x1 - 3)
    for k in range(3):
        walls[cut, d + k] = False
        doors.append((d + k, cut))
    return (_split_rooms(x0, y0, x1, cut - 1, walls, rng, doors)
            + _split_rooms(x0, cut + 1, x1, y1, walls, rng, doors))


def _connected(free: np.ndarray) -> bool:
    """True if all free cells form one 4-connected component."""
    pts = np.argwhere(free)
    if len(pts) == 0:
        return False
    seen = np.zeros_like(free)
    q = deque([tuple(pts[0])])
    seen[tuple(pts[0])] = True
    n = 1
    H, W = free.shape
    while q:
        y, x = q.popleft()
        for dy, dx in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            ny, nx = y + dy, x + dx
            if 0 <= ny < H and 0 <= nx < W and free[ny, nx] and not seen[ny, nx]:
                seen[ny, nx] = True
                n += 1
                q.append((ny, nx))
    return n == len(pts)


def _place_furniture(kind: FurnitureKind, room: tuple[int, int, int, int], cells: np.ndarray,
                     reserved: np.ndarray, rng: random.Random) -> tuple[int, int, int, int, int] | None:
    """Find a footprint (x, y, w, h, facing) for ``kind`` in ``room`` keeping the free space connected."""
    x0, y0, x1, y1 = room
    a, b = kind.size
    for _ in range(60):
        if max(a, b) > min(x1 - x0 + 1, y1 - y0 + 1) and min(a, b) > min(x1 - x0 + 1, y1 - y0 + 1):
            return None
        if kind.wall:
            side = rng.randrange(4)  # the wall it stands against: 0 north, 1 east, 2 south, 3 west
            facing = (side + 2) % 4
            w, h = (a, b) if side in (0, 2) else (b, a)
            if w > x1 - x0 + 1 or h > y1 - y0 + 1:
                continue
            if side == 0:
                x, y = rng.randint(x0, x1 - w + 1), y1 - h + 1
            elif side == 2:
                x, y = rng.randint(x0, x1 - w + 1), y0
            elif side == 1:
                x, y = x1 - w + 1, rng.randint(y0, y1 - h + 1)
            else:
                x, y = x0, rng.randint(y0, y1 - h + 1)
        else:
            facing = rng.randrange(4)
            w, h = (a, b) if facing in (0, 2) else (b, a)
            if x1 - x0 + 1 - w < 4 or y1 - y0 + 1 - h < 4:
                return None
            x, y = rng.randint(x0 + 2, x1 - w - 1), rng.randint(y0 + 2, y1 - h - 1)
        if x < x0 or y < y0 or x + w - 1 > x1 or y + h - 1 > y1:
            continue
        if (cells[y:y + h, x:x + w] != FREE).any() or reserved[y:y + h, x:x + w].any():
            continue
        # keep a free ring one cell wide around free-standing pieces and in front of wall pieces
        ry0, ry1, rx0, rx1 = max(y - 1, 0), y + h + 1, max(x - 1, 0), x + w + 1
        ring = cells[ry0:ry1, rx0:rx1]
        if not kind.wall and (ring == FURNITURE).any():
            continue
        # rooms connect through reserved doorway cells, so connectivity inside the room suffices
        trial = cells[y0:y1 + 1, x0:x1 + 1].copy()
        trial[y - y0:y - y0 + h, x - x0:x - x0 + w] = FURNITURE
        if not _connected(trial == FREE):
            continue
        room_free = (trial == FREE).mean()
        if room_free < 0.45:
            continue
        return x, y, w, h, facing
    return None


def _disc_clear_of_walls(cx: float, cy: float, r: float, cells: np.ndarray, res: float) -> bool:
    """True if the disc (cx, cy, r) does not intersect any WALL cell square."""
    H, W = cells.shape
    for gy in range(int(math.floor((cy - r) / res)), int(math.floor((cy + r) / res)) + 1):
        for gx in range(int(math.floor((cx - r) / res)), int(math.floor((cx + r) / res)) + 1):
            if not (0 <= gx < W and 0 <= gy < H) or cells[gy, gx] == WALL:
                nx = min(max(cx, gx * res), (gx + 1) * res)
                ny = min(max(cy, gy * res), (gy + 1) * res)
                if (nx - cx) ** 2 + (ny - cy) ** 2 < r * r:
                    return False
    return True


class _Placer:
    """Places object instances one per cell, clear of walls and of each other."""

    def __init__(self, scene_cells: np.ndarray, furniture: list[Furniture], rooms, res: float,
                 reserved: np.ndarray, rng: random.Random):
        self.cells, self.furniture, self.rooms, self.res, self.rng = scene_cells, furniture, rooms, res, rng
        self.reserved = reserved
        self.used: set[tuple[int, int]] = set()
        self.placed: list[ObjectInstance] = []

    def supports_in_room(self, room: int, cat: lib.Category) -> list[Any]:
        out: list[Any] = []
        for i, f in enumerate(self.furniture):
            if f.room == room and FURNITURE_KINDS[f.kind].surface and f.kind in cat.supports:
                out.append(i)
        if "floor" in cat.supports:
            out.append("floor")
        return out

    def place(self, room: int, cat_name: str, colour: str, size: str, asset: str = "") -> ObjectInstance | None:
        """Place one instance (``asset``: a catalogued mesh object, whose footprint comes from its mesh)."""
        cat = lib.category(cat_name)
        sups = self.supports_in_room(room, cat)
        self.rng.shuffle(sups)
        # furniture first: objects on furniture are what the paper's scenes mostly hold
        sups.sort(key=lambda s: (s == "floor" and self.rng.random() < 0.7))
        r = (cat_lib.asset(asset)["radius"] * lib.check_size(size) if asset
             else lib.footprint_radius(cat_name, size))
        res = self.res
        for sup in sups:
            if sup == "floor":
                x0, y0, x1, y1 = (self.rooms[room].x0, self.rooms[room].y0, self.rooms[room].x1, self.rooms[room].y1)
                cand = [(x, y) for y in range(y0, y1 + 1) for x in range(x0, x1 + 1)
                        if self.cells[y, x] == FREE and not self.reserved[y, x]]
                z = 0.0
            else:
                f = self.furniture[sup]
                cand = f.cells()
                z = f.top
            self.rng.shuffle(cand)
            for (gx, gy) in cand[:12]:
                if (gx, gy) in self.used:
                    continue
                for attempt in range(4):
                    j = max(0.0, 0.5 * res - 0.02) if attempt < 3 else 0.0
                    # small jitter: the centre stays ≥ 9 cm inside its cell, so a detector's
                    # mask centroid (a point on the visible surface) still falls in the cell
                    px = (gx + 0.5) * res + self.rng.uniform(-j, j) * 0.3
                    py = (gy + 0.5) * res + self.rng.uniform(-j, j) * 0.3
                    if not _disc_clear_of_walls(px, py, r, self.cells, res):
                        continue
                    if sup != "floor" and not _disc_inside_rect(px, py, 0.6 * r, self.furniture[sup], res):
                        continue
                    if any((o.pos[0] - px) ** 2 + (o.pos[1] - py) ** 2 < (o.radius + r) ** 2 * 0.8
                           and abs(o.pos[2] - z) < 0.3 for o in self.placed):
                        continue
                    obj = ObjectInstance(cat_name, colour, size, [gx, gy], [round(px, 4), round(py, 4), z],
                                         round(self.rng.uniform(0, 360), 2), sup, room, asset)
                    self.used.add((gx, gy))
                    self.placed.append(obj)
                    return obj
        return None


def place_object(scene: Scene, category: str, colour: str, size: str = "medium", asset: str = "", seed: int = 0,
                 room: int | None = None) -> ObjectInstance:
    """Put one more object into ``scene`` (in place) with the generator's rules; return it.

    ``asset``: a catalogued mesh object (``category`` and ``colour`` are then the
    asset's). It lands in a free cell of ``room`` (None: any room, tried in a seeded
    order), on a surface its category allows, clear of walls and of the objects
    already there. Raises :class:`~.scene.SceneError` if no cell fits.
    """
    if asset:
        e = cat_lib.asset(asset)
        cat_lib.check_available(e)
        category, colour = e["category"], e["colour"]
    rng = random.Random(seed)
    cells = scene.gridmap.cells
    placer = _Placer(cells, scene.furniture, scene.rooms, scene.resolution, np.zeros(cells.shape, dtype=bool), rng)
    placer.used = {tuple(o.cell) for o in scene.objects}
    placer.placed = list(scene.objects)
    rooms = [room] if room is not None else rng.sample(range(len(scene.rooms)), len(scene.rooms))
    for ri in rooms:
        obj = placer.place(ri, category, colour, size, asset)
        if obj is not None:
            scene.objects.append(obj)
            return obj
    raise SceneError(f"no free cell of the scene fits a {size} {category}")


def _disc_inside_rect(px: float, py: float, r: float, f: Furniture, res: float) -> bool:
    return (f.x * res + r <= px <= (f.x + f.w) * res - r) and (f.y * res + r <= py <= (f.y + f.h) * res - r)


#: what a scene's objects are made of (``objects=``)
OBJECT_KINDS = ("primitives", "assets", "mixed")


def check_objects(kind: str, key: str = "objects") -> str:
    if kind not in OBJECT_KINDS:
        raise SceneError(f"unknown {key} {kind!r}; choose one of {', '.join(OBJECT_KINDS)}")
    return kind


def asset_pool(split: str) -> list[dict]:
    """The catalogued assets a scene of ``split`` draws from: the split's, plus the train assets as distractors.

    Sorted by id, so a seed gives the same scene whatever order the catalogue files list them in.
    """
    cat_lib.check_split(split)
    pool = [e for e in cat_lib.assets().values() if cat_lib.in_split(e, split) or e["split"] == "train"]
    usable = []
    for e in pool:
        try:
            cat_lib.check_available(e)
            usable.append(e)
        except cat_lib.CatalogueError:
            pass  # the packs' entries without the packs: a user's own objects still make asset rooms
    if not usable:
        hint = f"; {cat_lib.INSTALL_HINT}" if not cat_lib.packs_installed() else ""
        raise cat_lib.CatalogueError(f"no usable catalogued asset in split {split!r}{hint}")
    return sorted(usable, key=lambda e: e["id"])


def _pick_asset(rng: random.Random, pool: list[dict], room_type: str, prev: list[ObjectInstance],
                generated: tuple[list[dict], list[dict], float] | None = None) -> dict | None:
    """An asset for the next object: distractors as for primitives (same category, or same colour), else any.

    ``generated``: (generated entries, the others, share): the pool is the generated entries with
    probability ``share`` (when both kinds are there), else the others.
    """
    if generated is not None and generated[0] and generated[1]:
        pool = generated[0] if rng.random() < generated[2] else generated[1]
    here = [e for e in pool if room_type in cat_lib.category_supports(e["category"])[1]] or pool
    used = {o.asset for o in prev}
    r = rng.random()
    base = rng.choice(prev) if prev else None
    if base is not None and r < 0.3:  # same category, another asset
        options = [e for e in pool if e["category"] == base.category and e["id"] not in used]
    elif base is not None and r < 0.5:  # same colour, another category
        options = [e for e in here if e["colour"] == base.colour and e["category"] != base.category
                   and e["id"] not in used]
    else:
        options = [e for e in here if e["id"] not in used]
    return rng.choice(options) if options else None


def generate_scene(seed: int, width: int = 16, height: int = 16, room_type: str | None = None,
                   objects_per_room: int | None = None, name: str = "", objects: str = "primitives",
                   split: str = "all", world: str = "procedural", textures: float = 0.0,
                   generated_share: float | None = None) -> Scene:
    """Generate a scene from ``seed``.

    ``room_type``: one of :data:`ROOM_TYPES` for every room (None: drawn by seed).
    ``objects_per_room``: instances per room (None: 7–10 in a 16×16 room,
    scaled by area). Distractors share the category or the colour of other
    instances so that referring expressions need colour, size or relations.
    ``objects``: ``primitives`` (the built-in library), ``assets`` (catalogued
    mesh objects of :func:`asset_pool` ``(split)``) or ``mixed`` (each object
    either, with probability ½). Rooms and furniture depend on the seed only.
    ``world``: ``procedural`` looks, or ``assets`` (the packs' textures: :func:`.world.dress`).
    ``textures``: the share of primitive objects that wear a pack image tinted by
    their colour (domain randomisation for training: :func:`.world.randomise_textures`).
    ``generated_share``: the share of mesh objects drawn from the generated entries of the pool
    (``source: generated``, :mod:`.shapes`), the rest from the other catalogued assets (None: one pool).
    """
    if room_type is not None:
        check_room_type(room_type)
    check_objects(objects)
    pool = asset_pool(split) if objects != "primitives" else []
    generated = None
    if generated_share is not None:
        generated = ([e for e in pool if e.get("source") == "generated"],
                     [e for e in pool if e.get("source") != "generated"], generated_share)
    if width < 8 or height < 8:
        raise SceneError(f"a household scene needs at least 8x8 cells, got {width}x{height}")
    if width > 256 or height > 256:
        raise SceneError(f"at most 256x256 cells, got {width}x{height}")
    rng = random.Random(seed)
    res = RESOLUTION
    wallmask = np.zeros((height, width), dtype=bool)
    wallmask[0, :] = wallmask[-1, :] = wallmask[:, 0] = wallmask[:, -1] = True
    doors: list[tuple[int, int]] = []
    rects = _split_rooms(1, 1, width - 2, height - 2, wallmask, rng, doors)
    cells = np.where(wallmask, WALL, FREE).astype(np.int8)
    reserved = np.zeros_like(wallmask)
    for (dx, dy) in doors:  # keep doorways and their approaches clear
        reserved[max(dy - 1, 0):dy + 2, max(dx - 1, 0):dx + 2] = True
    types = list(ROOM_TYPES)
    rooms: list[Room] = []
    first = rng.randrange(4)
    for i, (x0, y0, x1, y1) in enumerate(rects):
        rt = room_type or types[(first + i) % 4] if len(rects) > 1 else (room_type or rng.choice(types))
        f1 = rng.choice(_FLOORS)
        f2 = tuple(min(1.0, c * rng.uniform(0.8, 0.95)) for c in f1)
        rooms.append(Room(rt, x0, y0, x1, y1, [round(c, 3) for c in f1], [round(c, 3) for c in f2],
                          rng.choice(("checker", "gradient", "flat")), list(rng.choice(_WALLS))))
    furniture: list[Furniture] = []
    for ri, (room, rect) in enumerate(zip(rooms, rects)):
        req, opt = ROOM_TYPES[room.type]
        kinds = list(req) + rng.sample(opt, k=rng.randint(1, len(opt)))
        for k in kinds:
            kind = FURNITURE_KINDS[k]
            spot = _place_furniture(kind, rect, cells, reserved, rng)
            if spot is None:
                continue
            x, y, w, h, facing = spot
            cells[y:y + h, x:x + w] = FURNITURE
            furniture.append(Furniture(k, x, y, w, h, facing, list(rng.choice(kind.colours)), ri))
    placer = _Placer(cells, furniture, rooms, res, reserved, rng)
    for ri, (room, rect) in enumerate(zip(rooms, rects)):
        area = (rect[2] - rect[0] + 1) * (rect[3] - rect[1] + 1)
        n = objects_per_room if objects_per_room is not None else max(4, round(rng.randint(7, 10) * area / 196))
        cats = lib.categories_for_room(room.type)
        made = 0
        tries = 0
        while made < n and tries < 4 * n + 10:
            tries += 1
            prev = [o for o in placer.placed if o.room == ri]
            if objects == "assets" or (objects == "mixed" and rng.random() < 0.5):
                e = _pick_asset(rng, pool, room.type, [o for o in prev if o.asset], generated)
                if e is not None and placer.place(ri, e["category"], e["colour"], "medium", e["id"]) is not None:
                    made += 1
                continue
            prev = [o for o in prev if not o.asset]  # a primitive's distractors are primitives
            r = rng.random()
            if prev and r < 0.3:  # same category, another colour (or size)
                base = rng.choice(prev)
                cat = base.category
                colours = [c for c in lib.category(cat).colours if c != base.colour]
                colour = rng.choice(colours) if colours and rng.random() < 0.75 else base.colour
                size = rng.choice([s for s in lib.SIZES if s != base.size]) if colour == base.colour else \
                    rng.choice(list(lib.SIZES))
            elif prev and r < 0.5:  # same colour, another category
                base = rng.choice(prev)
                options = [c for c in cats if c != base.category and base.colour in lib.category(c).colours]
                if not options:
                    continue
                cat, colour, size = rng.choice(options), base.colour, rng.choice(list(lib.SIZES))
            else:
                cat = rng.choice(cats)
                colour = rng.choice(lib.category(cat).colours)
                size = rng.choices(list(lib.SIZES), weights=(1, 2, 1))[0]
            if placer.place(ri, cat, colour, size) is not None:
                made += 1
    gm = GridMap(cells, res)
    light = [round(rng.uniform(-0.5, 0.5), 3), round(rng.uniform(-0.5, 0.5), 3), -1.0]
    scene = Scene(seed=seed, width=width, height=height, grid=gm.to_text().splitlines(), rooms=rooms,
                  furniture=furniture, objects=placer.placed, light_dir=light,
                  light_diffuse=round(rng.uniform(0.45, 0.75), 3), ambient=round(rng.uniform(0.25, 0.4), 3),
                  resolution=res, name=name or f"household-{seed}")
    if world == "assets":
        from .world import dress

        cat_lib.pack_root()  # the install hint, before anything else
        dress(scene)
    elif world != "procedural":
        raise SceneError(f"unknown world {world!r}; choose procedural or assets")
    if textures:
        from .world import randomise_textures

        try:
            randomise_textures(scene, textures)
        except ValueError as e:
            raise SceneError(str(e)) from None
    return scene


