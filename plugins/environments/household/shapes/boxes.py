"""Shape families of boxy things: boxes, books, laptops, remotes, trays and caddies.

Boxes wrap their texture round their four sides (a label runs round a carton); a book is a cover (two
boards and a spine, the object's texture) round a page block of a paper swatch; open things (trays,
caddies) are a floor and walls, each a closed box.
"""

from __future__ import annotations

import numpy as np

from .mesh import Part, Shape
from .surfaces import box, cylinder, revolve, rotation, superellipsoid, tube, vessel
from .textures import shade
from .vessels import DARK, METAL, pick, wall


def _box_at(sx, sy, sz, x=0.0, y=0.0, z0=0.0, slot="main") -> Part:
    """A box standing on z = z0, centred over (x, y)."""
    return Part(box(sx, sy, sz).transformed(t=(x, y, z0 + sz / 2)), slot)


def box_(rng: np.random.Generator) -> Shape:
    """A box: plain, a cereal-style carton (tall and thin), a storage or shoe box with a lid, or a gift box
    with a ribbon."""
    kind = pick(rng, ("plain", "cereal", "lidded", "shoebox", "gift"))
    if kind == "cereal":
        w, d, h = 0.19, 0.19 * rng.uniform(0.25, 0.4), 0.19 * rng.uniform(1.2, 1.5)
    elif kind == "shoebox":
        w, d, h = 0.3, 0.3 * rng.uniform(0.5, 0.65), 0.3 * rng.uniform(0.3, 0.4)
    else:
        w, d, h = 0.18, 0.18 * rng.uniform(0.5, 1.0), 0.18 * rng.uniform(0.4, 1.1)
    parts = [_box_at(w, d, h)]
    swatches = {}
    names = {"plain": ("box",), "cereal": ("cereal box", "box"), "lidded": ("storage box", "box"),
             "shoebox": ("shoe box", "box"), "gift": ("gift box", "present", "box")}[kind]
    if kind in ("lidded", "shoebox"):
        lh = h * rng.uniform(0.15, 0.3)
        slot = "main" if rng.random() < 0.5 else "lid"
        parts.append(_box_at(w * 1.03, d * 1.03, lh, z0=h - lh + 0.002, slot=slot))
        swatches["lid"] = tuple(shade(rng, str(pick(rng, ("white", "black", "brown", "grey", "red", "blue")))))
    if kind == "gift":
        rw = min(w, d) * rng.uniform(0.08, 0.16)
        swatches["ribbon"] = tuple(shade(rng, str(pick(rng, ("red", "yellow", "white", "pink", "blue", "green")))))
        parts += [_box_at(w * 1.01, rw, h * 1.01, slot="ribbon"), _box_at(rw, d * 1.01, h * 1.01, slot="ribbon")]
        for yaw in (-35.0, 35.0):  # a bow of two flattened loops
            R = rotation("z", yaw)
            loop = superellipsoid(rw * 1.6, rw * 0.5, rw * 0.7, 2.0, 2.0, 16, 8)
            parts.append(Part(loop.transformed(R=R, t=(0, 0, h * 1.01 + rw * 0.5)), "ribbon"))
    return Shape(parts, swatches, list(names), f"box/{kind}")


def book(rng: np.random.Generator) -> Shape:
    """Boards and a spine of the book's texture round a page block (the paper's swatch), lying flat."""
    w, l_ = 0.15 * rng.uniform(0.8, 1.15), 0.21 * rng.uniform(0.85, 1.15)
    t = rng.uniform(0.012, 0.06)
    c = rng.uniform(0.0015, 0.003)
    inset = rng.uniform(0.002, 0.005)
    paper = tuple(shade(rng, "white") * np.array([1.0, 0.98, rng.uniform(0.85, 0.98)]))
    pages = _box_at(w - c - inset, l_ - 2 * inset, t - 1.5 * c, x=(c - inset) / 2, z0=0.75 * c, slot="paper")
    pages.main_where = np.arange(len(pages.mesh.vertices)) >= 16  # box(): the sides' 16 vertices, then the ends'
    parts = [_box_at(w, l_, c), _box_at(w, l_, c, z0=t - c), _box_at(c, l_, t, x=-w / 2 + c / 2), pages]
    names = pick(rng, (("book",), ("hardcover book", "book"), ("notebook", "book"), ("softcover book", "book")))
    return Shape(parts, {"paper": paper}, list(names), "book/thick" if t > 0.035 else "book/thin")


def laptop(rng: np.random.Generator) -> Shape:
    """A base with a keyboard and a lid with a screen, open 90–130° (or, one time in seven, closed)."""
    W, D = 0.32 * rng.uniform(0.85, 1.1), 0.22 * rng.uniform(0.9, 1.1)
    tb, tl = rng.uniform(0.01, 0.02), rng.uniform(0.005, 0.01)
    angle = 0.0 if rng.random() < 0.15 else rng.uniform(90, 130)
    parts = [_box_at(W, D, tb), _box_at(W * 0.86, D * 0.42, 0.0015, y=D * 0.08, z0=tb - 0.0005, slot="keys")]
    if rng.random() < 0.7:
        parts.append(_box_at(W * 0.28, D * 0.22, 0.0012, y=-D * 0.3, z0=tb - 0.0005, slot="keys"))
    R = rotation("x", -angle)
    hinge = np.array([0.0, D / 2, tb + 0.0005])
    lid = box(W, D, tl).transformed(t=(0, -D / 2, tl / 2))
    screen = box(W * 0.9, D * 0.86, 0.0015).transformed(t=(0, -D / 2, 0.0003))
    parts += [Part(lid.transformed(R=R, t=hinge)), Part(screen.transformed(R=R, t=hinge), "screen")]
    screen_rgb = DARK if rng.random() < 0.7 else tuple(shade(rng, str(pick(rng, ("blue", "white", "grey")))))
    return Shape(parts, {"keys": DARK, "screen": screen_rgb},
                 list(pick(rng, (("laptop",), ("open laptop", "laptop"), ("work laptop", "laptop")))),
                 "laptop/closed" if angle == 0 else "laptop/open")


def remote(rng: np.random.Generator) -> Shape:
    """A rounded bar with rows of buttons and a red power button."""
    L, W, T = 0.2 * rng.uniform(0.8, 1.2), 0.05 * rng.uniform(0.8, 1.2), 0.022 * rng.uniform(0.8, 1.2)
    body = superellipsoid(L / 2, W / 2, T / 2, rng.uniform(4, 8), rng.uniform(3, 6)).transformed(t=(0, 0, T / 2))
    parts = [Part(body)]
    rows, cols = int(rng.integers(3, 7)), int(rng.integers(2, 4))
    rb = W / (3.2 * cols)
    for i in range(rows):
        for j in range(cols):
            x = -L * 0.3 + i * L * 0.55 / max(rows - 1, 1)
            y = (j - (cols - 1) / 2) * W * 0.6 / max(cols - 1, 1)
            parts.append(Part(cylinder(rb, T * 0.35, 10).transformed(t=(x, y, T * 0.8)), "buttons"))
    parts.append(Part(cylinder(rb * 1.1, T * 0.35, 10).transformed(t=(L * 0.36, 0, T * 0.8)), "power"))
    buttons = DARK if rng.random() < 0.3 else tuple(shade(rng, str(pick(rng, ("grey", "white", "black")))))
    return Shape(parts, {"buttons": buttons, "power": tuple(shade(rng, "red"))},
                 list(pick(rng, (("handheld remote", "remote"), ("button remote", "remote"), ("remote",)))), "remote")


def _open_box(W, D, H, t, floor_slot="main") -> list[Part]:
    """A floor and four walls ``t`` thick (each a closed box; the corners overlap)."""
    return [_box_at(W, D, t, slot=floor_slot), _box_at(W, t, H, y=-(D - t) / 2), _box_at(W, t, H, y=(D - t) / 2),
            _box_at(t, D, H, x=-(W - t) / 2), _box_at(t, D, H, x=(W - t) / 2)]


def tray(rng: np.random.Generator) -> Shape:
    W, D = 0.4, 0.4 * rng.uniform(0.55, 0.8)
    H, t = rng.uniform(0.015, 0.05), rng.uniform(0.005, 0.01)
    parts = _open_box(W, D, H, t)
    swatches = {}
    if rng.random() < 0.5:  # handles over the short sides
        swatches["grip"] = METAL if rng.random() < 0.5 else DARK
        for side in (-1.0, 1.0):
            x = side * (W / 2 + 0.01)
            path = np.array([[side * (W / 2 - t / 2), -D * 0.2, H * 0.6], [x, -D * 0.18, H * 0.8],
                             [x + side * 0.005, 0.0, H * 0.85], [x, D * 0.18, H * 0.8],
                             [side * (W / 2 - t / 2), D * 0.2, H * 0.6]])
            parts.append(Part(tube(path, rng.uniform(0.004, 0.007), 8), "grip"))
    names = pick(rng, (("tray",), ("tea tray", "tray"), ("wooden tray", "tray")))
    return Shape(parts, swatches, list(names), "tray/handles" if swatches else "tray")


def caddy(rng: np.random.Generator) -> Shape:
    """A desk caddy: an open box with dividers, or cups for pens on a base."""
    W, D = 0.22, 0.22 * rng.uniform(0.4, 0.7)
    H, t = 0.22 * rng.uniform(0.35, 0.6), rng.uniform(0.004, 0.007)
    if rng.random() < 0.6:
        parts = _open_box(W, D, H, t)
        k = int(rng.integers(1, 4))
        for i in range(k):
            x = -W / 2 + W * (i + 1) / (k + 1)
            parts.append(_box_at(t, D - t, H * rng.uniform(0.6, 1.0), x=x))
        return Shape(parts, {}, list(pick(rng, (("desk caddy", "caddy"), ("organizer", "caddy")))), "caddy/box")
    parts = [_box_at(W, D, t * 1.5)]
    k = int(rng.integers(2, 4))
    r = min(D / 2 - t, W / (2 * k) - t / 2)
    for i in range(k):
        h = H * rng.uniform(0.6, 1.0)
        cup = revolve(vessel(wall(r, h, 0.0, k=4, foot=1.0), t * 0.6, t))
        parts.append(Part(cup.transformed(t=(-W / 2 + (i + 0.5) * W / k, 0, t))))
    return Shape(parts, {}, ["pen caddy", "desk caddy", "caddy"], "caddy/cups")
