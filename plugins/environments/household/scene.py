"""Procedural household scenes: rooms, walls, furniture and objects, all from a seed.

A :class:`Scene` is a plain description (JSON-serialisable, see
:meth:`Scene.to_json`); the MJCF model, the occupancy grid and the pictures are
all derived from it deterministically, so the same file renders the same
pixels. Geometry conventions are lcom's (:mod:`lcom.grid`): x east, y north,
z up, cell (x, y) spans ``[x·res, (x+1)·res) × [y·res, (y+1)·res)``.

* The border cells are walls; grids larger than :data:`MAX_ROOM_CELLS` are
  split into several rooms by one-cell-thick interior walls with doorways.
* Furniture occupies whole cells (its footprint rectangle); its geometry
  stays inside those cells. Furniture cells are ``FURNITURE`` in the grid.
* Each object rests on the floor of a free cell or on the top of a furniture
  piece, one object per cell; its centre lies inside its stated cell and its
  footprint clears every wall cell.

Room types (the paper's four AI2-THOR categories): :data:`ROOM_TYPES`.
Furniture kinds: :data:`FURNITURE_KINDS`.
"""

from __future__ import annotations

import json
import math
import random
from collections import deque
from dataclasses import asdict, dataclass, field
from typing import Any, Sequence

import numpy as np

from lcom.grid import FREE, FURNITURE, WALL, GridMap

from . import objects as lib

FORMAT = "lcom-household-scene"
VERSION = 1
RESOLUTION = 0.25
#: a room side longer than this (cells, walls included) is split by an interior wall
MAX_ROOM_CELLS = 22
WALL_HEIGHT = 2.4


class SceneError(ValueError):
    """A scene description that fails validation; the message names the field."""


class UnknownRoomTypeError(ValueError):
    """A room type the generator does not know."""


@dataclass(frozen=True)
class FurnitureKind:
    """A furniture kind: footprint (cells along the wall × cells deep), top height, placement.

    ``surface``: objects may rest on its top at ``height``. ``wall``: its back
    stands against a wall, else it stands free in the room.
    """

    name: str
    size: tuple[int, int]
    height: float
    surface: bool
    wall: bool
    colours: tuple[tuple[float, float, float], ...]

    @property
    def noun(self) -> str:
        return self.name.replace("_", " ")


_WOOD = ((0.55, 0.38, 0.22), (0.68, 0.52, 0.34), (0.40, 0.27, 0.16), (0.80, 0.68, 0.50))
_PAINT = ((0.85, 0.85, 0.82), (0.35, 0.45, 0.55), (0.60, 0.62, 0.58), (0.25, 0.25, 0.28))
_FABRIC = ((0.30, 0.35, 0.50), (0.55, 0.50, 0.45), (0.45, 0.20, 0.20), (0.35, 0.45, 0.35))
_CERAMIC = ((0.95, 0.95, 0.95), (0.90, 0.92, 0.95))

FURNITURE_KINDS: dict[str, FurnitureKind] = {
    k.name: k
    for k in [
        FurnitureKind("table", (3, 2), 0.75, True, False, _WOOD),
        FurnitureKind("coffee_table", (3, 2), 0.42, True, False, _WOOD),
        FurnitureKind("counter", (5, 2), 0.90, True, True, _PAINT),
        FurnitureKind("shelf", (3, 1), 0.95, True, True, _WOOD),
        FurnitureKind("bed", (5, 7), 0.50, True, True, _FABRIC),
        FurnitureKind("nightstand", (2, 2), 0.55, True, True, _WOOD),
        FurnitureKind("desk", (4, 2), 0.75, True, True, _WOOD),
        FurnitureKind("sofa", (6, 3), 0.45, True, True, _FABRIC),
        FurnitureKind("tv_stand", (5, 2), 0.50, True, True, _WOOD),
        FurnitureKind("sink", (3, 2), 0.85, True, True, _CERAMIC),
        FurnitureKind("bathtub", (7, 3), 0.55, True, True, _CERAMIC),
        FurnitureKind("toilet", (2, 2), 0.42, False, True, _CERAMIC),
        FurnitureKind("fridge", (3, 3), 1.80, False, True, _CERAMIC),
        FurnitureKind("wardrobe", (4, 2), 1.90, False, True, _WOOD),
    ]
}

#: room type → (required furniture, optional furniture)
ROOM_TYPES: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "kitchen": (("counter", "table"), ("fridge", "shelf", "counter")),
    "living_room": (("sofa", "coffee_table"), ("tv_stand", "shelf", "table")),
    "bedroom": (("bed", "nightstand"), ("desk", "wardrobe", "shelf", "nightstand")),
    "bathroom": (("sink", "bathtub"), ("toilet", "shelf", "counter")),
}

# Floor and wall looks (varied by seed).
_FLOORS = ((0.62, 0.45, 0.28), (0.75, 0.62, 0.45), (0.45, 0.32, 0.22), (0.82, 0.80, 0.76),
           (0.55, 0.55, 0.58), (0.70, 0.66, 0.58))
_WALLS = ((0.92, 0.90, 0.85), (0.85, 0.88, 0.90), (0.90, 0.86, 0.78), (0.80, 0.84, 0.78), (0.95, 0.95, 0.95))


def check_room_type(name: str) -> str:
    if name not in ROOM_TYPES:
        raise UnknownRoomTypeError(f"unknown room type {name!r}; valid room types: {', '.join(ROOM_TYPES)}")
    return name


def furniture_kind(name: str) -> FurnitureKind:
    try:
        return FURNITURE_KINDS[name]
    except KeyError:
        raise SceneError(f"unknown furniture kind {name!r}; valid kinds: {', '.join(FURNITURE_KINDS)}") from None


# ---------------------------------------------------------------- description
@dataclass
class Room:
    """A rectangular room: its interior cells ``x0..x1 × y0..y1`` (inclusive) and its look."""

    type: str
    x0: int
    y0: int
    x1: int
    y1: int
    floor_rgb1: list[float]
    floor_rgb2: list[float]
    floor_texture: str  # "checker" | "gradient" | "flat"
    wall_rgb: list[float]


@dataclass
class Furniture:
    """A furniture piece: footprint cells ``x..x+w-1 × y..y+h-1``; ``facing`` its front (N,E,S,W = 0..3)."""

    kind: str
    x: int
    y: int
    w: int
    h: int
    facing: int
    rgb: list[float]
    room: int

    def cells(self) -> list[tuple[int, int]]:
        return [(cx, cy) for cy in range(self.y, self.y + self.h) for cx in range(self.x, self.x + self.w)]

    @property
    def top(self) -> float:
        return FURNITURE_KINDS[self.kind].height


@dataclass
class ObjectInstance:
    """An object: its attributes, the cell it is in, its world position (base centre) and yaw (degrees)."""

    category: str
    colour: str
    size: str
    cell: list[int]
    pos: list[float]
    yaw: float
    support: Any  # "floor" or a furniture index
    room: int

    @property
    def radius(self) -> float:
        return lib.footprint_radius(self.category, self.size)


@dataclass
class Scene:
    """A whole scene description. ``grid`` is the occupancy map in lcom's text format (north at the top)."""

    seed: int
    width: int
    height: int
    grid: list[str]
    rooms: list[Room]
    furniture: list[Furniture]
    objects: list[ObjectInstance]
    light_dir: list[float]
    light_diffuse: float
    ambient: float
    resolution: float = RESOLUTION
    wall_height: float = WALL_HEIGHT
    name: str = ""
    format: str = FORMAT
    version: int = VERSION
    _grid_cache: GridMap | None = field(default=None, repr=False, compare=False)

    # ---------------------------------------------------------------- views
    @property
    def gridmap(self) -> GridMap:
        """The occupancy grid (walls, furniture, free cells)."""
        if self._grid_cache is None:
            self._grid_cache = GridMap.from_text("\n".join(self.grid), self.resolution)
        return self._grid_cache

    def room_of(self, x: int, y: int) -> int:
        for i, r in enumerate(self.rooms):
            if r.x0 <= x <= r.x1 and r.y0 <= y <= r.y1:
                return i
        return -1

    def support_noun(self, obj: ObjectInstance) -> str:
        return "floor" if obj.support == "floor" else FURNITURE_KINDS[self.furniture[obj.support].kind].noun

    # ---------------------------------------------------------------- files
    def to_dict(self) -> dict:
        d = asdict(self)
        d.pop("_grid_cache", None)
        return d

    def to_json(self, indent: int | None = 1) -> str:
        return json.dumps(self.to_dict(), indent=indent)

    def save(self, path: str) -> None:
        with open(path, "w", encoding="utf-8") as f:
            f.write(self.to_json())

    @classmethod
    def from_dict(cls, d: dict) -> Scene:
        return validate_scene_dict(d)

    @classmethod
    def from_json(cls, text: str) -> Scene:
        try:
            d = json.loads(text)
        except json.JSONDecodeError as e:
            raise SceneError(f"scene file is not valid JSON: {e}") from None
        return validate_scene_dict(d)

    @classmethod
    def load(cls, path: str) -> Scene:
        with open(path, encoding="utf-8") as f:
            try:
                return cls.from_json(f.read())
            except SceneError as e:
                raise SceneError(f"{path}: {e}") from None


# ---------------------------------------------------------------- validation
def _need(d: dict, key: str, types, where: str):
    if not isinstance(d, dict) or key not in d:
        raise SceneError(f"missing field '{where}{key}'")
    v = d[key]
    if types is float and isinstance(v, int) and not isinstance(v, bool):
        v = float(v)
    if not isinstance(v, types) or isinstance(v, bool) and types is not bool:
        tn = types.__name__ if isinstance(types, type) else "/".join(t.__name__ for t in types)
        raise SceneError(f"field '{where}{key}' must be {tn}, got {type(v).__name__} {v!r}")
    return v


def _rgb(v, where: str) -> list[float]:
    if not (isinstance(v, list) and len(v) == 3 and all(isinstance(c, (int, float)) and 0 <= c <= 1 for c in v)):
        raise SceneError(f"field '{where}' must be three numbers in [0, 1], got {v!r}")
    return [float(c) for c in v]


def validate_scene_dict(d: Any) -> Scene:
    """Check a scene description field by field; raise :class:`SceneError` naming the first bad field."""
    if not isinstance(d, dict):
        raise SceneError(f"a scene must be a JSON object, got {type(d).__name__}")
    fmt = d.get("format", FORMAT)
    if fmt != FORMAT:
        raise SceneError(f"field 'format' must be {FORMAT!r}, got {fmt!r}")
    if d.get("version", VERSION) != VERSION:
        raise SceneError(f"field 'version' must be {VERSION}, got {d.get('version')!r}")
    width = _need(d, "width", int, "")
    height = _need(d, "height", int, "")
    res = _need(d, "resolution", float, "")
    if not res > 0:
        raise SceneError(f"field 'resolution' must be positive, got {res}")
    rows = _need(d, "grid", list, "")
    if len(rows) != height or any(not isinstance(r, str) or len(r) != width for r in rows):
        raise SceneError(f"field 'grid' must be {height} strings of {width} characters ('.', '=', '#')")
    try:
        gm = GridMap.from_text("\n".join(rows), res)
    except ValueError as e:
        raise SceneError(f"field 'grid': {e}") from None
    cells = gm.cells
    rooms = []
    for i, r in enumerate(_need(d, "rooms", list, "")):
        w = f"rooms[{i}]."
        rt = _need(r, "type", str, w)
        if rt not in ROOM_TYPES:
            raise SceneError(f"field '{w}type': unknown room type {rt!r}; valid room types: {', '.join(ROOM_TYPES)}")
        x0, y0, x1, y1 = (_need(r, k, int, w) for k in ("x0", "y0", "x1", "y1"))
        if not (0 <= x0 <= x1 < width and 0 <= y0 <= y1 < height):
            raise SceneError(f"field '{w}x0..y1' ({x0},{y0})-({x1},{y1}) is outside the {width}x{height} grid")
        tex = _need(r, "floor_texture", str, w)
        if tex not in ("checker", "gradient", "flat"):
            raise SceneError(f"field '{w}floor_texture' must be checker, gradient or flat, got {tex!r}")
        rooms.append(Room(rt, x0, y0, x1, y1, _rgb(r.get("floor_rgb1"), w + "floor_rgb1"),
                          _rgb(r.get("floor_rgb2"), w + "floor_rgb2"), tex, _rgb(r.get("wall_rgb"), w + "wall_rgb")))
    if not rooms:
        raise SceneError("field 'rooms' must list at least one room")
    furn = []
    owned = np.zeros_like(cells, dtype=bool)
    for i, f in enumerate(_need(d, "furniture", list, "")):
        w = f"furniture[{i}]."
        kind = _need(f, "kind", str, w)
        if kind not in FURNITURE_KINDS:
            raise SceneError(f"field '{w}kind': unknown furniture kind {kind!r}; valid kinds: {', '.join(FURNITURE_KINDS)}")
        x, y, fw, fh, facing, room = (_need(f, k, int, w) for k in ("x", "y", "w", "h", "facing", "room"))
        if facing not in (0, 1, 2, 3):
            raise SceneError(f"field '{w}facing' must be 0..3 (N, E, S, W), got {facing}")
        if not 0 <= room < len(rooms):
            raise SceneError(f"field '{w}room' = {room} is not a room index (0..{len(rooms) - 1})")
        a, b = FURNITURE_KINDS[kind].size
        if sorted((fw, fh)) != sorted((a, b)) or (fw, fh) != ((a, b) if facing in (0, 2) else (b, a)):
            raise SceneError(f"field '{w}w,h' = {fw}x{fh} does not match a {kind} ({a}x{b}) facing {facing}")
        if not (0 <= x and 0 <= y and x + fw <= width and y + fh <= height):
            raise SceneError(f"field '{w}x,y' puts the {kind} outside the grid")
        block = cells[y:y + fh, x:x + fw]
        if (block != FURNITURE).any() or owned[y:y + fh, x:x + fw].any():
            raise SceneError(f"field '{w}x,y': the {kind}'s footprint cells must be '=' in 'grid' and not shared")
        owned[y:y + fh, x:x + fw] = True
        furn.append(Furniture(kind, x, y, fw, fh, facing, _rgb(f.get("rgb"), w + "rgb"), room))
    stray = np.argwhere((cells == FURNITURE) & ~owned)
    if len(stray):
        yy, xx = stray[0]
        raise SceneError(f"field 'grid': cell ({xx}, {yy}) is furniture '=' but no entry of 'furniture' covers it")
    objs = []
    used = set()
    for i, o in enumerate(_need(d, "objects", list, "")):
        w = f"objects[{i}]."
        cat = _need(o, "category", str, w)
        colour = _need(o, "colour", str, w)
        size = _need(o, "size", str, w)
        for fld, val, table in (("category", cat, lib.CATEGORIES), ("colour", colour, lib.COLOURS),
                                ("size", size, lib.SIZES)):
            if val not in table:
                raise SceneError(f"field '{w}{fld}': unknown {fld} {val!r}; valid: {', '.join(table)}")
        cell = _need(o, "cell", list, w)
        pos = _need(o, "pos", list, w)
        if len(cell) != 2 or not all(isinstance(c, int) for c in cell):
            raise SceneError(f"field '{w}cell' must be [x, y] integers, got {cell!r}")
        if len(pos) != 3 or not all(isinstance(c, (int, float)) for c in pos):
            raise SceneError(f"field '{w}pos' must be [x, y, z] metres, got {pos!r}")
        cx, cy = cell
        if not gm.in_bounds(cx, cy) or cells[cy, cx] == WALL:
            raise SceneError(f"field '{w}cell' {cell} is outside the grid or a wall")
        if gm.world_to_cell(pos[0], pos[1]) != (cx, cy):
            raise SceneError(f"field '{w}pos' {pos} is not inside its cell {cell}")
        if (cx, cy) in used:
            raise SceneError(f"field '{w}cell' {cell} already holds another object (one object per cell)")
        used.add((cx, cy))
        support = o.get("support")
        if support == "floor":
            if cells[cy, cx] != FREE:
                raise SceneError(f"field '{w}support' is 'floor' but cell {cell} is not free")
        elif isinstance(support, int) and not isinstance(support, bool) and 0 <= support < len(furn):
            if (cx, cy) not in furn[support].cells():
                raise SceneError(f"field '{w}support': cell {cell} is not on furniture[{support}]")
        else:
            raise SceneError(f"field '{w}support' must be 'floor' or a furniture index, got {support!r}")
        yaw = _need(o, "yaw", float, w)
        room = _need(o, "room", int, w)
        objs.append(ObjectInstance(cat, colour, size, [cx, cy], [float(p) for p in pos], yaw, support, room))
    ld = d.get("light_dir")
    if not (isinstance(ld, list) and len(ld) == 3 and all(isinstance(c, (int, float)) for c in ld)):
        raise SceneError(f"field 'light_dir' must be three numbers, got {ld!r}")
    return Scene(
        seed=_need(d, "seed", int, ""), width=width, height=height, grid=list(rows), rooms=rooms, furniture=furn,
        objects=objs, light_dir=[float(c) for c in ld], light_diffuse=_need(d, "light_diffuse", float, ""),
        ambient=_need(d, "ambient", float, ""), resolution=res,
        wall_height=float(d.get("wall_height", WALL_HEIGHT)), name=str(d.get("name", "")),
    )


# ---------------------------------------------------------------- generation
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

    def place(self, room: int, cat_name: str, colour: str, size: str) -> ObjectInstance | None:
        cat = lib.category(cat_name)
        sups = self.supports_in_room(room, cat)
        self.rng.shuffle(sups)
        # furniture first: objects on furniture are what the paper's scenes mostly hold
        sups.sort(key=lambda s: (s == "floor" and self.rng.random() < 0.7))
        r = lib.footprint_radius(cat_name, size)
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
                                         round(self.rng.uniform(0, 360), 2), sup, room)
                    self.used.add((gx, gy))
                    self.placed.append(obj)
                    return obj
        return None


def _disc_inside_rect(px: float, py: float, r: float, f: Furniture, res: float) -> bool:
    return (f.x * res + r <= px <= (f.x + f.w) * res - r) and (f.y * res + r <= py <= (f.y + f.h) * res - r)


def generate_scene(seed: int, width: int = 16, height: int = 16, room_type: str | None = None,
                   objects_per_room: int | None = None, name: str = "") -> Scene:
    """Generate a scene from ``seed``.

    ``room_type``: one of :data:`ROOM_TYPES` for every room (None: drawn by seed).
    ``objects_per_room``: instances per room (None: 7–10 in a 16×16 room,
    scaled by area). Distractors share the category or the colour of other
    instances so that referring expressions need colour, size or relations.
    """
    if room_type is not None:
        check_room_type(room_type)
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
            r = rng.random()
            prev = [o for o in placer.placed if o.room == ri]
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
    return Scene(seed=seed, width=width, height=height, grid=gm.to_text().splitlines(), rooms=rooms,
                 furniture=furniture, objects=placer.placed, light_dir=light,
                 light_diffuse=round(rng.uniform(0.45, 0.75), 3), ambient=round(rng.uniform(0.25, 0.4), 3),
                 resolution=res, name=name or f"household-{seed}")


# ---------------------------------------------------------------- pictures
def topdown_image(scene: Scene, px_per_cell: int = 16, objects: bool = True,
                  highlight: Sequence[int] = ()) -> np.ndarray:
    """A top-down RGB map (uint8, north up) for plots: walls dark, furniture in its colour, objects as dots.

    ``highlight``: object indices drawn with a ring (e.g. the target).
    Row 0 of the image is the northern edge (y = height − 1).
    """
    k = px_per_cell
    H, W = scene.height, scene.width
    img = np.zeros((H * k, W * k, 3), dtype=np.float32)
    cells = scene.gridmap.cells
    for r in scene.rooms:
        img[(H - 1 - r.y1) * k:(H - r.y0) * k, r.x0 * k:(r.x1 + 1) * k] = np.array(r.floor_rgb1) * 0.9 + 0.1
    walls = np.repeat(np.repeat(cells[::-1] == WALL, k, 0), k, 1)
    img[walls] = (0.2, 0.2, 0.22)
    for f in scene.furniture:
        ys, ye = (H - (f.y + f.h)) * k, (H - f.y) * k
        xs, xe = f.x * k, (f.x + f.w) * k
        img[ys:ye, xs:xe] = np.array(f.rgb) * 0.8
        img[ys + 1:ye - 1, xs + 1:xe - 1] = np.array(f.rgb)
    if objects:
        yy, xx = np.mgrid[0:H * k, 0:W * k]
        for i, o in enumerate(scene.objects):
            u = o.pos[0] / scene.resolution * k
            v = (H - o.pos[1] / scene.resolution) * k
            rad = max(2.5, o.radius / scene.resolution * k * 0.8)
            d2 = (xx - u) ** 2 + (yy - v) ** 2
            if i in highlight:
                img[(d2 <= (rad + 4) ** 2) & (d2 >= (rad + 2) ** 2)] = (1.0, 0.0, 1.0)
            img[d2 <= (rad + 1) ** 2] = (0, 0, 0)
            img[d2 <= rad ** 2] = lib.COLOURS[o.colour]
    return (np.clip(img, 0, 1) * 255).astype(np.uint8)
