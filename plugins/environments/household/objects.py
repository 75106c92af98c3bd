"""The object library: household categories built from MuJoCo primitives.

Every category is a small list of primitive geoms (box, cylinder, capsule,
ellipsoid, sphere) in the object's own frame: origin at the centre of its
footprint on the supporting surface, z up, so an object placed at ``(x, y, z)``
with yaw ``ψ`` rests on the surface at height ``z``. One geom part of each
category carries the instance's *colour* (the word a referring expression
uses); the other parts keep fixed colours (a plant's leaves are green whatever
its pot colour, a mug's colour is its body's).

Sizes are scale factors on the canonical dimensions: ``small`` 0.8,
``medium`` 1.0 (no size word in expressions), ``large`` 1.25. The smallest
category (soap, ~0.09 m) spans about 3–4 px at 4 m in a 320 px wide, 90° image
(f = 160 px), the range of the fan region V.

Public names used by the language generator and the detectors:
:data:`CATEGORIES`, :data:`COLOURS`, :data:`SIZES`, :func:`category`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

# Colour words → RGB in [0, 1]. Kept perceptually distinct under the simulator's
# lighting so that a colour word is answerable from pixels.
COLOURS: dict[str, tuple[float, float, float]] = {
    "red": (0.80, 0.10, 0.10),
    "green": (0.15, 0.65, 0.20),
    "blue": (0.12, 0.25, 0.85),
    "yellow": (0.95, 0.85, 0.10),
    "orange": (0.95, 0.50, 0.08),
    "purple": (0.50, 0.15, 0.65),
    "pink": (0.95, 0.50, 0.70),
    "white": (0.93, 0.93, 0.93),
    "black": (0.06, 0.06, 0.06),
    "brown": (0.45, 0.28, 0.12),
    "grey": (0.50, 0.50, 0.52),
}

#: size word → scale factor. "medium" is never spoken.
SIZES: dict[str, float] = {"small": 0.8, "medium": 1.0, "large": 1.25}


class UnknownCategoryError(ValueError):
    """A category, colour or size that the object library does not have."""


@dataclass(frozen=True)
class Part:
    """One primitive geom of an object, in the object's frame (metres, before scaling).

    ``size`` follows MJCF: box half-extents (3), sphere radius (1), cylinder and
    capsule (radius, half-length), ellipsoid radii (3). ``colour`` is ``None``
    for the part that takes the instance colour, else a fixed RGB.
    """

    type: str
    size: tuple[float, ...]
    pos: tuple[float, float, float]
    colour: tuple[float, float, float] | None = None
    euler: tuple[float, float, float] = (0.0, 0.0, 0.0)  # degrees, MJCF xyz convention


@dataclass(frozen=True)
class Category:
    """A household object category.

    ``supports``: which surfaces it may rest on (``floor`` or furniture kinds).
    ``colours``: the colour words it comes in. ``radius``: the radius of a
    vertical cylinder about the origin that holds every part at scale 1
    (derived from the parts; used to keep objects clear of walls and each other).
    """

    name: str
    parts: tuple[Part, ...]
    colours: tuple[str, ...]
    supports: tuple[str, ...]
    radius: float
    height: float
    rooms: tuple[str, ...] = ("kitchen", "living_room", "bedroom", "bathroom")
    words: tuple[str, ...] = field(default=())

    @property
    def noun(self) -> str:
        return self.name.replace("_", " ")


_TABLE_TOPS = ("table", "counter", "desk", "coffee_table", "nightstand", "shelf", "tv_stand", "sink")
_SOFT = ("bed", "sofa")
_BROWN = COLOURS["brown"]
_LEAF = (0.12, 0.45, 0.12)
_DARK = (0.12, 0.12, 0.12)
_METAL = (0.75, 0.75, 0.78)
ALL_ROOMS = ("kitchen", "living_room", "bedroom", "bathroom")


def _cyl(r: float, h: float, z0: float = 0.0, colour=None, x=0.0, y=0.0) -> Part:
    return Part("cylinder", (r, h / 2), (x, y, z0 + h / 2), colour)


def _box(sx: float, sy: float, sz: float, z0: float = 0.0, colour=None, x=0.0, y=0.0, euler=(0, 0, 0)) -> Part:
    return Part("box", (sx / 2, sy / 2, sz / 2), (x, y, z0 + sz / 2), colour, euler)


_VIVID = ("red", "green", "blue", "yellow", "orange", "purple", "pink", "white", "black")

_LIST: list[Category] = [
    Category("mug", (_cyl(0.05, 0.11), Part("capsule", (0.012, 0.03), (0.062, 0, 0.055), None)),
             _VIVID, _TABLE_TOPS, 0.07, 0.11, ("kitchen", "living_room", "bedroom")),
    Category("cup", (_cyl(0.04, 0.13), _cyl(0.045, 0.01, 0.13)),
             _VIVID, _TABLE_TOPS, 0.045, 0.14, ("kitchen", "living_room", "bedroom", "bathroom")),
    Category("bowl", (Part("ellipsoid", (0.09, 0.09, 0.045), (0, 0, 0.055)), _cyl(0.045, 0.015)),
             _VIVID, _TABLE_TOPS, 0.09, 0.10, ("kitchen", "living_room")),
    Category("apple", (Part("sphere", (0.05,), (0, 0, 0.05)), _cyl(0.006, 0.03, 0.095, _BROWN)),
             ("red", "green", "yellow"), _TABLE_TOPS, 0.05, 0.12, ("kitchen", "living_room")),
    Category("banana", (Part("capsule", (0.022, 0.07), (0, 0, 0.022), None, (0, 90, 15)),
                        Part("capsule", (0.02, 0.04), (0.085, 0.035, 0.03), None, (0, 70, 50))),
             ("yellow", "green", "brown"), _TABLE_TOPS, 0.11, 0.05, ("kitchen", "living_room")),
    Category("bottle", (_cyl(0.045, 0.18), _cyl(0.016, 0.07, 0.18), _cyl(0.019, 0.02, 0.25, _DARK)),
             ("green", "blue", "white", "brown", "red", "orange"), _TABLE_TOPS, 0.04, 0.27),
    Category("book", (_box(0.15, 0.21, 0.045), _box(0.14, 0.195, 0.04, 0.003, (0.95, 0.93, 0.85), 0.008)),
             _VIVID, _TABLE_TOPS + _SOFT + ("floor",), 0.13, 0.045, ("living_room", "bedroom")),
    Category("laptop", (_box(0.30, 0.21, 0.02, 0.0), _box(0.30, 0.012, 0.20, 0.0, _DARK, 0, 0.1, (-15, 0, 0)),
                        _box(0.26, 0.12, 0.003, 0.02, _DARK, 0, -0.02)),
             ("grey", "black", "white", "blue", "pink"), ("table", "desk", "coffee_table", "bed", "sofa"),
             0.17, 0.22, ("living_room", "bedroom")),
    Category("vase", (Part("ellipsoid", (0.07, 0.07, 0.09), (0, 0, 0.09)), _cyl(0.035, 0.09, 0.15)),
             _VIVID, _TABLE_TOPS, 0.07, 0.24, ("living_room", "bedroom", "kitchen")),
    Category("plant", (_cyl(0.08, 0.14), Part("ellipsoid", (0.12, 0.12, 0.14), (0, 0, 0.26), _LEAF),
                       Part("ellipsoid", (0.08, 0.08, 0.1), (0.05, 0.03, 0.38), (0.2, 0.55, 0.18))),
             ("red", "blue", "white", "brown", "yellow", "black", "orange"), ("floor",) + _TABLE_TOPS,
             0.12, 0.48),
    Category("pillow", (Part("ellipsoid", (0.17, 0.115, 0.06), (0, 0, 0.06)),),
             _VIVID + ("grey",), _SOFT + ("floor",), 0.22, 0.13, ("living_room", "bedroom")),
    Category("towel", (_box(0.32, 0.22, 0.05), _box(0.32, 0.02, 0.04, 0.005, None, 0, -0.115)),
             _VIVID + ("grey",), ("counter", "sink", "shelf", "bathtub", "bed", "floor"), 0.17, 0.05,
             ("bathroom", "kitchen", "bedroom")),
    Category("soap", (Part("ellipsoid", (0.05, 0.032, 0.022), (0, 0, 0.022)),),
             ("white", "pink", "green", "yellow", "blue", "purple"), ("sink", "counter", "bathtub", "shelf"),
             0.05, 0.044, ("bathroom", "kitchen")),
    Category("remote", (_box(0.20, 0.055, 0.025), _box(0.03, 0.03, 0.006, 0.025, (0.8, 0.1, 0.1), 0.06)),
             ("black", "grey", "white", "blue"), ("coffee_table", "sofa", "tv_stand", "table", "bed", "nightstand"),
             0.1, 0.03, ("living_room", "bedroom")),
    Category("teddy_bear", (Part("ellipsoid", (0.09, 0.08, 0.1), (0, 0, 0.1)), Part("sphere", (0.07,), (0, 0, 0.25)),
                            Part("sphere", (0.025,), (0.05, 0, 0.31)), Part("sphere", (0.025,), (-0.05, 0, 0.31))),
             ("brown", "white", "pink", "blue", "yellow"), _SOFT + ("floor", "shelf", "nightstand"), 0.1, 0.33,
             ("bedroom", "living_room")),
    Category("lamp", (_cyl(0.08, 0.03, 0, _DARK), _cyl(0.012, 0.3, 0.03, _METAL),
                      Part("cylinder", (0.11, 0.09), (0, 0, 0.40), None)),
             ("white", "yellow", "red", "blue", "green", "black"), ("nightstand", "desk", "table", "tv_stand", "floor"),
             0.11, 0.49, ("bedroom", "living_room")),
    Category("ball", (Part("sphere", (0.11,), (0, 0, 0.11)),),
             _VIVID, ("floor", "bed", "sofa"), 0.11, 0.22, ("living_room", "bedroom")),
    Category("shoe", (Part("ellipsoid", (0.14, 0.05, 0.045), (0, 0, 0.045)), _box(0.08, 0.09, 0.09, 0, None, -0.08)),
             ("black", "white", "brown", "red", "blue"), ("floor",), 0.15, 0.09, ("bedroom", "living_room")),
    Category("clock", (Part("cylinder", (0.11, 0.025), (0, 0, 0.11), None, (90, 0, 0)),
                       Part("cylinder", (0.09, 0.026), (0, -0.002, 0.11), (0.96, 0.96, 0.94), (90, 0, 0)),
                       _box(0.008, 0.06, 0.008, 0.14, _DARK, 0, -0.03)),
             ("black", "white", "red", "blue", "brown"), ("shelf", "table", "desk", "nightstand", "tv_stand", "counter"),
             0.11, 0.22, ("kitchen", "living_room", "bedroom")),
    Category("box", (_box(0.18, 0.18, 0.17),),
             ("brown", "white", "red", "blue", "green"), ("floor",) + _TABLE_TOPS, 0.16, 0.2),
]

def _footprint(parts: tuple[Part, ...]) -> float:
    """Radius of a vertical cylinder around the origin that contains every part (scale 1)."""
    r = 0.0
    for p in parts:
        off = (p.pos[0] ** 2 + p.pos[1] ** 2) ** 0.5
        tilted = any(abs(e) > 1e-9 for e in p.euler[:2])
        if p.type == "box":
            ext = (p.size[0] ** 2 + p.size[1] ** 2 + (p.size[2] ** 2 if tilted else 0.0)) ** 0.5
        elif p.type == "sphere":
            ext = p.size[0]
        elif p.type == "ellipsoid":
            ext = max(p.size) if tilted else max(p.size[:2])
        else:  # cylinder, capsule: (radius, half-length)
            ext = (p.size[0] + p.size[1]) if tilted else p.size[0]
            if p.type == "capsule" and tilted:
                ext = p.size[0] + p.size[1]
        r = max(r, off + ext)
    return r


def _top(parts: tuple[Part, ...]) -> float:
    """Height of the highest point of any part (scale 1; conservative for tilted parts)."""
    h = 0.0
    for p in parts:
        tilted = any(abs(e) > 1e-9 for e in p.euler[:2])
        if p.type == "box":
            ext = (sum(v * v for v in p.size)) ** 0.5 if tilted else p.size[2]
        elif p.type == "sphere":
            ext = p.size[0]
        elif p.type == "ellipsoid":
            ext = max(p.size) if tilted else p.size[2]
        else:
            ext = p.size[0] + p.size[1] if (tilted or p.type == "capsule") else p.size[1]
        h = max(h, p.pos[2] + ext)
    return h


# radius and height are derived from the parts, so placement can never let a part poke into a wall
_LIST = [replace(c, radius=round(_footprint(c.parts), 4), height=round(_top(c.parts), 4)) for c in _LIST]

#: category name → :class:`Category` (the object library).
CATEGORIES: dict[str, Category] = {c.name: c for c in _LIST}


def category(name: str) -> Category:
    """Look up a category (built-in, or of catalogued mesh objects); an unknown name lists the valid ones."""
    try:
        return CATEGORIES[name]
    except KeyError:
        c = _catalogued_category(name)
        if c is not None:
            return c
        raise UnknownCategoryError(
            f"unknown object category {name!r}; valid categories: {', '.join(sorted(CATEGORIES))}"
        ) from None


#: lookups of categories only mesh objects have (:mod:`.assets` registers one when it is imported)
CATEGORY_LOOKUPS: list = []


def _catalogued_category(name: str) -> Category | None:
    for lookup in CATEGORY_LOOKUPS:
        c = lookup(name)
        if c is not None:
            return c
    return None


def check_colour(name: str) -> tuple[float, float, float]:
    try:
        return COLOURS[name]
    except KeyError:
        raise UnknownCategoryError(f"unknown colour {name!r}; valid colours: {', '.join(COLOURS)}") from None


def check_size(name: str) -> float:
    try:
        return SIZES[name]
    except KeyError:
        raise UnknownCategoryError(f"unknown size {name!r}; valid sizes: {', '.join(SIZES)}") from None


def object_parts(name: str, colour: str, size: str) -> list[tuple[Part, tuple[float, float, float]]]:
    """The scaled parts of an instance, each with its RGB."""
    cat = category(name)
    rgb = check_colour(colour)
    s = check_size(size)
    out = []
    for p in cat.parts:
        sp = Part(p.type, tuple(v * s for v in p.size), tuple(v * s for v in p.pos), p.colour, p.euler)
        out.append((sp, rgb if p.colour is None else p.colour))
    return out


def footprint_radius(name: str, size: str) -> float:
    return category(name).radius * check_size(size)


# Categories that may appear in a room of each type (a target's distractors
# are drawn from the same lists).
def categories_for_room(room_type: str) -> list[str]:
    return [c.name for c in _LIST if room_type in c.rooms]

