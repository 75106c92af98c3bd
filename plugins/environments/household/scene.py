"""Household scenes: rooms, walls, furniture and objects — the description, its format and its checks.

Scenes are generated from a seed by :func:`.generate.generate_scene`; the top-down
picture is :func:`.topdown.topdown_image`. A :class:`Scene` is a plain description (JSON-serialisable, see
:meth:`Scene.to_json`); the MJCF model, the occupancy grid and the pictures are
all derived from it deterministically, so the same file renders the same
pixels. Geometry conventions are lcom's (:mod:`lcom.model.grid`): x east, y north,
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
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from lcom.api import FREE, FURNITURE, WALL, GridMap

from . import assets as cat_lib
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
    floor_image: str = ""  # a pack texture (world=assets, :mod:`.world`), "" for the procedural floor
    wall_image: str = ""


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
    image: str = ""  # a pack texture on its surfaces (world=assets), "" for flat colour
    mesh: str = ""  # a catalogued furniture mesh drawn instead of the primitives (world=assets), or ""

    def cells(self) -> list[tuple[int, int]]:
        return [(cx, cy) for cy in range(self.y, self.y + self.h) for cx in range(self.x, self.x + self.w)]

    @property
    def top(self) -> float:
        return FURNITURE_KINDS[self.kind].height


@dataclass
class ObjectInstance:
    """An object: its attributes, the cell it is in, its world position (base centre) and yaw (degrees).

    ``asset``: the id of a catalogued mesh object (:mod:`.assets`), or "" for the
    category's primitive model. ``texture``: a primitive's pack image, tinted by
    its colour (:func:`.world.randomise_textures`), or "" for flat colour.
    """

    category: str
    colour: str
    size: str
    cell: list[int]
    pos: list[float]
    yaw: float
    support: Any  # "floor" or a furniture index
    room: int
    asset: str = ""
    texture: str = ""

    @property
    def radius(self) -> float:
        if self.asset:
            return cat_lib.asset(self.asset)["radius"] * lib.check_size(self.size)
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
    light_tint: list[float] = field(default_factory=lambda: [1.0, 1.0, 1.0])  # the lights' RGB factors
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
        # fields at their defaults are left out: a procedural scene's file is what it always was
        for o in d["objects"]:
            for k in ("asset", "texture"):
                if not o.get(k):
                    o.pop(k, None)
        for r in d["rooms"]:
            for k in ("floor_image", "wall_image"):
                if not r.get(k):
                    r.pop(k, None)
        for f in d["furniture"]:
            for k in ("image", "mesh"):
                if not f.get(k):
                    f.pop(k, None)
        if d.get("light_tint") == [1.0, 1.0, 1.0]:
            d.pop("light_tint")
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


def _image(d: dict, key: str, where: str) -> str:
    from .world import check_image

    v = d.get(key, "")
    if not isinstance(v, str):
        raise SceneError(f"field '{where}{key}' must be a pack texture path (a string), got {v!r}")
    try:
        return check_image(v, where + key)
    except ValueError as e:
        raise SceneError(str(e)) from None


def _tint(v) -> list[float]:
    if not (isinstance(v, list) and len(v) == 3 and all(isinstance(c, (int, float)) and 0 < c <= 2 for c in v)):
        raise SceneError(f"field 'light_tint' must be three numbers in (0, 2], got {v!r}")
    return [float(c) for c in v]


def _grid(d: dict) -> tuple[int, int, float, list, GridMap]:
    """The scene's format and size fields and its grid: (width, height, resolution, grid rows, the GridMap)."""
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
    return width, height, res, rows, gm


def _rooms(d: dict, width: int, height: int) -> list[Room]:
    """The ``rooms`` list: each a known type, a rectangle inside the grid, its floor and wall looks; at least one."""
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
        imgs = [_image(r, k, w) for k in ("floor_image", "wall_image")]
        rooms.append(Room(rt, x0, y0, x1, y1, _rgb(r.get("floor_rgb1"), w + "floor_rgb1"),
                          _rgb(r.get("floor_rgb2"), w + "floor_rgb2"), tex, _rgb(r.get("wall_rgb"), w + "wall_rgb"),
                          *imgs))
    if not rooms:
        raise SceneError("field 'rooms' must list at least one room")
    return rooms


def _furniture(d: dict, cells: np.ndarray, width: int, height: int, n_rooms: int) -> list[Furniture]:
    """The ``furniture``: known kinds of their size and facing, in a room, on '=' cells of their own; no stray '='."""
    furn, owned = [], np.zeros_like(cells, dtype=bool)
    for i, f in enumerate(_need(d, "furniture", list, "")):
        w = f"furniture[{i}]."
        kind = _need(f, "kind", str, w)
        if kind not in FURNITURE_KINDS:
            raise SceneError(f"field '{w}kind': unknown furniture kind {kind!r}; valid kinds: {', '.join(FURNITURE_KINDS)}")
        x, y, fw, fh, facing, room = (_need(f, k, int, w) for k in ("x", "y", "w", "h", "facing", "room"))
        if facing not in (0, 1, 2, 3):
            raise SceneError(f"field '{w}facing' must be 0..3 (N, E, S, W), got {facing}")
        if not 0 <= room < n_rooms:
            raise SceneError(f"field '{w}room' = {room} is not a room index (0..{n_rooms - 1})")
        a, b = FURNITURE_KINDS[kind].size
        if sorted((fw, fh)) != sorted((a, b)) or (fw, fh) != ((a, b) if facing in (0, 2) else (b, a)):
            raise SceneError(f"field '{w}w,h' = {fw}x{fh} does not match a {kind} ({a}x{b}) facing {facing}")
        if not (0 <= x and 0 <= y and x + fw <= width and y + fh <= height):
            raise SceneError(f"field '{w}x,y' puts the {kind} outside the grid")
        block = cells[y:y + fh, x:x + fw]
        if (block != FURNITURE).any() or owned[y:y + fh, x:x + fw].any():
            raise SceneError(f"field '{w}x,y': the {kind}'s footprint cells must be '=' in 'grid' and not shared")
        owned[y:y + fh, x:x + fw] = True
        mesh = f.get("mesh", "") or ""
        if mesh:
            known = cat_lib.furniture_meshes()
            if mesh not in known or kind not in known[mesh]["kinds"]:
                fit = [k for k, e in known.items() if kind in e["kinds"]]
                raise SceneError(f"field '{w}mesh': {mesh!r} is not a furniture mesh for a {kind}; "
                                 f"valid: {', '.join(fit) or 'none'}")
        furn.append(Furniture(kind, x, y, fw, fh, facing, _rgb(f.get("rgb"), w + "rgb"), room, _image(f, "image", w),
                              mesh))
    stray = np.argwhere((cells == FURNITURE) & ~owned)
    if len(stray):
        yy, xx = stray[0]
        raise SceneError(f"field 'grid': cell ({xx}, {yy}) is furniture '=' but no entry of 'furniture' covers it")
    return furn


def _object_kind(o: dict, w: str) -> tuple[str, str, str, str]:
    """An object's (category, colour, size, asset): words of the library, or a catalogued asset's category."""
    cat, colour, size = (_need(o, k, str, w) for k in ("category", "colour", "size"))
    asset_id = o.get("asset", "") or ""
    if not isinstance(asset_id, str):
        raise SceneError(f"field '{w}asset' must be a catalogued asset id (a string), got {asset_id!r}")
    if asset_id:
        try:
            entry = cat_lib.asset(asset_id)
        except cat_lib.CatalogueError as e:
            raise SceneError(f"field '{w}asset': {e}") from None
        if cat != entry["category"]:
            raise SceneError(f"field '{w}category' is {cat!r} but asset {asset_id!r} is a {entry['category']}")
    for fld, val, table in (("category", cat, lib.CATEGORIES), ("colour", colour, lib.COLOURS),
                            ("size", size, lib.SIZES)):
        if val not in table and not (fld == "category" and asset_id):
            hint = " (or name a catalogued mesh object with 'asset')" if fld == "category" else ""
            raise SceneError(f"field '{w}{fld}': unknown {fld} {val!r}; valid: {', '.join(table)}{hint}")
    return cat, colour, size, asset_id


def _object_place(o: dict, w: str, gm: GridMap, cells: np.ndarray, furn: list[Furniture], used: set):
    """An object's (cell, pos, support): a free or furniture cell of its own (added to ``used``), on its support."""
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
    return (cx, cy), pos, support


def _object_texture(o: dict, w: str, asset_id: str) -> str:
    """An object's ``texture``: a pack image for a primitive object (a catalogued asset wears its own), or ''."""
    texture = o.get("texture", "") or ""
    if texture:
        if not isinstance(texture, str):
            raise SceneError(f"field '{w}texture' must be a pack image path (a string), got {texture!r}")
        if asset_id:
            raise SceneError(f"field '{w}texture': a catalogued asset wears its own textures; "
                             "texture is for primitive objects")
        from .world import check_object_texture

        try:
            check_object_texture(texture, w + "texture")
        except (ValueError, cat_lib.CatalogueError) as e:
            raise SceneError(str(e)) from None
    return texture


def _objects(d: dict, gm: GridMap, cells: np.ndarray, furn: list[Furniture]) -> list[ObjectInstance]:
    """The ``objects`` list, each checked field by field in the order the error of the first bad one names."""
    objs, used = [], set()
    for i, o in enumerate(_need(d, "objects", list, "")):
        w = f"objects[{i}]."
        cat, colour, size, asset_id = _object_kind(o, w)
        (cx, cy), pos, support = _object_place(o, w, gm, cells, furn, used)
        yaw, room = _need(o, "yaw", float, w), _need(o, "room", int, w)
        texture = _object_texture(o, w, asset_id)
        objs.append(ObjectInstance(cat, colour, size, [cx, cy], [float(p) for p in pos], yaw, support, room,
                                   asset_id, texture))
    return objs


def validate_scene_dict(d: Any) -> Scene:
    """Check a scene description field by field; raise :class:`SceneError` naming the first bad field (the
    grid, the rooms, the furniture and the objects are checked in that order, each by a function of its own)."""
    if not isinstance(d, dict):
        raise SceneError(f"a scene must be a JSON object, got {type(d).__name__}")
    width, height, res, rows, gm = _grid(d)
    cells = gm.cells
    rooms = _rooms(d, width, height)
    furn = _furniture(d, cells, width, height, len(rooms))
    objs = _objects(d, gm, cells, furn)
    ld = d.get("light_dir")
    if not (isinstance(ld, list) and len(ld) == 3 and all(isinstance(c, (int, float)) for c in ld)):
        raise SceneError(f"field 'light_dir' must be three numbers, got {ld!r}")
    return Scene(
        seed=_need(d, "seed", int, ""), width=width, height=height, grid=list(rows), rooms=rooms, furniture=furn,
        objects=objs, light_dir=[float(c) for c in ld], light_diffuse=_need(d, "light_diffuse", float, ""),
        ambient=_need(d, "ambient", float, ""), resolution=res,
        light_tint=_tint(d.get("light_tint", [1.0, 1.0, 1.0])),
        wall_height=float(d.get("wall_height", WALL_HEIGHT)), name=str(d.get("name", "")),
    )
