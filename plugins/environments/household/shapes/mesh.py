"""The triangle mesh of a generated object: parts, their measures, the texture atlas and the OBJ writer.

A :class:`TriMesh` holds per-vertex positions, texture coordinates and normals and triangles wound
counter-clockwise seen from outside (so the normal of ``(b - a) × (c - a)`` points out). Vertices are
duplicated where the texture or the shading has a seam; :func:`welded` merges them by position, which is
what :func:`is_closed` and the measures look at. A :class:`Part` is one closed piece with the texture
*slot* it wears: ``main`` (the object's own texture, its UVs spanning ``[0, 1]²``) or the name of a flat
swatch (a plant's leaves, a bottle's cap, a book's pages). :func:`assemble` maps every part's UVs into one
atlas image: the main texture above, a strip of swatches along its bottom (:data:`STRIP`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: share of the atlas's height (its bottom rows, OBJ v near 0) that holds the swatches
STRIP = 0.125
#: the main texture starts a little above the strip, so mip-mapping does not blend a swatch into it
MAIN_V0 = STRIP + 4 / 256


@dataclass
class TriMesh:
    """Vertices (N, 3) in metres, faces (F, 3) vertex indices, uv (N, 2), normals (N, 3) unit vectors."""

    vertices: np.ndarray
    faces: np.ndarray
    uv: np.ndarray
    normals: np.ndarray

    def transformed(self, R=None, t=(0.0, 0.0, 0.0), scale=(1.0, 1.0, 1.0)) -> TriMesh:
        """Scaled per axis, then rotated by ``R`` and moved by ``t`` (normals follow; a mirror keeps winding)."""
        s = np.asarray(scale, dtype=np.float64) * np.ones(3)
        R = np.eye(3) if R is None else np.asarray(R, dtype=np.float64)
        v = (self.vertices * s) @ R.T + np.asarray(t, dtype=np.float64)
        n = (self.normals / s) @ R.T
        f = self.faces if np.prod(s) * np.linalg.det(R) > 0 else self.faces[:, ::-1]
        return TriMesh(v, f.copy(), self.uv.copy(), _unit(n))


@dataclass
class Part:
    """One closed piece of an object and the texture slot it wears (``main`` or a swatch name).

    ``main_where``: for a swatch part, the vertices that wear the main texture instead (a book's page
    block: its sides are paper, its top and bottom, hidden under the boards, the cover's), so that hidden
    faces do not weigh the measured colours towards a swatch.
    """

    mesh: TriMesh
    slot: str = "main"
    main_where: np.ndarray | None = None

    def moved(self, R=None, t=(0.0, 0.0, 0.0), scale=(1.0, 1.0, 1.0)) -> Part:
        """The part transformed (:meth:`TriMesh.transformed`), its slot kept."""
        return Part(self.mesh.transformed(R, t, scale), self.slot, self.main_where)


@dataclass
class Shape:
    """A generated object before texturing: its parts, the swatches' RGB (the strip's cells, in order),
    the names expressions may call it (most specific first) and its family (``category/variant``)."""

    parts: list[Part]
    swatches: dict[str, tuple[float, float, float]]
    names: list[str]
    family: str


def _unit(n: np.ndarray) -> np.ndarray:
    return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Area-weighted face normals summed at each vertex index (seams duplicated by index stay sharp)."""
    tri = vertices[faces]
    fn = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n = np.zeros_like(vertices)
    for k in range(3):
        np.add.at(n, faces[:, k], fn)
    return _unit(n)


def make_mesh(vertices, faces, uv) -> TriMesh:
    """A mesh of the vertices that faces use (a pole's unused seam copy dropped), normals from the faces."""
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    used = np.zeros(len(v), dtype=bool)
    used[f.ravel()] = True
    new = np.cumsum(used) - 1
    v, f = v[used], new[f]
    return TriMesh(v, f, np.asarray(uv, dtype=np.float64)[used], vertex_normals(v, f))


def merge(meshes: list[TriMesh]) -> TriMesh:
    """One mesh holding every triangle of ``meshes`` (indices offset, nothing welded)."""
    off = np.cumsum([0] + [len(m.vertices) for m in meshes[:-1]])
    return TriMesh(np.concatenate([m.vertices for m in meshes]),
                   np.concatenate([m.faces + o for m, o in zip(meshes, off)]),
                   np.concatenate([m.uv for m in meshes]), np.concatenate([m.normals for m in meshes]))


# ---------------------------------------------------------------- measures
def volume(m: TriMesh) -> float:
    """Signed volume by the divergence theorem: Σ a · (b × c) / 6 over the triangles (> 0: faces point out)."""
    a, b, c = (m.vertices[m.faces[:, k]] for k in range(3))
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def area(m: TriMesh) -> float:
    tri = m.vertices[m.faces]
    return float(0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1).sum())


def welded(m: TriMesh, tol: float = 1e-9) -> tuple[np.ndarray, np.ndarray]:
    """(positions, faces) with vertices at the same place (within ``tol``) merged; degenerate faces dropped."""
    key = np.round(m.vertices / tol).astype(np.int64)
    pos, inv = np.unique(key, axis=0, return_inverse=True)
    f = inv.reshape(-1)[m.faces]
    keep = (f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2])
    return pos * tol, f[keep]


def is_closed(m: TriMesh) -> bool:
    """Whether the welded surface is closed and consistently wound: each directed edge once, its reverse once."""
    _, f = welded(m)
    e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    d, counts = np.unique(e, axis=0, return_counts=True)
    if (counts != 1).any():
        return False
    fwd = {tuple(x) for x in d.tolist()}
    return all((b, a) in fwd for a, b in fwd)


# ---------------------------------------------------------------- the atlas and the file
def atlas_uv(part: Part, swatches: list[str]) -> np.ndarray:
    """The part's texture coordinates in the atlas: the main region, or the centre of its swatch's cell."""
    main = part.mesh.uv.copy()
    main[:, 1] = MAIN_V0 + np.clip(main[:, 1], 0.0, 1.0) * (1.0 - MAIN_V0)
    if part.slot == "main":
        return main
    k = swatches.index(part.slot)
    uv = np.tile([(k + 0.5) / len(swatches), STRIP / 2], (len(part.mesh.uv), 1))
    if part.main_where is not None:
        uv[part.main_where] = main[part.main_where]
    return uv


def assemble(parts: list[Part], swatches: list[str]) -> TriMesh:
    """One mesh of every part with atlas UVs (``swatches``: the strip's cells, in order)."""
    meshes = [TriMesh(p.mesh.vertices, p.mesh.faces, atlas_uv(p, swatches), p.mesh.normals) for p in parts]
    return merge(meshes)


def obj_text(m: TriMesh, name: str = "object") -> str:
    """The Wavefront OBJ of a mesh (fixed precision: the same mesh gives the same bytes)."""
    out = [f"# {name}: generated by lcom_plugins.environments.household.shapes", f"o {name}"]
    # + 0.0 turns a rounded -0.0 into 0.0, so the text never depends on the sign of a zero
    out += [f"v {x:.5f} {y:.5f} {z:.5f}" for x, y, z in (np.round(m.vertices, 5) + 0.0).tolist()]
    out += [f"vt {u:.4f} {v:.4f}" for u, v in (np.round(m.uv, 4) + 0.0).tolist()]
    out += [f"vn {x:.3f} {y:.3f} {z:.3f}" for x, y, z in (np.round(m.normals, 3) + 0.0).tolist()]
    out += [f"f {a}/{a}/{a} {b}/{b}/{b} {c}/{c}/{c}" for a, b, c in (m.faces + 1).tolist()]
    return "\n".join(out) + "\n"


def write_obj(path: str, m: TriMesh, name: str = "object") -> None:
    with open(path, "w", encoding="ascii", newline="\n") as f:
        f.write(obj_text(m, name))


def extent(parts: list[Part]) -> tuple[np.ndarray, np.ndarray]:
    """(low corner, high corner) of every part's vertices."""
    v = np.concatenate([p.mesh.vertices for p in parts])
    return v.min(0), v.max(0)


def rescaled(parts: list[Part], longest: float) -> list[Part]:
    """The parts scaled uniformly so that the longest side of their bounding box is ``longest`` metres,
    with the footprint centred on the origin and the base at z = 0."""
    lo, hi = extent(parts)
    s = longest / float((hi - lo).max())
    t = -s * np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, lo[2]])
    return [p.moved(t=t, scale=(s, s, s)) for p in parts]
