"""Which family makes each category, the sizes it is made at, and the looks its textures are drawn from.

:data:`FAMILIES` covers the 20 built-in categories and the catalogue's new categories that no split holds
out. A category whose catalogued assets are held out whole (``heldout_category``: carton, plate and rack
in the shipped catalogue) is never generated (:func:`generatable`): the open-vocabulary test stays unseen.

Sizes: the longest side of an object's bounding box is drawn uniformly from :func:`size_range`, the
catalogue's keep-native band (:data:`.assets.KEEP_NATIVE`, ×0.75–1.33) about the category's real size:
:data:`.assets.SIZE_TARGETS` where it has one, else the longest side of the built-in primitive object.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from .. import assets as cat_lib
from .. import objects as lib
from . import assemblies, boxes, rounded, vessels
from .mesh import Shape
from .surfaces import rotations

#: category → the family function (the object's Generator → its :class:`.mesh.Shape`)
FAMILIES: dict[str, Callable[[np.random.Generator], Shape]] = {
    "mug": vessels.mug, "cup": vessels.cup, "bowl": vessels.bowl, "apple": rounded.apple, "banana": rounded.banana,
    "bottle": vessels.bottle, "book": boxes.book, "laptop": boxes.laptop, "vase": vessels.vase,
    "plant": assemblies.plant, "pillow": rounded.pillow, "towel": rounded.towel, "soap": rounded.soap,
    "remote": boxes.remote, "teddy_bear": rounded.teddy_bear, "lamp": assemblies.lamp, "ball": rounded.ball,
    "shoe": rounded.shoe, "clock": assemblies.clock, "box": boxes.box_,
    "can": vessels.can, "jar": vessels.jar, "pot": vessels.pot, "pan": vessels.pan, "basket": assemblies.basket,
    "tray": boxes.tray, "caddy": boxes.caddy,
}

#: texture kinds (:data:`.textures.KINDS`) → weight, by the look of a category
_PRINTED = {"label": 0.3, "text": 0.15, "pack": 0.3, "flat": 0.1, "stripes": 0.05, "checks": 0.05, "dots": 0.05}
_FRUIT = {"flat": 0.4, "noise": 0.6}
_FABRIC = {"flat": 0.25, "stripes": 0.2, "checks": 0.15, "dots": 0.1, "noise": 0.25, "text": 0.05}
_HARD = {"flat": 0.3, "stripes": 0.15, "checks": 0.1, "dots": 0.1, "noise": 0.15, "label": 0.1, "text": 0.05,
         "pack": 0.05}
LOOKS: dict[str, dict[str, float]] = {
    **{c: _HARD for c in FAMILIES},
    **{c: _PRINTED for c in ("box", "book", "can", "jar", "bottle")},
    **{c: _FRUIT for c in ("apple", "banana")},
    **{c: _FABRIC for c in ("pillow", "towel", "teddy_bear", "shoe")},
}
_WARES = ("brown", "white", "black", "grey", "red", "blue", "green", "yellow")
#: colour words a new category's main texture starts from (a built-in's are its :data:`.objects.CATEGORIES` colours)
PALETTES: dict[str, tuple[str, ...]] = {
    "can": tuple(lib.COLOURS), "jar": tuple(lib.COLOURS), "pot": ("black", "grey", "red", "blue", "white", "orange"),
    "pan": ("black", "grey", "red", "blue", "orange"), "basket": _WARES, "tray": _WARES, "caddy": _WARES,
}


class GeneratorError(ValueError):
    """A category or value the generator cannot make (names the valid ones)."""


def palette(category: str) -> tuple[str, ...]:
    return PALETTES.get(category) or lib.CATEGORIES[category].colours


def primitive_extent(category: str) -> float:
    """The longest side of the bounding box of the built-in primitive object (scale 1; rotated parts by
    the box of their rotated corners)."""
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for p in lib.CATEGORIES[category].parts:
        s = p.size
        if p.type == "sphere":
            half = (s[0],) * 3
        elif p.type in ("cylinder", "capsule"):
            half = (s[0], s[0], s[1] + (s[0] if p.type == "capsule" else 0.0))
        else:
            half = s
        R = rotations(("x", p.euler[0]), ("y", p.euler[1]), ("z", p.euler[2]))
        corners = np.array([[a, b, c] for a in (-1, 1) for b in (-1, 1) for c in (-1, 1)]) * np.asarray(half)
        w = corners @ R.T + np.asarray(p.pos)
        lo, hi = np.minimum(lo, w.min(0)), np.maximum(hi, w.max(0))
    return float((hi - lo).max())


def target_size(category: str) -> float:
    """The category's real size (m): the longest extent the catalogue normalises its assets to."""
    if category in cat_lib.SIZE_TARGETS:
        return cat_lib.SIZE_TARGETS[category]
    if category in lib.CATEGORIES:
        return round(primitive_extent(category), 3)
    return cat_lib.DEFAULT_SIZE


def size_range(category: str) -> tuple[float, float]:
    """(shortest, longest) longest extent an object of ``category`` is made at (m)."""
    t = target_size(category)
    return t * cat_lib.KEEP_NATIVE[0], t * cat_lib.KEEP_NATIVE[1]


def heldout_categories() -> set[str]:
    """Categories any catalogued asset holds out whole (``heldout_category``)."""
    return {e["category"] for e in cat_lib.assets().values() if e["split"] == "heldout_category"}


def generatable() -> list[str]:
    """The categories the generator makes, in :func:`.assets.all_categories`' order, held-out ones left out."""
    held = heldout_categories()
    return [c for c in cat_lib.all_categories() if c in FAMILIES and c not in held]


def check_categories(names: list[str]) -> list[str]:
    """``names`` if every one can be generated; else a :class:`GeneratorError` naming the valid ones."""
    ok = generatable()
    held = heldout_categories()
    for c in names:
        if c in held:
            raise GeneratorError(f"category {c!r} is held out (heldout_category): generating it would put it in "
                                 f"training; valid: {', '.join(ok)}")
        if c not in ok:
            raise GeneratorError(f"unknown category {c!r}; valid: {', '.join(ok)}")
    return names


def category_index(category: str) -> int:
    """A category's fixed index (its place in :func:`.assets.all_categories`), a key of its objects' RNG."""
    return cat_lib.all_categories().index(category)
