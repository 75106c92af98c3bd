"""Closed surfaces the shape families are built from: lofted and revolved profiles, boxes, swept tubes.

A *profile* is a polyline of ``(r, z)`` points in a half plane, swept about the z axis. It runs from the
axis (the bottom's centre) outwards, up and back to the axis for a closed solid, or, for an open vessel
(:func:`vessel`), up the outer wall, over the rim and down the inner wall to the inner bottom's centre at
the wall's thickness; either way the surface is closed and, traversed that way, its faces point out. The
profile is split at sharp turns into pieces whose rings share no vertices, so a can's edge shades sharp
and a bowl's curve smooth. :func:`loft` sweeps a profile round any star-shaped cross-section (a circle is
:func:`revolve`; a rounded square makes pillows and soap bars). Texture coordinates: u round the axis,
v along the profile by arc length (the label of a bottle runs up its side).
"""

from __future__ import annotations

import numpy as np

from .mesh import TriMesh, make_mesh

#: a turn of the profile sharper than this (degrees) starts a new piece (a sharp edge)
SHARP_DEG = 35.0


def rotation(axis: str, deg: float) -> np.ndarray:
    """The rotation by ``deg`` degrees about the x, y or z axis."""
    a = np.radians(deg)
    c, s = np.cos(a), np.sin(a)
    i, j = {"x": (1, 2), "y": (2, 0), "z": (0, 1)}[axis]
    R = np.eye(3)
    R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
    return R


def rotations(*turns: tuple[str, float]) -> np.ndarray:
    """The product of rotations applied in the order given (the first turn first)."""
    R = np.eye(3)
    for axis, deg in turns:
        R = rotation(axis, deg) @ R
    return R


def circle_ring(n: int) -> np.ndarray:
    """(n + 1, 2) unit circle, counter-clockwise seen from +z, the first point repeated last (the u seam)."""
    t = 2 * np.pi * np.arange(n + 1) / n
    c = np.stack([np.cos(t), np.sin(t)], 1)
    c[-1] = c[0]  # exactly: the seam's vertices weld
    return c


def superellipse_ring(n: int, p: float) -> np.ndarray:
    """A rounded square |x|^p + |y|^p = 1 (p = 2: the circle; larger: squarer), as :func:`circle_ring`."""
    c = circle_ring(n)
    return np.sign(c) * np.abs(c) ** (2.0 / p)


def split_pieces(points: np.ndarray, sharp_deg: float = SHARP_DEG) -> list[np.ndarray]:
    """The profile cut at every turn sharper than ``sharp_deg`` (neighbouring pieces share the corner point)."""
    p = np.asarray(points, dtype=np.float64)
    cuts = [0]
    for i in range(1, len(p) - 1):
        a, b = p[i] - p[i - 1], p[i + 1] - p[i]
        cos = float(a @ b) / max(float(np.linalg.norm(a) * np.linalg.norm(b)), 1e-15)
        if np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))) > sharp_deg:
            cuts.append(i)
    cuts.append(len(p) - 1)
    return [p[a:b + 1] for a, b in zip(cuts[:-1], cuts[1:])]


def loft(profile, ring: np.ndarray, sx: float = 1.0, sy: float = 1.0, sharp_deg: float = SHARP_DEG) -> TriMesh:
    """The surface swept by ``profile`` (``(r, z)`` points) round the cross-section ``ring`` scaled by
    ``(sx, sy)``: vertex ``(r·sx·ring_x, r·sy·ring_y, z)``. Points with ``r = 0`` are poles (triangle fans)."""
    pieces = split_pieces(profile, sharp_deg)
    seg = np.concatenate([np.linalg.norm(np.diff(q, axis=0), axis=1) for q in pieces])
    total = max(float(seg.sum()), 1e-12)
    n = len(ring) - 1
    u = np.arange(n + 1) / n
    verts, faces, uvs = [], [], []
    base, s0 = 0, 0.0
    for q in pieces:
        s = s0 + np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(q, axis=0), axis=1))])
        s0 = float(s[-1])
        k = len(q)
        verts.append(np.stack([np.outer(q[:, 0], ring[:, 0] * sx), np.outer(q[:, 0], ring[:, 1] * sy),
                               np.repeat(q[:, 1:2], n + 1, 1)], -1).reshape(-1, 3))
        uvs.append(np.stack([np.tile(u, k), np.repeat(s / total, n + 1)], 1))
        idx = base + np.arange(k * (n + 1)).reshape(k, n + 1)
        for i in range(k - 1):
            a, b, c, d = idx[i, :-1], idx[i, 1:], idx[i + 1, 1:], idx[i + 1, :-1]
            if q[i, 0] <= 1e-12:  # a pole: the ring at i is one point
                faces.append(np.stack([a, c, d], 1))
            elif q[i + 1, 0] <= 1e-12:
                faces.append(np.stack([a, b, d], 1))
            else:
                faces.append(np.stack([a, b, c], 1))
                faces.append(np.stack([a, c, d], 1))
        base += k * (n + 1)
    return make_mesh(np.concatenate(verts), np.concatenate(faces), np.concatenate(uvs))


def revolve(profile, n: int = 32, sharp_deg: float = SHARP_DEG) -> TriMesh:
    """The profile swept about the z axis (``n`` segments round)."""
    return loft(profile, circle_ring(n), sharp_deg=sharp_deg)


def solid(rz: np.ndarray) -> np.ndarray:
    """A closed profile: the axis at the bottom, the ``(r, z)`` points (bottom to top), the axis at the top."""
    rz = np.asarray(rz, dtype=np.float64)
    return np.concatenate([[[0.0, rz[0, 1]]], rz, [[0.0, rz[-1, 1]]]])


def vessel(outer: np.ndarray, wall: float, floor: float | None = None) -> np.ndarray:
    """The profile of an open vessel: ``outer`` runs from the bottom's edge (at z = 0) up to the rim; the inner
    wall is the outer offset inwards by ``wall`` (along the profile's normal), down to a floor ``floor`` thick."""
    outer = np.asarray(outer, dtype=np.float64)
    floor = wall if floor is None else floor
    t = np.gradient(outer, axis=0)
    t /= np.maximum(np.linalg.norm(t, axis=1, keepdims=True), 1e-12)
    inward = np.stack([-t[:, 1], t[:, 0]], 1)  # the tangent turned left: towards the axis for an upward wall
    inner = outer + wall * inward
    inner = inner[(inner[:, 1] > floor + 1e-6) & (inner[:, 0] > 1e-6)]
    rim = np.array([[outer[-1, 0] - wall, outer[-1, 1]]])
    inner = np.concatenate([rim, inner[::-1][1:]]) if len(inner) > 1 else rim
    r_floor = float(np.interp(floor, inner[::-1, 1], inner[::-1, 0])) if len(inner) > 1 else inner[-1, 0]
    return np.concatenate([[[0.0, 0.0]], outer, inner, [[r_floor, floor], [0.0, floor]]])


def torus_profile(r: float, z: float, a: float, k: int = 12) -> np.ndarray:
    """A closed loop of radius ``a`` about ``(r, z)`` (counter-clockwise: faces out when revolved)."""
    t = -np.pi / 2 + 2 * np.pi * np.arange(k + 1) / k
    return np.stack([r + a * np.cos(t), z + a * np.sin(t)], 1)


def ellipsoid(a: float, b: float, c: float, n: int = 24, k: int = 14) -> TriMesh:
    """An ellipsoid of semi-axes (a, b, c) centred on the origin (a UV sphere scaled)."""
    phi = np.linspace(0.0, np.pi, k + 1)
    m = loft(np.stack([np.sin(phi), -np.cos(phi)], 1), circle_ring(n), sharp_deg=179.0)
    return m.transformed(scale=(a, b, c))


def superellipsoid(a: float, b: float, c: float, p_xy: float, p_z: float, n: int = 32, k: int = 16) -> TriMesh:
    """A rounded block |x/a|^p_xy + |y/b|^p_xy ≤ (1 - |z/c|^p_z)^(p_xy/p_z) (pillows, soap, remotes, soles)."""
    phi = np.linspace(0.0, np.pi, k + 1)
    s, co = np.sin(phi), np.cos(phi)
    prof = np.stack([np.abs(s) ** (2.0 / p_z), -np.sign(co) * np.abs(co) ** (2.0 / p_z)], 1)
    prof[0, 0] = prof[-1, 0] = 0.0
    return loft(prof, superellipse_ring(n, p_xy), sharp_deg=179.0).transformed(scale=(a, b, c))


def dome(a: float, b: float, c: float, p_xy: float, p_z: float, n: int = 32, k: int = 10) -> TriMesh:
    """The upper half of :func:`superellipsoid` closed by a flat base on z = 0 (a shoe's upper, a heel)."""
    phi = np.linspace(0.0, np.pi / 2, k + 1)
    s, co = np.sin(phi), np.cos(phi)
    prof = np.stack([np.abs(co) ** (2.0 / p_z), np.abs(s) ** (2.0 / p_z)], 1)
    prof[-1, 0] = 0.0
    return loft(np.concatenate([[[0.0, 0.0]], prof]), superellipse_ring(n, p_xy)).transformed(scale=(a, b, c))


def box(sx: float, sy: float, sz: float) -> TriMesh:
    """A box centred on the origin; the four sides wrap the texture once round (u by perimeter, v up), the top
    and the bottom each show the whole texture."""
    h = np.array([sx, sy, sz]) / 2
    corners = [(-1, -1), (1, -1), (1, 1), (-1, 1), (-1, -1)]
    per = 2 * (sx + sy)
    verts, uvs, faces, u0 = [], [], [], 0.0
    for (x0, y0), (x1, y1) in zip(corners[:-1], corners[1:]):
        w = abs(x1 - x0) * h[0] + abs(y1 - y0) * h[1]
        q = [(x0, y0, -1), (x1, y1, -1), (x1, y1, 1), (x0, y0, 1)]
        verts += [np.array(c) * h for c in q]
        uvs += [(u0, 0), (u0 + w / per, 0), (u0 + w / per, 1), (u0, 1)]
        u0 += w / per
    for z, order in ((1, [(-1, -1), (1, -1), (1, 1), (-1, 1)]), (-1, [(-1, 1), (1, 1), (1, -1), (-1, -1)])):
        verts += [np.array([x, y, z]) * h for x, y in order]
        uvs += [((x + 1) / 2, (y + 1) / 2) for x, y in order]
    for f in range(6):
        b = 4 * f
        faces += [(b, b + 1, b + 2), (b, b + 2, b + 3)]
    return make_mesh(np.array(verts), faces, uvs)


def frames(path: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Tangents and two normals (N × B = T) along a polyline, carried by parallel transport (no twist)."""
    t = np.gradient(path, axis=0)
    t /= np.maximum(np.linalg.norm(t, axis=1, keepdims=True), 1e-12)
    helper = np.array([0.0, 0.0, 1.0]) if abs(t[0, 2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    nrm = [np.cross(helper, t[0])]
    nrm[0] /= np.linalg.norm(nrm[0])
    for i in range(1, len(path)):
        v = nrm[-1] - (nrm[-1] @ t[i]) * t[i]
        nrm.append(v / max(np.linalg.norm(v), 1e-12))
    nrm = np.array(nrm)
    return t, nrm, np.cross(t, nrm)


def tube(path, radius, n: int = 12, sy: float = 1.0) -> TriMesh:
    """A tube swept along ``path`` ((k, 3) points) with a radius per point (or one), capped at both ends;
    ``sy`` flattens its cross-section (a handle's oval, a leaf's stalk)."""
    path = np.asarray(path, dtype=np.float64)
    k = len(path)
    r = np.broadcast_to(np.asarray(radius, dtype=np.float64), (k,))
    t, nrm, bi = frames(path)
    ring = circle_ring(n)
    rings = (path[:, None, :] + r[:, None, None] * (ring[None, :, 0:1] * nrm[:, None, :]
                                                      + sy * ring[None, :, 1:2] * bi[:, None, :]))
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
    v = s / max(s[-1], 1e-12)
    verts = np.concatenate([rings.reshape(-1, 3), path[[0, -1]]])
    uv = np.concatenate([np.stack([np.tile(np.arange(n + 1) / n, k), np.repeat(v, n + 1)], 1), [[0.5, 0], [0.5, 1]]])
    idx = np.arange(k * (n + 1)).reshape(k, n + 1)
    a, b, c, d = idx[:-1, :-1], idx[:-1, 1:], idx[1:, 1:], idx[1:, :-1]
    faces = [np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)]
    c0, c1 = k * (n + 1), k * (n + 1) + 1
    faces.append(np.stack([np.full(n, c0), idx[0, 1:], idx[0, :-1]], 1))
    faces.append(np.stack([np.full(n, c1), idx[-1, :-1], idx[-1, 1:]], 1))
    return make_mesh(verts, np.concatenate(faces), uv)


def arc(centre, radius: float, start_deg: float, end_deg: float, plane: str = "xz", k: int = 16) -> np.ndarray:
    """Points of a circular arc in the ``xz``, ``yz`` or ``xy`` plane through ``centre``."""
    t = np.radians(np.linspace(start_deg, end_deg, k))
    c = np.asarray(centre, dtype=np.float64)
    i, j = {"xz": (0, 2), "yz": (1, 2), "xy": (0, 1)}[plane]
    p = np.tile(c, (k, 1))
    p[:, i] += radius * np.cos(t)
    p[:, j] += radius * np.sin(t)
    return p


def cylinder(r: float, h: float, n: int = 24) -> TriMesh:
    """A closed cylinder standing on z = 0."""
    return revolve(solid(np.array([[r, 0.0], [r, h]])), n)
