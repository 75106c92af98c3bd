"""Referring expressions generated from a scene.

An expression names one object by a set of *attributes*:

* ``category`` (always): "mug", "teddy bear", …
* ``name``: a catalogued mesh object's own name, said instead of the category's
  noun ("the ketchup bottle", "the moka pot"; :func:`asset_name`)
* ``colour``: "red mug"
* ``size``: "small mug" / "large mug" (medium objects have no size word)
* ``support`` (furniture relation): "on the table", "on the floor"
* ``side`` (viewpoint relation, relative to a robot pose — the task's start
  pose): "on your left", "on your right", "in front of you", "behind you"

:func:`refer` picks, at random from a seeded RNG, a smallest (or nearly
smallest) attribute set that no other object in the scene satisfies, so every
expression is unique in its scene (:func:`matches` is the semantics), then
phrases it with one of several :data:`TEMPLATES`.

Vocabulary for detectors: :data:`VOCABULARY` (every word the generator can
emit, sorted), also returned by :func:`all_words`. :func:`tokenize` splits an
expression the same way; :func:`parse` reads an expression back into attributes.
"""

from __future__ import annotations

import itertools
import math
import random
import re
from typing import Any, Sequence

from lcom.api import Direction, Pose

from . import objects as lib
from .scene import FURNITURE_KINDS, ObjectInstance, Scene

ATTRIBUTES = ("name", "colour", "size", "support", "side")
SIDES = ("left", "right", "ahead", "behind")
SIDE_PHRASES = {"left": "on your left", "right": "on your right", "ahead": "in front of you",
                "behind": "behind you"}
SIZE_WORDS = ("small", "large")

#: phrasing templates; ``{np}`` is the noun phrase ("small red mug"), ``{rel}`` the relations
#: ("on the table on your left", may be empty).
TEMPLATES = (
    "the {np}{rel}",
    "find the {np}{rel}",
    "{np}{rel}",
    "look for the {np}{rel}",
    "where is the {np}{rel}",
    "go to the {np}{rel}",
    "can you find the {np}{rel}",
)


def side_of(pose: Pose, obj_xy: Sequence[float], resolution: float = 0.25) -> str:
    """Viewpoint relation of a point seen from ``pose``: left / right / ahead / behind.

    Bearing from the robot's heading: |b| ≤ 45° ahead, 45°–135° left (counter-
    clockwise) or right, beyond that behind.
    """
    cx, cy = (pose.x + 0.5) * resolution, (pose.y + 0.5) * resolution
    yaw = Direction(pose.theta).yaw
    dx, dy = obj_xy[0] - cx, obj_xy[1] - cy
    b = math.degrees(math.atan2(dy, dx) - yaw)
    b = (b + 180.0) % 360.0 - 180.0
    if abs(b) <= 45.0:
        return "ahead"
    if 45.0 < b <= 135.0:
        return "left"
    if -135.0 <= b < -45.0:
        return "right"
    return "behind"


def attributes_of(scene: Scene, obj: ObjectInstance, pose: Pose | None = None) -> dict[str, Any]:
    """All attribute values of an object (``side`` only when a pose is given)."""
    a = {"category": obj.category, "name": asset_name(obj), "colour": obj.colour,
         "size": obj.size if obj.size in SIZE_WORDS else None, "support": scene.support_noun(obj)}
    if pose is not None:
        a["side"] = side_of(pose, obj.pos, scene.resolution)
    return a


def asset_name(obj: ObjectInstance) -> str | None:
    """A catalogued object's own name ("ketchup bottle", "moka pot"): its first name that is not just its
    category's noun; None for primitives and for assets named only by their category."""
    if not obj.asset:
        return None
    from . import assets as catalogue

    noun = lib.category(obj.category).noun
    return next((n for n in catalogue.asset(obj.asset).get("names", []) if n != noun), None)


def _names() -> dict[str, str]:
    """Every catalogued asset name → its category (for :func:`parse`)."""
    from . import assets as catalogue

    out: dict[str, str] = {}
    for e in catalogue.assets().values():
        for n in e.get("names", []):
            out.setdefault(n, e["category"])
    return out


def matches(scene: Scene, obj: ObjectInstance, spec: dict[str, Any], pose: Pose | None = None) -> bool:
    """The semantics of an expression: does ``obj`` satisfy every attribute in ``spec``?

    A ``size`` constraint is met only by an object of exactly that size word;
    ``side`` needs ``pose``.
    """
    a = attributes_of(scene, obj, pose if "side" in spec else None)
    return all(a.get(k) == v for k, v in spec.items())


def phrase(spec: dict[str, Any], template: str = "the {np}{rel}") -> str:
    """Word an attribute set with a template."""
    words = [spec[k] for k in ("size", "colour") if spec.get(k)]
    words.append(spec.get("name") or lib.category(spec["category"]).noun)
    rel = ""
    if spec.get("support"):
        rel += f" on the {spec['support'].replace('_', ' ')}"
    if spec.get("side"):
        rel += " " + SIDE_PHRASES[spec["side"]]
    return template.format(np=" ".join(words), rel=rel)


def unique_specs(scene: Scene, index: int, pose: Pose | None = None, max_attrs: int = 4) -> list[dict]:
    """Every attribute set (category + a subset of the others) that singles out ``scene.objects[index]``."""
    target = scene.objects[index]
    a = attributes_of(scene, target, pose)
    avail = [k for k in ATTRIBUTES if a.get(k) is not None]
    others = [o for i, o in enumerate(scene.objects) if i != index]
    out = []
    for n in range(0, min(max_attrs, len(avail)) + 1):
        for combo in itertools.combinations(avail, n):
            spec = {"category": a["category"], **{k: a[k] for k in combo}}
            if not any(matches(scene, o, spec, pose) for o in others):
                out.append(spec)
    return out


def refer(scene: Scene, index: int, pose: Pose | None = None, rng: random.Random | None = None,
          extra_prob: float = 0.25) -> str | None:
    """A unique referring expression for ``scene.objects[index]``, or None if none exists.

    Uses a smallest unique attribute set, or with probability ``extra_prob`` one
    with one attribute more (people over-specify too). ``pose`` enables
    viewpoint relations ("on your left" as seen from ``pose``).
    """
    rng = rng or random.Random(index)
    specs = unique_specs(scene, index, pose)
    if not specs:
        return None
    k = min(len(s) for s in specs)
    if rng.random() < extra_prob and any(len(s) == k + 1 for s in specs):
        k += 1
    pick = rng.choice([s for s in specs if len(s) == k])
    return phrase(pick, rng.choice(TEMPLATES))


def absent_spec(scene: Scene, rng: random.Random, near: ObjectInstance | None = None) -> dict:
    """An attribute set that matches NO object in the scene (for negative examples).

    With ``near``, it is a near miss of that object (same category, another
    colour; or same colour, another category) so that negatives are hard. In a
    room of catalogued objects the categories are those of its objects' kind
    (catalogued ones when it holds any), so a negative is not trivially a
    category the room cannot contain.
    """
    categories = lib.CATEGORIES
    if any(o.asset for o in scene.objects):
        from . import assets

        categories = {c: lib.category(c) for c in sorted({e["category"] for e in assets.assets().values()})}
    for _ in range(200):
        if near is not None and rng.random() < 0.7:
            if rng.random() < 0.5:
                cat = near.category
                colour = rng.choice(lib.category(cat).colours)
            else:
                colour = near.colour
                cat = rng.choice([c for c, v in categories.items() if colour in v.colours] or list(categories))
        else:
            cat = rng.choice(list(categories))
            colour = rng.choice(lib.category(cat).colours)
        spec = {"category": cat, "colour": colour}
        if rng.random() < 0.2:
            spec["size"] = rng.choice(SIZE_WORDS)
        if not any(matches(scene, o, spec) for o in scene.objects):
            return spec
    raise RuntimeError("could not find an absent attribute set")  # pragma: no cover


def parse(expression: str) -> dict[str, Any]:
    """Read an expression of :func:`phrase`'s form back into its attribute set (the inverse of the templates).

    Unknown words are ignored; a missing category gives no ``category`` key.
    """
    spec: dict[str, Any] = {}
    e = " ".join(tokenize(expression))
    for side, p in SIDE_PHRASES.items():
        if e.endswith(" " + p):
            spec["side"] = side
            e = e[: -len(p) - 1]
            break
    m = re.search(r" on the ([a-z ]+)$", e)
    if m:
        spec["support"] = m.group(1)
        e = e[: m.start()]
    nouns = {c.noun: c.name for c in lib.CATEGORIES.values()}
    names = {n: c for n, c in _names().items() if n not in nouns and n != c.replace("_", " ")}
    for n in sorted(names, key=len, reverse=True):  # a catalogued object's own name ("ketchup bottle")
        if e == n or e.endswith(" " + n):
            spec["category"], spec["name"] = names[n], n
            e = e[: -len(n)]
            break
    else:
        nouns.update({c.replace("_", " "): c for c in set(_names().values())})
        for n in sorted(nouns, key=len, reverse=True):
            if e == n or e.endswith(" " + n):
                spec["category"] = nouns[n]
                e = e[: -len(n)]
                break
    for w in e.split():
        if w in lib.COLOURS:
            spec["colour"] = w
        elif w in SIZE_WORDS:
            spec["size"] = w
    return spec


def tokenize(expression: str) -> list[str]:
    """Lower-case word tokens, as the vocabulary lists them."""
    return re.findall(r"[a-z]+", expression.lower())


def all_words() -> list[str]:
    """Every word the generator can emit, sorted (the detectors' word vocabulary)."""
    words: set[str] = set()
    for t in TEMPLATES:
        words.update(tokenize(t.replace("{np}", " ").replace("{rel}", " ")))
    for c in lib.CATEGORIES.values():
        words.update(tokenize(c.noun))
    words.update(lib.COLOURS)
    words.update(SIZE_WORDS)
    for k in FURNITURE_KINDS.values():
        words.update(tokenize("on the " + k.noun))
    words.update(tokenize("on the floor"))
    for p in SIDE_PHRASES.values():
        words.update(tokenize(p))
    return sorted(words)


#: every word an expression can contain (sorted); build detector vocabularies from this
VOCABULARY: tuple[str, ...] = tuple(all_words())
