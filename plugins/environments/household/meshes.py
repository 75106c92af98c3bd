"""Reading a third-party object (a MuJoCo XML or an OBJ with its texture) into visual parts.

:func:`read_asset` compiles the file with MuJoCo and returns a :class:`RawAsset`:
its *visual* geoms (mesh or primitive) as :class:`RawPart` frames in the
asset's root frame, every visual vertex in that frame, and colour samples
drawn uniformly over the visible surface (area-weighted) from the texture
through the mesh's texture coordinates, times the material colour. The
catalogue (:mod:`.assets`) turns that into an upright, real-sized entry.

Frames. MuJoCo re-centres a mesh at its inertial frame when it compiles it
and moves the geom's frame to match (compiled ``geom_pos = pos + R·mesh_pos``,
``geom_quat = quat·mesh_quat``). A part records the *authored* frame
(compiled frame ∘ mesh frame⁻¹), so a model that names the same mesh file at
the same scale in that frame draws it in the same place: the compiler applies
the same re-centring again.

Which geoms are visual: those that collide with nothing (``contype = 0`` and
``conaffinity = 0``, the convention of robosuite/LIBERO files) when there are
any, else every geom; geoms with alpha < 0.5 and no material (collision
stand-ins) never.
"""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass, field

import numpy as np

#: colour samples drawn per asset (spread over the parts by surface area)
N_COLOUR_SAMPLES = 20000


class AssetReadError(ValueError):
    """A file that is not a readable object (names the file and what is wrong)."""


@dataclass
class RawPart:
    """One visual geom in the asset's root frame (authored frame, before the catalogue's normalisation)."""

    type: str  # "mesh" or a MuJoCo primitive type (box, sphere, cylinder, capsule, ellipsoid)
    pos: np.ndarray  # (3,)
    quat: np.ndarray  # (4,) w x y z
    mesh_file: str = ""  # absolute path
    mesh_scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    size: tuple[float, ...] = ()  # primitive size (MJCF)
    texture_file: str = ""  # absolute path; "" for none
    texrepeat: tuple[float, float] = (1.0, 1.0)
    rgba: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)


@dataclass
class RawAsset:
    path: str
    parts: list[RawPart]
    vertices: np.ndarray  # (N, 3) every visual vertex, asset root frame
    colours: np.ndarray  # (M, 3) RGB in [0, 1], area-weighted surface samples
    notes: list[str] = field(default_factory=list)


# ---------------------------------------------------------------- quaternions (w, x, y, z)
def quat_mul(a, b) -> np.ndarray:
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array([aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw])


def quat_conj(q) -> np.ndarray:
    return np.array([q[0], -q[1], -q[2], -q[3]])


def quat_to_mat(q) -> np.ndarray:
    w, x, y, z = np.asarray(q, dtype=float) / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def mat_to_quat(R) -> np.ndarray:
    import mujoco

    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.asarray(R, dtype=float).ravel())
    return q


# ---------------------------------------------------------------- reading
def _obj_wrapper(obj: str, texture: str | None, rgba) -> str:
    """A one-geom MJCF for a bare OBJ (+ PNG texture), so OBJ files take the same path as XML ones."""
    tex = (f'<texture name="t" type="2d" file="{os.path.abspath(texture)}"/>'
           f'<material name="m" texture="t" rgba="{" ".join(map(str, rgba))}"/>' if texture else
           f'<material name="m" rgba="{" ".join(map(str, rgba))}"/>')
    return (f'<mujoco><asset><mesh name="v" file="{os.path.abspath(obj)}"/>{tex}</asset><worldbody><body>'
            '<geom type="mesh" mesh="v" material="m" contype="0" conaffinity="0" group="1"/></body></worldbody></mujoco>')


def _resolve(spec, base: str, f: str, sub: str) -> str:
    if not f:
        return ""
    if os.path.isabs(f):
        return f
    return os.path.normpath(os.path.join(base, sub or "", f))


def read_asset(path: str, texture: str | None = None, rgba=(1.0, 1.0, 1.0, 1.0), seed: int = 0) -> RawAsset:
    """Read a MuJoCo XML object or an OBJ mesh (with an optional PNG ``texture``) into visual parts.

    ``seed`` fixes the colour samples (the catalogue's measured colours are reproducible).
    """
    from .mujoco_gl import import_mujoco

    mj = import_mujoco()
    if not os.path.isfile(path):
        raise AssetReadError(f"{path}: no such file")
    ext = os.path.splitext(path)[1].lower()
    try:
        if ext == ".obj":
            if texture is not None and not os.path.isfile(texture):
                raise AssetReadError(f"{texture}: no such texture file")
            spec = mj.MjSpec.from_string(_obj_wrapper(path, texture, rgba))
            base = os.path.dirname(os.path.abspath(path))
        elif ext == ".xml":
            spec = mj.MjSpec.from_file(path)
            base = spec.modelfiledir or os.path.dirname(os.path.abspath(path))
        else:
            raise AssetReadError(f"{path}: an object is a MuJoCo .xml or an .obj mesh (got {ext or 'no extension'})")
        model = spec.compile()
    except AssetReadError:
        raise
    except Exception as e:  # noqa: BLE001 - MuJoCo's parse/compile errors are ValueError or FatalError
        raise AssetReadError(f"{path}: MuJoCo cannot load it ({str(e).splitlines()[0]})") from None
    data = mj.MjData(model)
    mj.mj_forward(model, data)
    geoms = list(spec.geoms)
    if len(geoms) != model.ngeom:  # pragma: no cover - the spec and its compiled model list the same geoms
        raise AssetReadError(f"{path}: geom lists of the spec and the model differ")

    def visual_candidates(strict: bool) -> list[int]:
        out = []
        for gi in range(model.ngeom):
            noncolliding = model.geom_contype[gi] == 0 and model.geom_conaffinity[gi] == 0
            if strict and not noncolliding:
                continue
            if model.geom_matid[gi] < 0 and model.geom_rgba[gi][3] < 0.5:
                continue
            out.append(gi)
        return out

    vis = visual_candidates(True) or visual_candidates(False)
    if not vis:
        raise AssetReadError(f"{path}: no visual geom (every geom is transparent)")
    names = {
        "mesh": mj.mjtGeom.mjGEOM_MESH, "box": mj.mjtGeom.mjGEOM_BOX, "sphere": mj.mjtGeom.mjGEOM_SPHERE,
        "cylinder": mj.mjtGeom.mjGEOM_CYLINDER, "capsule": mj.mjtGeom.mjGEOM_CAPSULE,
        "ellipsoid": mj.mjtGeom.mjGEOM_ELLIPSOID,
    }
    type_name = {int(v): k for k, v in names.items()}
    rng = np.random.default_rng(seed)
    parts: list[RawPart] = []
    verts_all = []
    samples = []  # (area, rgb samples)
    tex_rgb = int(mj.mjtTextureRole.mjTEXROLE_RGB)
    for gi in vis:
        gtype = int(model.geom_type[gi])
        if gtype not in type_name:
            continue  # planes, heightfields, SDFs: not part of an object's look
        tname = type_name[gtype]
        R = data.geom_xmat[gi].reshape(3, 3).copy()
        p = data.geom_xpos[gi].copy()
        matid = int(model.geom_matid[gi])
        rgba_g = tuple(float(c) for c in (model.mat_rgba[matid] if matid >= 0 else model.geom_rgba[gi]))
        texid = int(model.mat_texid[matid][tex_rgb]) if matid >= 0 else -1
        texfile = ""
        texrep = (1.0, 1.0)
        if texid >= 0:
            tspec = spec.textures[texid]
            texfile = _resolve(spec, base, tspec.file, spec.texturedir)
            texrep = tuple(float(v) for v in model.mat_texrepeat[matid])
        if tname == "mesh":
            mid = int(model.geom_dataid[gi])
            mesh = spec.meshes[mid]
            mfile = _resolve(spec, base, mesh.file, spec.meshdir)
            # authored frame = compiled frame ∘ (mesh frame)^-1
            Rm = quat_to_mat(model.mesh_quat[mid])
            R_auth = R @ Rm.T
            p_auth = p - R_auth @ model.mesh_pos[mid]
            part = RawPart("mesh", p_auth, mat_to_quat(R_auth), mesh_file=mfile,
                           mesh_scale=tuple(float(v) for v in mesh.scale), texture_file=texfile, texrepeat=texrep,
                           rgba=rgba_g)
            va, vn = model.mesh_vertadr[mid], model.mesh_vertnum[mid]
            v = model.mesh_vert[va:va + vn].astype(np.float64) @ R.T + p
            fa, fn = model.mesh_faceadr[mid], model.mesh_facenum[mid]
            faces = model.mesh_face[fa:fa + fn]
            tri = v[faces]
            area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
            tc = None
            if texid >= 0 and model.mesh_texcoordnum[mid] > 0:
                ta = model.mesh_texcoordadr[mid]
                tc = model.mesh_texcoord[ta:ta + model.mesh_texcoordnum[mid]][model.mesh_facetexcoord[fa:fa + fn]]
            samples.append((float(area.sum()), (area, tc, texid, rgba_g, texrep)))
            verts_all.append(v)
        else:
            size = tuple(float(s) for s in model.geom_size[gi][: {"sphere": 1, "cylinder": 2, "capsule": 2}.get(tname, 3)])
            part = RawPart(tname, p, mat_to_quat(R), size=size, texture_file=texfile, texrepeat=texrep, rgba=rgba_g)
            hs = np.array([size[0]] * 3 if tname == "sphere" else
                          [size[0], size[0], size[1] + (size[0] if tname == "capsule" else 0)]
                          if tname in ("cylinder", "capsule") else list(size))
            corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * hs
            v = corners @ R.T + p
            verts_all.append(v)
            # a primitive's colour is its material's (its texture is sampled as a whole)
            samples.append((float(np.prod(2 * hs[:2]) + 2 * hs[2] * (hs[0] + hs[1])), (None, None, texid, rgba_g,
                                                                                         texrep)))
        parts.append(part)
    if not parts:
        raise AssetReadError(f"{path}: no mesh or primitive visual geom")
    colours = _colour_samples(model, samples, rng)
    return RawAsset(path=os.path.abspath(path), parts=parts, vertices=np.concatenate(verts_all), colours=colours)


def _texture(model, texid: int) -> np.ndarray:
    """The texture's pixels, (H, W, 3) floats in [0, 1], row 0 = MuJoCo's v = 0 row."""
    h, w, nc = int(model.tex_height[texid]), int(model.tex_width[texid]), int(model.tex_nchannel[texid])
    a = int(model.tex_adr[texid])
    img = model.tex_data[a:a + h * w * nc].reshape(h, w, nc)[..., :3]
    return img.astype(np.float64) / 255.0


def _colour_samples(model, samples, rng: np.random.Generator) -> np.ndarray:
    """Area-weighted surface colours: texture at barycentric points of random faces × material RGB."""
    total = sum(a for a, _ in samples) or 1.0
    out = []
    for area_total, (area, tc, texid, rgba, texrep) in samples:
        k = max(1, int(round(N_COLOUR_SAMPLES * area_total / total)))
        base = np.asarray(rgba[:3], dtype=np.float64)
        if texid < 0:
            out.append(np.tile(base, (k, 1)))
            continue
        img = _texture(model, texid)
        H, W = img.shape[:2]
        if tc is None or area is None or area.sum() <= 0:
            out.append(img.reshape(-1, 3)[rng.integers(0, H * W, k)] * base)
            continue
        f = rng.choice(len(area), size=k, p=area / area.sum())
        r1, r2 = rng.random(k), rng.random(k)
        s = np.sqrt(r1)
        bary = np.stack([1 - s, s * (1 - r2), s * r2], axis=1)
        uv = (tc[f] * bary[:, :, None]).sum(axis=1) * np.asarray(texrep)
        # MuJoCo stores v flipped against the image rows at load (OBJ v = 0 is the image's bottom row)
        x = np.clip((np.mod(uv[:, 0], 1.0) * W).astype(int), 0, W - 1)
        y = np.clip((np.mod(uv[:, 1], 1.0) * H).astype(int), 0, H - 1)
        out.append(img[y, x] * base)
    return np.concatenate(out)


def write_temp_mjcf(xml: str) -> str:
    """Write an MJCF string to a temporary file (for models whose paths are absolute)."""
    fd, p = tempfile.mkstemp(suffix=".xml")
    with os.fdopen(fd, "w") as f:
        f.write(xml)
    return p
