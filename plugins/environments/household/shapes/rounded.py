"""Shape families of rounded and soft things: balls, apples, bananas, pillows, soap, towels, shoes, teddy bears.

Spheres and ellipsoids are UV spheres (the texture wraps round, poles at the top and bottom); pillows,
soap bars, soles and folded towels are superellipsoids, rounded blocks between an ellipsoid and a box.
"""

from __future__ import annotations

import numpy as np

from .mesh import Part, Shape
from .surfaces import (
    circle_ring,
    cylinder,
    dome,
    ellipsoid,
    loft,
    revolve,
    rotation,
    rotations,
    superellipsoid,
    torus_profile,
    tube,
)
from .textures import shade
from .vessels import DARK, pick


def ball(rng: np.random.Generator) -> Shape:
    r = 0.11
    names = pick(rng, (("ball",), ("beach ball", "ball"), ("soccer ball", "ball"), ("rubber ball", "ball"),
                       ("basketball", "ball"), ("bouncy ball", "ball")))
    return Shape([Part(ellipsoid(r, r, r, 32, 16))], {}, list(names), "ball")


def apple(rng: np.random.Generator) -> Shape:
    """A revolved apple: wider at the shoulder or round, dimpled at both poles, a stalk and maybe a leaf."""
    R = 0.045
    H = 2 * R * rng.uniform(0.8, 1.05)
    b = rng.uniform(-0.05, 0.2)  # >0: wider above the middle
    dt, db = H * rng.uniform(0.05, 0.12), H * rng.uniform(0.03, 0.08)
    t = np.linspace(0.0, np.pi, 25)
    r = R * np.sin(t) * (1 - b * np.cos(t))
    z = H / 2 * (1 - np.cos(t)) + db * np.exp(-(t / 0.45) ** 2) - dt * np.exp(-((np.pi - t) / 0.45) ** 2)
    r[0] = r[-1] = 0.0
    parts = [Part(revolve(np.stack([r, z], 1), 32, sharp_deg=179.0))]
    top = float(z[-1])
    lean = rng.uniform(-0.3, 0.3)
    stalk = np.array([[0, 0, top - 0.004], [lean * 0.004, 0, top + 0.008], [lean * 0.01, 0, top + 0.016]])
    parts.append(Part(tube(stalk, R * rng.uniform(0.05, 0.08), 6), "stalk"))
    swatches = {"stalk": tuple(shade(rng, "brown") * 0.8)}
    if rng.random() < 0.4:
        leaf = ellipsoid(R * 0.35, R * 0.15, R * 0.02, 12, 6)
        R_leaf = rotations(("y", -25.0), ("z", rng.uniform(0, 360)))
        parts.append(Part(leaf.transformed(R=R_leaf, t=R_leaf @ np.array([R * 0.3, 0, 0]) + (0, 0, top + 0.008)),
                          "leaf"))
        swatches["leaf"] = tuple(shade(rng, "green") * 0.8)
    return Shape(parts, swatches, list(pick(rng, (("apple",), ("eating apple", "apple")))), "apple")


def _banana(rng: np.random.Generator, L: float) -> list[Part]:
    bend = rng.uniform(50, 85)
    Rc = L / np.radians(bend)
    t = np.radians(np.linspace(-90 - bend / 2, -90 + bend / 2, 20))
    path = np.stack([Rc * np.cos(t), np.zeros_like(t), Rc + Rc * np.sin(t)], 1)
    s = np.linspace(0.0, 1.0, 20)
    rmax = L * rng.uniform(0.09, 0.13)
    radius = rmax * (0.18 + 0.82 * np.sin(np.pi * s) ** 0.6)
    parts = [Part(tube(path, radius, int(rng.integers(5, 8))))]
    d = path[-1] - path[-2]
    stem = np.array([path[-1] - 0.3 * d, path[-1] + 1.5 * d, path[-1] + 2.6 * d + (0, 0, 0.004)])
    parts.append(Part(tube(stem, rmax * 0.22, 6), "stem"))
    parts.append(Part(ellipsoid(rmax * 0.25, rmax * 0.2, rmax * 0.2, 8, 4).transformed(t=path[0]), "tip"))
    return parts


def banana(rng: np.random.Generator) -> Shape:
    """One to three curved, faceted fingers with a stem and a dark tip each."""
    k = 1 if rng.random() < 0.6 else int(rng.integers(2, 4))
    L = 0.2
    parts = []
    for i in range(k):
        R = rotation("z", rng.uniform(-12, 12))
        y = (i - (k - 1) / 2) * L * 0.2
        parts += [p.moved(R=R, t=(0, y, 0)) for p in _banana(rng, L * rng.uniform(0.9, 1.1))]
    swatches = {"stem": tuple(shade(rng, "brown") * 0.9), "tip": DARK}
    names = ("banana",) if k == 1 else ("bananas", "bunch of bananas", "banana")
    return Shape(parts, swatches, list(names), "banana/single" if k == 1 else "banana/bunch")


def pillow(rng: np.random.Generator) -> Shape:
    a, b = 0.17 * rng.uniform(0.8, 1.2), 0.115 * rng.uniform(0.8, 1.3)
    if rng.random() < 0.2:
        b = a  # a square cushion
    c = rng.uniform(0.04, 0.075)
    p_xy, p_z = rng.uniform(2.5, 8.0), rng.uniform(1.6, 4.0)
    body = superellipsoid(a, b, c, p_xy, p_z, 36, 16).transformed(t=(0, 0, c))
    names = pick(rng, (("pillow",), ("square pillow", "pillow"), ("throw pillow", "pillow")))
    return Shape([Part(body)], {}, list(names), "pillow/cushion" if p_z > 3 else "pillow/puffy")


def soap(rng: np.random.Generator) -> Shape:
    a, b, c = 0.05 * rng.uniform(0.8, 1.2), 0.032 * rng.uniform(0.8, 1.2), 0.022 * rng.uniform(0.7, 1.2)
    body = superellipsoid(a, b, c, rng.uniform(2.2, 5.0), rng.uniform(2.5, 5.0), 28, 12).transformed(t=(0, 0, c))
    return Shape([Part(body)], {}, list(pick(rng, (("soap",), ("hand soap", "soap"), ("soap bar", "soap")))),
                 "soap")


def towel(rng: np.random.Generator) -> Shape:
    """Folded (a stack of one to three rounded layers) or rolled."""
    if rng.random() < 0.3:
        r, L = rng.uniform(0.035, 0.06), 0.3 * rng.uniform(0.7, 1.0)
        roll = cylinder(r, L, 28).transformed(R=rotation("x", 90.0), t=(0, L / 2, r))
        end = revolve(torus_profile(r * 0.55, 0.0, r * 0.12, 8), 28).transformed(R=rotation("x", 90.0),
                                                                                 t=(0, L / 2 + 0.001, r))
        return Shape([Part(roll), Part(end)], {}, ["rolled towel", "towel"], "towel/rolled")
    a, b = 0.16 * rng.uniform(0.8, 1.2), 0.11 * rng.uniform(0.8, 1.2)
    k = int(rng.integers(1, 4))
    t = rng.uniform(0.012, 0.025)
    parts = []
    for i in range(k):
        layer = superellipsoid(a * rng.uniform(0.97, 1.03), b * rng.uniform(0.97, 1.03), t / 2,
                               rng.uniform(6, 12), rng.uniform(3, 6), 32, 8)
        parts.append(Part(layer.transformed(t=(rng.uniform(-0.004, 0.004), 0, t / 2 + i * t * 0.92))))
    names = pick(rng, (("towel",), ("bath towel", "towel"), ("tea towel", "towel"), ("folded towel", "towel")))
    return Shape(parts, {}, list(names), f"towel/folded{k}")


def shoe(rng: np.random.Generator) -> Shape:
    """A sole, a toe box and a heel counter of the shoe's texture, a collar round the opening; boots go higher."""
    L, W = 0.28 * rng.uniform(0.85, 1.1), 0.1 * rng.uniform(0.85, 1.1)
    boot = rng.random() < 0.25
    H = rng.uniform(0.07, 0.1) if not boot else rng.uniform(0.15, 0.22)
    st = rng.uniform(0.008, 0.02)
    parts = [Part(superellipsoid(L / 2, W / 2, st / 2, 2.6, 6.0, 32, 6).transformed(t=(0, 0, st / 2)), "sole")]
    hu = rng.uniform(0.45, 0.65) * min(H, 0.1)  # the upper over the whole foot, lower at the toe
    parts.append(Part(dome(L * 0.46, W * 0.46, hu, rng.uniform(2.2, 3.0), rng.uniform(1.6, 2.4)).transformed(
        t=(L * 0.02, 0, st * 0.6))))
    ha, xa = H - st * 0.6, -L * rng.uniform(0.2, 0.26)
    parts.append(Part(dome(L * 0.24, W * 0.45, ha, 2.4, 2.2).transformed(t=(xa, 0, st * 0.6))))
    collar = loft(torus_profile(1.0, 0.0, 0.1, 8), circle_ring(24), 1.0, 1.0)
    rim = 0.45  # the opening where the heel's dome stands 0.89 of its height
    parts.append(Part(collar.transformed(scale=(L * 0.24 * rim, W * 0.45 * rim, W * 0.45 * rim),
                                         t=(xa, 0, st * 0.6 + ha * 0.88)), "lining"))
    sole = shade(rng, str(pick(rng, ("white", "black", "brown", "grey"))))
    names = ("high top shoe", "shoe") if boot else pick(rng, (("shoe",), ("running shoe", "shoe"), ("trainer", "shoe")))
    return Shape(parts, {"sole": tuple(sole), "lining": DARK}, list(names), "shoe/boot" if boot else "shoe/low")


def teddy_bear(rng: np.random.Generator) -> Shape:
    """A sitting bear: body, head, ears, muzzle, eyes, nose, arms and legs (facing -y)."""
    s = rng.uniform(0.85, 1.15)  # head to body
    bw, bh = 0.09 * rng.uniform(0.85, 1.15), 0.1
    hr = 0.07 * s
    zh = 2 * bh + hr * 0.6
    er = hr * rng.uniform(0.28, 0.45)
    parts = [Part(ellipsoid(bw, bw * 0.88, bh, 24, 12).transformed(t=(0, 0, bh))),
             Part(ellipsoid(hr, hr * 0.95, hr * 0.95, 24, 12).transformed(t=(0, 0, zh)))]
    for side in (-1.0, 1.0):
        parts.append(Part(ellipsoid(er, er * 0.6, er, 12, 6).transformed(t=(side * hr * 0.72, 0, zh + hr * 0.72))))
        arm = ellipsoid(0.025, 0.025, 0.065 * rng.uniform(0.8, 1.2), 12, 6)
        Ra = rotations(("x", rng.uniform(-40, 0)), ("y", side * rng.uniform(15, 40)))
        parts.append(Part(arm.transformed(R=Ra, t=(side * bw * 0.9, -0.01, bh * 1.35))))
        leg = ellipsoid(0.032, 0.05 * rng.uniform(0.85, 1.2), 0.03, 12, 6)
        parts.append(Part(leg.transformed(t=(side * bw * 0.5, -bw * 0.7, 0.03))))
        parts.append(Part(ellipsoid(hr * 0.1, hr * 0.06, hr * 0.1, 8, 4)
                          .transformed(t=(side * hr * 0.35, -hr * 0.86, zh + hr * 0.22)), "eyes"))
    parts.append(Part(ellipsoid(hr * 0.42, hr * 0.34, hr * 0.3, 16, 8).transformed(t=(0, -hr * 0.78, zh - hr * 0.2)),
                      "muzzle"))
    parts.append(Part(ellipsoid(hr * 0.13, hr * 0.08, hr * 0.09, 8, 4).transformed(t=(0, -hr * 1.1, zh - hr * 0.1)),
                      "eyes"))
    muzzle = tuple(np.clip(shade(rng, str(pick(rng, ("white", "brown", "yellow", "pink")))) * 1.1, 0, 1))
    names = pick(rng, (("teddy bear",), ("plush bear", "teddy bear"), ("stuffed toy", "teddy bear"),
                       ("toy bear", "teddy bear")))
    return Shape(parts, {"eyes": DARK, "muzzle": muzzle}, list(names), "teddy_bear")
