"""Shape families assembled from many parts: lamps, clocks, plants and baskets.

A lamp is a base, a stem and a shade open at both ends (a revolved closed loop); a clock a body standing
on its edge with a face, hands and ticks; a plant a pot of the plant's texture with soil and leaves,
stems, a bush or a cactus of green swatches; a basket a woven bowl with a rim and maybe a handle.
"""

from __future__ import annotations

import numpy as np

from .mesh import Part, Shape
from .surfaces import (
    arc,
    box,
    circle_ring,
    cylinder,
    ellipsoid,
    loft,
    revolve,
    rotation,
    rotations,
    solid,
    superellipse_ring,
    superellipsoid,
    torus_profile,
    tube,
    vessel,
)
from .textures import shade
from .vessels import DARK, METAL, blend, pick, wall


def _shade_loop(r_bot: float, r_top: float, h: float, w: float) -> np.ndarray:
    """A lamp shade's profile: a closed loop (outer wall up, over the top edge, inner wall down)."""
    return np.array([[r_bot, 0.0], [r_top, h], [r_top - w, h], [r_bot - w, 0.0], [r_bot, 0.0]])


def lamp(rng: np.random.Generator) -> Shape:
    """A table lamp: a disc or dome base and a thin stem, or a bulbous ceramic body; a shade of the lamp's
    texture (drum, cone or bell) over a bulb."""
    H = 0.49
    rs = H * rng.uniform(0.18, 0.3)
    hs = H * rng.uniform(0.22, 0.35)
    z_shade = H - hs
    parts, swatches = [], {"bulb": (0.97, 0.95, 0.85)}
    if rng.random() < 0.5:
        rb, hb = H * rng.uniform(0.1, 0.18), H * rng.uniform(0.03, 0.07)
        base = solid(blend([(0.0, rb), (hb * 0.5, rb), (hb, rb * rng.uniform(0.3, 0.9))], 8))
        swatches["base"] = DARK if rng.random() < 0.5 else METAL
        parts += [Part(revolve(base, 32), "base"),
                  Part(cylinder(H * rng.uniform(0.012, 0.025), z_shade + hs * 0.4 - hb, 12)
                       .transformed(t=(0, 0, hb * 0.9)), "base")]
        family = "lamp/stem"
    else:
        R = H * rng.uniform(0.1, 0.17)
        zb = z_shade * rng.uniform(0.7, 0.9)
        body = blend([(0.0, R * 0.6), (zb * rng.uniform(0.3, 0.6), R), (zb, R * rng.uniform(0.2, 0.4))], 16)
        swatches["base"] = tuple(shade(rng, str(pick(rng, ("white", "black", "blue", "grey", "brown")))))
        parts += [Part(revolve(solid(body), 32), "base"),
                  Part(cylinder(H * 0.012, z_shade + hs * 0.4 - zb, 8).transformed(t=(0, 0, zb - 0.002)), "base")]
        family = "lamp/ceramic"
    r_bot = rs * rng.uniform(1.0, 1.15) if rng.random() < 0.4 else rs
    r_top = rs * rng.uniform(0.55, 1.0)
    w = rng.uniform(0.003, 0.006)
    if rng.random() < 0.3:  # a bell: the wall bulges
        z = np.linspace(0.0, hs, 8)
        r = r_bot + (r_top - r_bot) * np.sqrt(z / hs)
        loop = np.concatenate([np.stack([r, z], 1), np.stack([r[::-1] - w, z[::-1]], 1), [[r_bot, 0.0]]])
    else:
        loop = _shade_loop(r_bot, r_top, hs, w)
    parts.append(Part(revolve(loop, 40).transformed(t=(0, 0, z_shade))))
    parts.append(Part(ellipsoid(rs * 0.25, rs * 0.25, rs * 0.32, 12, 6).transformed(t=(0, 0, z_shade + hs * 0.4)),
                      "bulb"))
    names = pick(rng, (("lamp",), ("table lamp", "lamp"), ("desk lamp", "lamp"), ("bedside lamp", "lamp")))
    return Shape(parts, swatches, list(names), family)


def clock(rng: np.random.Generator) -> Shape:
    """A clock standing on its edge, its face to -y: round or rounded-square, maybe with bells (an alarm
    clock); a face of the dial's swatch, hands and twelve ticks."""
    r = 0.11
    d = r * rng.uniform(0.25, 0.6)
    square = rng.random() < 0.3
    up = rotation("x", -90.0)  # the body's axis (z) turned to -y: the face looks along -y
    ring = superellipse_ring(40, rng.uniform(4.0, 8.0)) if square else circle_ring(40)
    feet = r * 0.12
    c = np.array([0.0, 0.0, r + feet])
    body = loft(solid(np.array([[r, -d / 2], [r, d / 2]])), ring)
    parts = [Part(body.transformed(R=up, t=c))]
    dial = loft(solid(np.array([[r * 0.86, 0.0], [r * 0.86, 0.003]])), ring)
    parts.append(Part(dial.transformed(R=up, t=c + (0, -d / 2 - 0.001 + 0.0005, 0)), "dial"))
    front = -d / 2 - 0.0015  # ticks touch the dial
    for k in range(12):
        a = np.radians(30 * k)
        tick = box(0.003, 0.002, r * (0.12 if k % 3 == 0 else 0.07))
        Rt = rotation("y", 30 * k)
        p = c + np.array([np.sin(a), 0, np.cos(a)]) * r * 0.72 + (0, front, 0)
        parts.append(Part(tick.transformed(R=Rt, t=p), "hands"))
    for length, deg in ((0.45, rng.uniform(0, 360)), (0.65, rng.uniform(0, 360))):
        hand = box(0.005, 0.002, r * length).transformed(t=(0, 0, r * length / 2 - 0.005))
        parts.append(Part(hand.transformed(R=rotation("y", deg), t=c + (0, front - 0.001, 0)), "hands"))
    for side in (-1.0, 1.0):
        parts.append(Part(box(r * 0.18, d * 0.8, feet * 1.2).transformed(t=(side * r * 0.5, 0, feet * 0.6))))
    family = "clock/square" if square else "clock/round"
    if not square and rng.random() < 0.4:  # an alarm clock's bells
        for side in (-1.0, 1.0):
            t = np.linspace(0.0, np.pi / 2, 8)[:-1]
            bell = revolve(solid(np.stack([r * 0.35 * np.cos(t), r * 0.3 * np.sin(t)], 1)), 16)
            Rb = rotation("y", side * 35.0)
            parts.append(Part(bell.transformed(R=Rb, t=c + Rb @ np.array([0, 0, r * 0.9])), "hands"))
        family = "clock/alarm"
    names = {"clock/alarm": ("bedside clock", "clock")}.get(family) or pick(rng, (("clock",), ("desk clock", "clock")))
    dial = tuple(shade(rng, str(pick(rng, ("white", "white", "yellow", "black")))))
    hands = DARK if sum(dial) > 1.2 else (0.93, 0.93, 0.93)
    return Shape(parts, {"dial": dial, "hands": hands}, list(names), family)


def _leaf(rng: np.random.Generator, tip: np.ndarray, azimuth: float, elevation: float, L: float) -> Part:
    leaf = ellipsoid(L / 2, L * rng.uniform(0.15, 0.3), L * 0.03, 12, 6)
    R = rotations(("y", -elevation), ("z", azimuth))
    return Part(leaf.transformed(R=R, t=tip + R @ np.array([L / 2, 0, 0])), "leaf" if rng.random() < 0.6 else "leaf2")


def _foliage(rng: np.random.Generator, kind: str, r_pot: float, z0: float, H: float) -> list[Part]:
    """Green parts above the soil at height ``z0`` (``H``: the plant's height above the soil)."""
    parts = []
    if kind == "leafy":
        for _ in range(int(rng.integers(4, 10))):
            az, el = rng.uniform(0, 360), rng.uniform(35, 80)
            h = H * rng.uniform(0.4, 0.8)
            a = np.radians(az)
            spread = r_pot * rng.uniform(0.3, 1.0)
            s = np.linspace(0.0, 1.0, 6)[:, None]
            path = np.array([0.0, 0.0, z0 - 0.01]) + s * np.array([np.cos(a) * spread, np.sin(a) * spread, 0]) * s \
                + s * np.array([0, 0, h])
            parts.append(Part(tube(path, r_pot * 0.03, 6), "stem"))
            parts.append(_leaf(rng, path[-1], az, el - 30, H * rng.uniform(0.25, 0.45)))
    elif kind == "rosette":
        for i in range(int(rng.integers(8, 16))):
            az = i * 137.5 + rng.uniform(-10, 10)
            parts.append(_leaf(rng, np.array([0.0, 0.0, z0]), az, rng.uniform(20, 70), H * rng.uniform(0.6, 1.0)))
    elif kind == "bush":  # a trunk and a crown of blobs
        zc = z0 + H * rng.uniform(0.45, 0.6)
        parts.append(Part(cylinder(r_pot * 0.06, zc - z0 + 0.01, 8).transformed(t=(0, 0, z0 - 0.01)), "stem"))
        for _ in range(int(rng.integers(3, 7))):
            a = rng.uniform(0, 2 * np.pi)
            rr = r_pot * rng.uniform(0.0, 0.6)
            e = r_pot * rng.uniform(0.6, 1.1)
            parts.append(Part(ellipsoid(e, e, e * rng.uniform(0.8, 1.3), 16, 8).transformed(
                t=(rr * np.cos(a), rr * np.sin(a), zc + H * rng.uniform(-0.12, 0.15))),
                "leaf" if rng.random() < 0.5 else "leaf2"))
    else:  # cactus: a column and arms
        rc = r_pot * rng.uniform(0.35, 0.6)
        parts.append(Part(superellipsoid(rc, rc, H / 2, 2.0, 2.5, 16, 10).transformed(t=(0, 0, z0 + H / 2 - 0.01)),
                          "leaf"))
        for side in (-1.0, 1.0):
            if rng.random() < 0.7:
                za = z0 + H * rng.uniform(0.3, 0.6)
                path = np.array([[0, 0, za], [side * rc * 1.6, 0, za], [side * rc * 1.8, 0, za + H * 0.3]])
                parts.append(Part(tube(path, rc * 0.45, 10), "leaf"))
    return parts


def plant(rng: np.random.Generator) -> Shape:
    """A potted plant: a pot of the plant's texture, soil, and leaves on stems, a rosette, a bush or a cactus."""
    rp = 0.08
    hp = rp * rng.uniform(1.0, 1.9)
    w = rng.uniform(0.004, 0.008)
    outer = wall(rp, hp, rng.uniform(0.05, 0.3), k=6, foot=0.92)
    parts = [Part(revolve(vessel(outer, w, 2 * w), 32))]
    z_soil = hp * rng.uniform(0.82, 0.93)
    r_in = float(np.interp(z_soil - 0.012, outer[:, 1], outer[:, 0])) - 1.2 * w  # inside the wall where it sits
    parts.append(Part(cylinder(r_in, 0.012, 32).transformed(t=(0, 0, z_soil - 0.012)), "soil"))
    kind = pick(rng, ("leafy", "rosette", "bush", "cactus"))
    H = 0.48 - hp if kind != "rosette" else (0.48 - hp) * 0.5
    parts += _foliage(rng, kind, rp, z_soil, H * rng.uniform(0.6, 1.1))
    leaf = shade(rng, "green") * rng.uniform(0.5, 0.85)
    swatches = {"soil": tuple(shade(rng, "brown") * 0.55), "leaf": tuple(leaf),
                "leaf2": tuple(np.clip(leaf * rng.uniform(1.05, 1.35), 0, 1)), "stem": tuple(leaf * 0.8)}
    names = pick(rng, (("plant",), ("indoor plant", "plant"), ("house plant", "plant")))
    names = ("cactus", "cactus plant", "plant") if kind == "cactus" else names
    return Shape(parts, swatches, list(names), f"plant/{kind}")


def basket(rng: np.random.Generator) -> Shape:
    """A woven basket: round or rounded-square, flared, a rolled rim, maybe a handle over the top."""
    R = 0.14
    H = R * rng.uniform(0.5, 1.1)
    w = rng.uniform(0.004, 0.007)
    outer = wall(R, H, rng.uniform(0.0, 0.25), k=6, foot=0.95)
    square = rng.random() < 0.5
    ring = superellipse_ring(36, rng.uniform(3.0, 6.0)) if square else circle_ring(36)
    sy = rng.uniform(0.6, 1.0)
    parts = [Part(loft(vessel(outer, w, 1.5 * w), ring, 1.0, sy)),
             Part(loft(torus_profile(float(outer[-1, 0]) - w / 2, H, w * 1.2, 8), ring, 1.0, sy))]
    if rng.random() < 0.5:
        top = float(outer[-1, 0])
        loop = arc((0.0, 0.0, H - 0.01), top - w / 2, 0.0, 180.0, "xz", 20)
        loop[:, 2] = H - 0.01 + (loop[:, 2] - H + 0.01) * rng.uniform(0.6, 1.2)
        parts.append(Part(tube(loop, w * 1.3, 8)))
    names = pick(rng, (("basket",), ("woven basket", "basket"), ("storage basket", "basket")))
    return Shape(parts, {}, list(names), "basket/square" if square else "basket/round")
