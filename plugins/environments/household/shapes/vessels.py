"""Shape families of revolved things: mugs, cups, bowls, bottles, vases, cans, jars, pots and pans.

Each family takes the object's own ``numpy`` Generator and returns a :class:`.mesh.Shape` at roughly its
real proportions (the builder scales it to a size drawn from the category's range). Proportions, tapers,
bellies, necks, rims, lids and handles (present or not, round to square, near or far) are drawn; every
part is closed (:func:`.surfaces.vessel` gives open vessels a wall and a floor).
"""

from __future__ import annotations

import numpy as np

from .mesh import Part, Shape
from .surfaces import (
    arc,
    circle_ring,
    cylinder,
    ellipsoid,
    loft,
    revolve,
    solid,
    superellipse_ring,
    torus_profile,
    tube,
    vessel,
)
from .textures import shade

METAL = (0.72, 0.72, 0.75)
DARK = (0.08, 0.08, 0.08)


def pick(rng: np.random.Generator, options):
    return options[int(rng.integers(len(options)))]


def blend(points: list[tuple[float, float]], k: int = 24) -> np.ndarray:
    """``(r, z)`` through control points ``(z, r)``, cosine-blended between them (flat at each: a belly, a
    neck), ``k`` samples over z."""
    z = np.linspace(points[0][0], points[-1][0], k)
    zs, rs = np.array([p[0] for p in points]), np.array([p[1] for p in points])
    i = np.clip(np.searchsorted(zs, z, side="right") - 1, 0, len(zs) - 2)
    t = (z - zs[i]) / np.maximum(zs[i + 1] - zs[i], 1e-12)
    r = rs[i] + (rs[i + 1] - rs[i]) * (1 - np.cos(np.pi * t)) / 2
    return np.stack([r, z], 1)


def wall(r: float, h: float, taper: float, barrel: float = 0.0, k: int = 12, foot: float = 0.9) -> np.ndarray:
    """A vessel's outer wall from its bottom edge (``foot`` × the base radius, a small chamfer) to its rim:
    radius ``r·(1 + taper·z/h + barrel·sin(πz/h))``."""
    z = np.linspace(0.05 * h, h, k)
    rr = r * (1 + taper * z / h + barrel * np.sin(np.pi * z / h))
    return np.concatenate([[[foot * rr[0], 0.0]], np.stack([rr, z], 1)])


def handle(rng: np.random.Generator, x_top: float, x_bot: float, z_top: float, z_bot: float, reach: float,
           thick: float, k: int = 20) -> Part:
    """A handle in the xz plane from (x_top, z_top) out by ``reach`` and back to (x_bot, z_bot): a
    superellipse half-loop, round (p = 2) to square (p = 6), its cross-section an oval."""
    p = rng.uniform(2.0, 6.0)
    t = np.linspace(0.0, np.pi, k)
    s, c = np.sin(t), np.cos(t)
    x = x_top + (x_bot - x_top) * (1 - c) / 2 + reach * np.abs(s) ** (2 / p)
    z = (z_top + z_bot) / 2 + (z_top - z_bot) / 2 * np.sign(c) * np.abs(c) ** (2 / p)
    return Part(tube(np.stack([x, np.zeros(k), z], 1), thick, n=10, sy=rng.uniform(0.55, 1.0)))


def _radius_at(outer: np.ndarray, z: float) -> float:
    return float(np.interp(z, outer[:, 1], outer[:, 0]))


def _mug_handle(rng, outer: np.ndarray, h: float, r: float, w: float, reach=(0.5, 0.95)) -> Part:
    za, zb = h * rng.uniform(0.7, 0.88), h * rng.uniform(0.12, 0.35)
    return handle(rng, _radius_at(outer, za) - w / 2, _radius_at(outer, zb) - w / 2, za, zb,
                  r * rng.uniform(*reach), r * rng.uniform(0.1, 0.2))


def mug(rng: np.random.Generator) -> Shape:
    r = 0.04
    h = r * rng.uniform(1.7, 2.8)
    barrel = rng.uniform(-0.04, 0.08) if rng.random() < 0.4 else 0.0
    outer = wall(r, h, rng.uniform(-0.12, 0.18), barrel)
    w = rng.uniform(0.0025, 0.005)
    parts = [Part(revolve(vessel(outer, w, 1.5 * w))), _mug_handle(rng, outer, h, r, w)]
    return Shape(parts, {}, list(pick(rng, (("ceramic mug", "mug"), ("tea mug", "mug"), ("mug",)))),
                 "mug/barrel" if barrel else "mug/straight")


def cup(rng: np.random.Generator) -> Shape:
    kind = pick(rng, ("tumbler", "paper", "teacup"))
    r = 0.035
    w = rng.uniform(0.002, 0.004)
    if kind == "teacup":
        h = r * rng.uniform(1.0, 1.5)
        R = r * rng.uniform(1.3, 1.7)
        z = np.linspace(0.0, h, 12)
        outer = np.stack([r + (R - r) * np.sqrt(z / h), z], 1)
        parts = [Part(revolve(vessel(outer, w, 1.5 * w))), _mug_handle(rng, outer, h, r, w, (0.35, 0.6))]
        return Shape(parts, {}, ["china cup", "cup"], "cup/teacup")
    h = r * rng.uniform(2.2, 3.4)
    taper = rng.uniform(0.15, 0.45)
    outer = wall(r, h, taper, k=8)
    parts = [Part(revolve(vessel(outer, w, 2 * w)))]
    if kind == "paper":
        parts.append(Part(revolve(torus_profile(outer[-1, 0] - w / 2, h, rng.uniform(1.0, 1.8) * w))))
        return Shape(parts, {}, ["paper cup", "cup"], "cup/paper")
    return Shape(parts, {}, list(pick(rng, (("plastic cup", "cup"), ("cup",)))), "cup/tumbler")


def bowl(rng: np.random.Generator) -> Shape:
    R = 0.08
    H = R * rng.uniform(0.45, 0.8)  # never as flat as a plate (a held-out category)
    r0 = R * rng.uniform(0.35, 0.6)
    gamma = rng.uniform(0.35, 1.4)
    z = np.linspace(0.0, H, 14)
    outer = np.stack([r0 + (R - r0) * (z / H) ** gamma, z], 1)
    w = rng.uniform(0.003, 0.006)
    parts = [Part(revolve(vessel(outer, w, 1.5 * w), 36))]
    if rng.random() < 0.3:  # a rolled rim
        parts.append(Part(revolve(torus_profile(R - w / 2, H, w * rng.uniform(0.8, 1.3)), 36)))
    if rng.random() < 0.4:  # a foot ring
        parts.append(Part(revolve(solid(np.array([[r0 * 0.95, 0.0], [r0 * 0.95, 0.006]])), 36)))
        parts = [p.moved(t=(0, 0, 0.004)) if i < len(parts) - 1 else p for i, p in enumerate(parts)]
    names = pick(rng, (("bowl",), ("soup bowl", "bowl"), ("salad bowl", "bowl"), ("serving bowl", "bowl")))
    return Shape(parts, {}, list(names), f"bowl/g{gamma:.1f}")


def _section(rng: np.random.Generator, square_p=(3.0, 5.0), share: float = 0.3) -> tuple[np.ndarray, float, bool]:
    """A cross-section: a circle, or (with probability ``share``) a rounded square, maybe flattened (its y scale
    second); third, whether it is the square."""
    if rng.random() < share:
        return superellipse_ring(32, rng.uniform(*square_p)), rng.uniform(0.6, 1.0), True
    return circle_ring(32), 1.0, False


def bottle(rng: np.random.Generator) -> Shape:
    kind = pick(rng, ("wine", "water", "sauce", "beer"))
    R = 0.035
    hb = R * rng.uniform(*{"wine": (3.0, 4.2), "water": (3.0, 5.0), "sauce": (2.0, 3.2), "beer": (2.4, 3.2)}[kind])
    hs = R * rng.uniform(0.4, 1.6) if kind != "sauce" else R * rng.uniform(0.3, 0.8)
    rn = R * (rng.uniform(0.25, 0.38) if kind in ("wine", "beer") else rng.uniform(0.3, 0.6))
    hn = R * (rng.uniform(1.2, 2.6) if kind in ("wine", "beer") else rng.uniform(0.3, 0.9))
    body = [(0.0, 0.9 * R), (0.04 * R, R), (hb, R * rng.uniform(0.95, 1.05)), (hb + hs, rn), (hb + hs + hn, rn)]
    prof = blend(body, 28)
    top = hb + hs + hn
    lip = np.array([[rn * 1.12, top], [rn * 1.12, top + 0.15 * R]])
    ring, sy, _ = _section(rng) if kind in ("water", "sauce") else (circle_ring(32), 1.0, False)
    parts = [Part(loft(solid(np.concatenate([prof, lip])), ring, 1.0, sy, sharp_deg=30.0))]
    cap_rgb = shade(rng, str(pick(rng, ("black", "white", "red", "blue", "yellow", "grey", "green"))))
    if kind == "wine":  # a foil capsule down the neck
        parts.append(Part(cylinder(rn * 1.18, hn * 0.45).transformed(t=(0, 0, top + 0.2 * R - hn * 0.45)), "cap"))
    else:
        hc = R * (rng.uniform(0.5, 1.1) if kind == "sauce" else rng.uniform(0.3, 0.6))
        rc = rn * rng.uniform(1.15, 1.35)
        parts.append(Part(cylinder(rc, hc, 24).transformed(t=(0, 0, top - 0.05 * R)), "cap"))
    names = {"wine": ("wine bottle", "bottle"), "water": ("sports bottle", "bottle"),
             "sauce": ("sauce bottle", "bottle"), "beer": ("beer bottle", "bottle")}[kind]
    return Shape(parts, {"cap": cap_rgb}, list(names), f"bottle/{kind}")


def vase(rng: np.random.Generator) -> Shape:
    H = 0.24
    R = H * rng.uniform(0.2, 0.42)
    zb, zn = H * rng.uniform(0.2, 0.55), H * rng.uniform(0.7, 0.9)
    rb, rn, rl = R * rng.uniform(0.45, 0.85), R * rng.uniform(0.3, 0.9), R * rng.uniform(0.4, 1.1)
    outer = blend([(0.0, rb), (zb, R), (zn, rn), (H, rl)], 28)
    outer[0, 0] *= 0.95
    if rng.random() < 0.35:  # fluted: ribs round the body
        k, a = int(rng.integers(6, 13)), rng.uniform(0.03, 0.07)
        t = 2 * np.pi * np.arange(49) / 48
        ring = np.stack([np.cos(t), np.sin(t)], 1) * (1 + a * np.cos(k * t))[:, None]
        ring[-1] = ring[0]
        family = "vase/fluted"
    else:
        ring, _, _ = _section(rng, (2.5, 4.0), 0.2)
        family = "vase/round"
    w = rng.uniform(0.004, 0.006)
    parts = [Part(loft(vessel(outer, w, 2 * w), ring, sharp_deg=40.0))]
    return Shape(parts, {}, list(pick(rng, (("vase",), ("ceramic vase", "vase")))), family)


def can(rng: np.random.Generator) -> Shape:
    R = 0.033
    H = R * rng.uniform(1.2, 3.6)
    e = min(0.006, 0.08 * H)
    metal = {"rim": tuple(shade(rng, "grey") * 1.35)}
    # the label runs round the side and under the bottom (its colour is the can's); the lid is metal
    parts = [Part(cylinder(R, H - e, 36)),
             Part(cylinder(R * 0.97, e * 1.2, 36).transformed(t=(0, 0, H - 1.2 * e)), "rim"),
             Part(revolve(torus_profile(R * 0.97, H - 0.3 * e, 0.35 * e), 36), "rim")]
    if H > 2.6 * R and rng.random() < 0.6:  # a drinks can: the shoulder narrows to the lid
        body = solid(np.array([[R * 0.9, 0.0], [R, e], [R, H - 4 * e], [R * 0.85, H - e]]))
        parts[0] = Part(revolve(body, 36))
        parts[1] = Part(cylinder(R * 0.83, e * 1.2, 36).transformed(t=(0, 0, H - 1.2 * e)), "rim")
        parts[2] = Part(revolve(torus_profile(R * 0.83, H - 0.3 * e, 0.35 * e), 36), "rim")
        return Shape(parts, metal, ["soda can", "drink can", "can"], "can/drink")
    return Shape(parts, metal, list(pick(rng, (("food can", "can"), ("soup can", "can"), ("can",)))), "can/tin")


def jar(rng: np.random.Generator) -> Shape:
    R = 0.04
    hb = R * rng.uniform(0.8, 2.6)
    rn = R * rng.uniform(0.65, 0.95)
    hs = R * rng.uniform(0.1, 0.5)
    prof = blend([(0.0, 0.92 * R), (0.05 * R, R), (hb, R), (hb + hs, rn), (hb + hs + 0.2 * R, rn)], 20)
    ring, sy, square = _section(rng, (3.0, 5.0), 0.3)
    top = hb + hs + 0.2 * R
    lid_h = R * rng.uniform(0.2, 0.45)
    lid = pick(rng, ("grey", "yellow", "white", "red", "black", "blue", "green"))
    parts = [Part(loft(solid(prof), ring, 1.0, sy, sharp_deg=30.0)),
             Part(loft(solid(np.array([[rn * 1.07, 0.0], [rn * 1.07, lid_h]])), ring, 1.0, sy)
                  .transformed(t=(0, 0, top - 0.1 * R)), "lid")]
    names = pick(rng, (("jar",), ("jam jar", "jar"), ("storage jar", "jar"), ("honey jar", "jar")))
    return Shape(parts, {"lid": tuple(shade(rng, lid))}, list(names), "jar/square" if square else "jar/round")


def pot(rng: np.random.Generator) -> Shape:
    R = 0.09
    H = R * rng.uniform(0.6, 1.1)
    w = rng.uniform(0.003, 0.005)
    outer = wall(R, H, rng.uniform(-0.05, 0.05), k=6, foot=0.97)
    parts = [Part(revolve(vessel(outer, w, 1.5 * w), 36))]
    grip = {"grip": DARK if rng.random() < 0.6 else METAL}
    zh, span = H * rng.uniform(0.7, 0.88), R * rng.uniform(0.18, 0.3)
    for side in (1.0, -1.0):  # loops out of the wall, their ends inside it
        loop = arc((0.0, 0.0, zh), span, -90, 90, "xy", 12)
        loop[:, 0] = side * (np.sqrt(R * R - loop[:, 1] ** 2) - w + 0.9 * loop[:, 0])
        parts.append(Part(tube(loop, R * rng.uniform(0.05, 0.08), 8), "grip"))
    if rng.random() < 0.6:  # a lid with a knob
        dome = H * rng.uniform(0.08, 0.2)
        phi = np.linspace(0.0, np.pi / 2, 8)
        cap = np.stack([R * 1.03 * np.cos(phi), H + 0.004 + dome * np.sin(phi)], 1)
        parts.append(Part(revolve(np.concatenate([[[0.0, H], [R * 1.03, H]], cap]), 36)))
        parts.append(Part(ellipsoid(R * 0.12, R * 0.12, R * 0.07).transformed(t=(0, 0, H + dome + 0.004)), "grip"))
    return Shape(parts, grip, list(pick(rng, (("stock pot", "pot"), ("saucepan", "pot"), ("pot",)))), "pot")


def pan(rng: np.random.Generator) -> Shape:
    R = 0.12
    H = R * rng.uniform(0.2, 0.35)
    r0 = R * rng.uniform(0.75, 0.9)
    z = np.linspace(0.0, H, 6)
    outer = np.stack([r0 + (R - r0) * (z / H) ** 0.7, z], 1)
    w = rng.uniform(0.003, 0.005)
    parts = [Part(revolve(vessel(outer, w, 1.5 * w), 40))]
    L, rise = R * rng.uniform(1.1, 1.7), H * rng.uniform(0.2, 1.2)
    x = np.linspace(R - 2 * w, R + L, 10)
    path = np.stack([x, np.zeros_like(x), H * 0.75 + rise * ((x - x[0]) / (x[-1] - x[0])) ** 1.5], 1)
    parts.append(Part(tube(path, R * rng.uniform(0.05, 0.08), 10, sy=rng.uniform(0.4, 0.8)), "grip"))
    grip = {"grip": DARK if rng.random() < 0.7 else shade(rng, str(pick(rng, ("brown", "red", "black"))))}
    return Shape(parts, grip, list(pick(rng, (("saute pan", "pan"), ("skillet", "pan"), ("pan",)))), "pan")
