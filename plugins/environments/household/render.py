"""MJCF building and offscreen RGB-D + segmentation rendering with MuJoCo.

:func:`build_mjcf` turns a :class:`~.scene.Scene` into an MJCF string
(deterministically: the same scene gives the same XML, byte for byte).
:class:`SceneRenderer` compiles it and renders frames from a camera pose
``T_world_cam`` (OpenCV convention, :mod:`lcom.model.camera`).

Conventions that the tests pin down:

* The MuJoCo camera sits exactly at ``T_world_cam``. MuJoCo cameras look along
  their −z axis with +y up; OpenCV cameras look along +z with +y down, so
  ``R_mujoco = R_opencv · diag(1, −1, −1)``.
* ``fovy`` is :attr:`lcom.model.camera.Intrinsics.vfov_deg` of the intrinsics built
  from the horizontal FOV, so ``K`` describes the rendered pixels (square
  pixels, principal point ``((W−1)/2, (H−1)/2)``).
* Depth is metric z-depth (distance along the optical axis), linearised from
  MuJoCo's reversed-Z depth buffer; 0 where nothing was hit.
* Segmentation holds instance ids: ``i`` for ``scene.objects[i]``,
  ``FURNITURE_ID_BASE + j`` for ``scene.furniture[j]``, −1 for walls, floor
  and background.

The GL backend is chosen by ``MUJOCO_GL`` (default ``egl`` here); a missing
backend raises :class:`RenderBackendError` saying what to install or set.
Shadows are off (``shadowsize=0``): they cost ~10× the frame time.
"""

from __future__ import annotations

import math
import os

import numpy as np

from lcom.api import Intrinsics

from . import assets as cat_lib
from . import objects as lib
from .meshes import quat_to_mat
from .mujoco_gl import _HELP, RenderBackendError, import_mujoco, make_gl_context
from .scene import FURNITURE_KINDS, Furniture, Scene
from .texcache import texture_file
from .world import TEXTURE_METRES, image_path

FURNITURE_ID_BASE = 1000
ZNEAR, ZFAR = 0.02, 60.0  # metres (the model's extent is fixed at 1)


# ---------------------------------------------------------------- MJCF
def _f(v: float) -> str:
    return repr(round(float(v), 6))


def _v(vals) -> str:
    return " ".join(_f(v) for v in vals)


def _merge_wall_cells(cells: np.ndarray) -> list[tuple[int, int, int, int]]:
    """Cover the WALL cells with few rectangles (x0, y0, x1, y1 inclusive): row runs merged downwards."""
    H, W = cells.shape
    wall = cells == 2
    open_rects: dict[tuple[int, int], list[int]] = {}
    out = []
    for y in range(H):
        runs = []
        x = 0
        while x < W:
            if wall[y, x]:
                s = x
                while x < W and wall[y, x]:
                    x += 1
                runs.append((s, x - 1))
            else:
                x += 1
        nxt = {}
        for r in runs:
            if r in open_rects:
                nxt[r] = open_rects.pop(r)
                nxt[r][3] = y
            else:
                nxt[r] = [r[0], y, r[1], y]
        out.extend(tuple(v) for v in open_rects.values())
        open_rects = nxt
    out.extend(tuple(v) for v in open_rects.values())
    return sorted(out)


_YAW_OF_FACING = {0: 0.0, 1: -90.0, 2: 180.0, 3: 90.0}
#: a textured piece's material shades: its colour's geoms, their darker and lighter parts (_furniture_geoms)
_SHADES = {"": 1.0, "d": 0.6, "l": 1.0}


def _shades_of(f: Furniture) -> dict[tuple, str]:
    """Which of a piece's geom colours take its texture (body, dark, light parts); metal and black stay."""
    c = tuple(f.rgb)
    return {c: "", tuple(0.6 * v for v in c): "d", tuple(min(1.0, 0.3 + 0.8 * v) for v in c): "l"}


def _furniture_geoms(f: Furniture, res: float) -> list[tuple[str, tuple, tuple, tuple, tuple]]:
    """Primitive geoms of a furniture piece in its local frame (x along its width, +y its front).

    Returns (type, size, pos, rgb, euler) tuples; everything stays inside the footprint.
    """
    kind = FURNITURE_KINDS[f.kind]
    a, b = kind.size
    W, D, h = a * res - 0.02, b * res - 0.02, kind.height
    c = tuple(f.rgb)
    dark = tuple(0.6 * v for v in c)
    light = tuple(min(1.0, 0.3 + 0.8 * v) for v in c)
    metal = (0.7, 0.7, 0.72)
    blk = (0.05, 0.05, 0.06)
    g: list = []

    def box(sx, sy, sz, x, y, z0, rgb, euler=(0, 0, 0)):
        g.append(("box", (sx / 2, sy / 2, sz / 2), (x, y, z0 + sz / 2), rgb, euler))

    if f.kind in ("table", "coffee_table", "desk"):
        box(W, D, 0.04, 0, 0, h - 0.04, c)
        for sx in (-1, 1):
            for sy in (-1, 1):
                box(0.05, 0.05, h - 0.04, sx * (W / 2 - 0.04), sy * (D / 2 - 0.04), 0, dark)
        if f.kind == "desk":
            box(0.4, D - 0.1, 0.2, W / 2 - 0.25, 0, h - 0.25, dark)
    elif f.kind in ("counter", "nightstand", "tv_stand"):
        box(W - 0.02, D - 0.04, h - 0.04, 0, -0.01, 0, c)
        box(W, D, 0.04, 0, 0, h - 0.04, (0.85, 0.84, 0.80) if f.kind == "counter" else dark)
        n = max(1, int(round(W / 0.5)))
        for i in range(n):  # door fronts
            x = -W / 2 + (i + 0.5) * W / n
            box(W / n - 0.04, 0.01, h - 0.14, x, D / 2 - 0.03, 0.06, light)
            box(0.08, 0.02, 0.02, x, D / 2 - 0.02, h - 0.2, metal)
        if f.kind == "tv_stand":
            tw = min(W - 0.2, 1.1)
            box(tw, 0.04, 0.6, 0, -D / 2 + 0.06, h + 0.03, blk)
            box(0.12, 0.08, 0.03, 0, -D / 2 + 0.08, h, blk)
    elif f.kind == "shelf":
        for sx in (-1, 1):
            box(0.03, D, h, sx * (W / 2 - 0.015), 0, 0, dark)
        box(W, 0.02, h, 0, -D / 2 + 0.01, 0, dark)
        for z in (0.02, h / 3, 2 * h / 3, h - 0.03):
            box(W - 0.06, D - 0.02, 0.03, 0, 0.01, z, c)
    elif f.kind == "bed":
        box(W, D, 0.3, 0, 0, 0, (0.45, 0.32, 0.2))
        box(W - 0.04, D - 0.12, 0.2, 0, 0.04, 0.3, (0.95, 0.95, 0.93))
        box(W - 0.02, D * 0.65, 0.03, 0, D / 2 - D * 0.325 - 0.01, h - 0.005, c)
        box(W, 0.08, 1.0, 0, -D / 2 + 0.04, 0, (0.45, 0.32, 0.2))
    elif f.kind == "sofa":
        box(W, D, 0.3, 0, 0, 0, dark)
        box(W - 0.3, D - 0.22, h - 0.3, 0, 0.1, 0.3, c)
        box(W, 0.2, 0.85, 0, -D / 2 + 0.1, 0, c)
        for sx in (-1, 1):
            box(0.15, D, 0.6, sx * (W / 2 - 0.075), 0, 0, c)
    elif f.kind == "sink":
        box(W - 0.02, D - 0.04, h - 0.04, 0, -0.01, 0, (0.5, 0.55, 0.6))
        box(W, D, 0.04, 0, 0, h - 0.04, c)
        g.append(("ellipsoid", (min(0.22, W / 3), 0.16, 0.01), (0, 0.02, h), (0.55, 0.6, 0.65), (0, 0, 0)))
        g.append(("cylinder", (0.015, 0.08), (0, -D / 2 + 0.08, h + 0.08), metal, (0, 0, 0)))
        g.append(("capsule", (0.012, 0.05), (0, -D / 2 + 0.13, h + 0.16), metal, (90, 0, 0)))
    elif f.kind == "bathtub":
        box(W, D, h, 0, 0, 0, c)
        box(W - 0.16, D - 0.16, 0.01, 0, 0, h - 0.005, (0.55, 0.75, 0.88))
        g.append(("cylinder", (0.02, 0.1), (-W / 2 + 0.1, 0, h + 0.1), metal, (0, 0, 0)))
    elif f.kind == "toilet":
        box(0.36, 0.3, 0.3, 0, 0.05, 0, c)
        g.append(("ellipsoid", (0.17, 0.2, 0.07), (0, 0.02, 0.36), c, (0, 0, 0)))
        box(0.42, 0.18, 0.42, 0, -D / 2 + 0.1, 0.38, c)
    elif f.kind in ("fridge", "wardrobe"):
        box(W - 0.04, D - 0.04, h, 0, 0, 0, c)
        split = 2 if f.kind == "wardrobe" else 1
        for i in range(split):
            x = -W / 2 + (i + 0.5) * W / split
            box(0.03, 0.02, h * 0.3, x + (0.4 * W / split if split > 1 else W / 3), D / 2 - 0.02, h * 0.45, metal)
        box(0.01, 0.012, h - 0.05, 0, D / 2 - 0.02, 0.02, dark)
        if f.kind == "fridge":
            box(W - 0.06, 0.012, 0.01, 0, D / 2 - 0.02, h * 0.65, dark)
    else:  # pragma: no cover - FURNITURE_KINDS and this table are kept in step by the tests
        raise ValueError(f"no geometry for furniture kind {f.kind!r}")
    return g


def _asset_xml(scene: Scene) -> tuple[list[str], dict[int, list[str]], dict[int, list[str]]]:
    """MJCF assets (meshes, textures, materials) of the scene's catalogued objects and furniture meshes,
    and the geoms of each object and each meshed furniture piece.

    Every part becomes a geom directly in the object's body ``o<i>`` (segmentation
    labels the geoms of that body only), in the part's frame scaled by the
    instance's size word; a mesh shared by several instances of one size is loaded once.
    A furniture mesh is stretched per axis to the piece's footprint and top height
    (its parts are axis-aligned: :func:`.assets.make_furniture_entry`).
    """
    assets: list[str] = []
    geoms: dict[int, list[str]] = {}
    fgeoms: dict[int, list[str]] = {}
    meshes: dict[tuple, str] = {}
    textures: dict[str, str] = {}
    materials: dict[tuple, str] = {}
    items = [(i, cat_lib.asset(o.asset), np.full(3, lib.check_size(o.size)), geoms)
             for i, o in enumerate(scene.objects) if o.asset]
    for j, f in enumerate(scene.furniture):
        if f.mesh:
            e = cat_lib.furniture_meshes()[f.mesh]
            k = FURNITURE_KINDS[f.kind]
            a, b = k.size
            target = np.array([a * scene.resolution - 0.02, b * scene.resolution - 0.02, k.height])
            items.append((j, e, target / np.asarray(e["extent"]), fgeoms))
    for i, entry, scale, table in items:
        cat_lib.check_available(entry)
        out = []
        for j, p in enumerate(entry["parts"]):
            # the part's own axes take the scale of the object axes they lie along (axis-aligned parts)
            Rp = np.abs(quat_to_mat(p["quat"])).round()
            s_part = Rp.T @ scale if not np.allclose(scale, scale[0]) else scale
            mat_key = (entry["id"], j)
            if mat_key not in materials:
                name = f"am{len(materials)}"
                tex = ""
                if p.get("texture"):
                    f = texture_file(cat_lib.resolve_path(entry, p["texture"]))
                    if f not in textures:
                        textures[f] = f"at{len(textures)}"
                        assets.append(f'    <texture name="{textures[f]}" type="2d" file="{f}"/>')
                    rep = p.get("texrepeat", [1, 1])
                    tex = f' texture="{textures[f]}" texrepeat="{_v(rep)}"'
                assets.append(f'    <material name="{name}"{tex} rgba="{_v(p["rgba"])}" specular="0.2"/>')
                materials[mat_key] = name
            pos = _v(np.asarray(p["pos"]) * scale)
            common = f'pos="{pos}" quat="{_v(p["quat"])}" material="{materials[mat_key]}" contype="0" conaffinity="0"'
            if p["type"] == "mesh":
                key = (entry["id"], j, tuple(np.round(s_part, 9)))
                if key not in meshes:
                    meshes[key] = f"amesh{len(meshes)}"
                    f = cat_lib.resolve_path(entry, p["mesh"])
                    # maxhullvert: a convex hull is for collisions, which nothing here has (saves ~40 % of a compile)
                    assets.append(f'    <mesh name="{meshes[key]}" file="{f}" maxhullvert="4" '
                                  f'scale="{_v(np.asarray(p["mesh_scale"]) * s_part)}"/>')
                out.append(f'      <geom type="mesh" mesh="{meshes[key]}" {common}/>')
            else:
                out.append(f'      <geom type="{p["type"]}" size="{_v(np.asarray(p["size"]) * s_part[0])}" {common}/>')
        table[i] = out
    return assets, geoms, fgeoms


def build_mjcf(scene: Scene, width: int = 320, height: int = 240, hfov_deg: float = 90.0) -> str:
    """The MJCF model of ``scene`` with one camera ``robot`` of the given resolution and horizontal FOV."""
    k = Intrinsics.from_fov(width, height, hfov_deg)
    res = scene.resolution
    cells = scene.gridmap.cells
    Wm, Hm = scene.width * res, scene.height * res
    out: list[str] = []
    a = out.append
    amb = scene.ambient
    a('<mujoco model="lcom-household">')
    meshed = any(o.asset for o in scene.objects) or any(f.mesh for f in scene.furniture)
    # nothing moves: body inertia (from mesh volumes, seconds for scanned meshes) is never used
    a('  <compiler angle="degree" inertiafromgeom="false"/>' if meshed else '  <compiler angle="degree"/>')
    a('  <statistic extent="1" center="0 0 0"/>')
    a(f'  <visual><global offwidth="{width}" offheight="{height}"/>'
      f'<quality shadowsize="0" offsamples="0"/><map znear="{ZNEAR}" zfar="{ZFAR}"/>'
      f'<headlight ambient="{_v((amb,) * 3)}" diffuse="0.45 0.45 0.45" specular="0 0 0"/></visual>')
    a('  <asset>')
    a('    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.75 0.82 0.9" rgb2="0.95 0.95 0.97" '
      'width="32" height="32"/>')
    for i, r in enumerate(scene.rooms):
        if r.floor_image:  # world=assets: a pack texture, one image per TEXTURE_METRES["floor"]
            rep = 1.0 / TEXTURE_METRES["floor"]
            a(f'    <texture name="floor{i}" type="2d" file="{texture_file(image_path(r.floor_image))}"/>')
            a(f'    <material name="floor{i}" texture="floor{i}" texrepeat="{_f(rep)} {_f(rep)}" texuniform="true" '
              'specular="0.1"/>')
            continue
        extra = ' mark="random" random="0.04" markrgb="' + _v(r.floor_rgb2) + '"' if r.floor_texture == "flat" else ""
        a(f'    <texture name="floor{i}" type="2d" builtin="{r.floor_texture}" rgb1="{_v(r.floor_rgb1)}" '
          f'rgb2="{_v(r.floor_rgb2)}" width="64" height="64"{extra}/>')
        a(f'    <material name="floor{i}" texture="floor{i}" texrepeat="2 2" texuniform="true" specular="0.1"/>')
    wall_image = scene.rooms[0].wall_image
    if wall_image:
        # a cube texture: a 2D one projects along z and smears down a wall's vertical faces
        a(f'    <texture name="wall" type="cube" file="{texture_file(image_path(wall_image))}"/>')
        a('    <material name="wall" texture="wall" specular="0"/>')
    furniture_images: dict[str, str] = {}
    for f in scene.furniture:
        if f.image and f.image not in furniture_images:
            name = f"fimg{len(furniture_images)}"
            furniture_images[f.image] = name
            rep = 1.0 / TEXTURE_METRES["furniture"]
            a(f'    <texture name="{name}" type="2d" file="{texture_file(image_path(f.image))}"/>')
            for shade, b in _SHADES.items():
                a(f'    <material name="{name}{shade}" texture="{name}" texrepeat="{_f(rep)} {_f(rep)}" '
                  f'texuniform="true" rgba="{_v((b, b, b))} 1" specular="0.15"/>')
    object_images: dict[str, str] = {}  # a primitive's image (domain randomisation): grey, tinted per geom
    for o in scene.objects:
        if o.texture and not o.asset and o.texture not in object_images:
            name = f"oimg{len(object_images)}"
            object_images[o.texture] = name
            # a cube texture, as on the walls: a 2D one projects along z and smears down vertical faces
            a(f'    <texture name="{name}" type="cube" file="{texture_file(image_path(o.texture), 256, gray=True)}"/>')
    tints: dict[tuple, str] = {}  # (image, colour word) → material: the grey image times the colour
    for o in scene.objects:
        if o.texture and not o.asset and (o.texture, o.colour) not in tints:
            tints[(o.texture, o.colour)] = name = f"otint{len(tints)}"
            a(f'    <material name="{name}" texture="{object_images[o.texture]}" '
              f'rgba="{_v(lib.check_colour(o.colour))} 1" specular="0.2"/>')
    asset_lines, asset_geoms, furniture_geoms = _asset_xml(scene)
    out.extend(asset_lines)
    a('  </asset>')
    a('  <worldbody>')
    ld = np.asarray(scene.light_dir, dtype=float)
    ld = ld / (np.linalg.norm(ld) or 1.0)
    dif = scene.light_diffuse
    tint = np.asarray(scene.light_tint, dtype=float)
    a(f'    <light directional="true" castshadow="false" pos="{_f(Wm / 2)} {_f(Hm / 2)} 5" dir="{_v(ld)}" '
      f'diffuse="{_v(dif * tint)}" specular="0.1 0.1 0.1"/>')
    a(f'    <light directional="true" castshadow="false" pos="0 0 5" dir="{_v((-ld[0], -ld[1], -1.0))}" '
      f'diffuse="{_v(0.35 * dif * tint)}" specular="0 0 0"/>')
    # the camera: its pose is overwritten per frame (SceneRenderer.render)
    a(f'    <camera name="robot" pos="0 0 1" fovy="{_f(k.vfov_deg)}"/>')
    a(f'    <geom name="ground" type="box" size="{_f(Wm / 2)} {_f(Hm / 2)} 0.01" pos="{_f(Wm / 2)} {_f(Hm / 2)} -0.012" '
      'rgba="0.5 0.5 0.5 1" contype="0" conaffinity="0"/>')
    for i, r in enumerate(scene.rooms):
        x0, y0, x1, y1 = r.x0 * res, r.y0 * res, (r.x1 + 1) * res, (r.y1 + 1) * res
        a(f'    <geom name="floor{i}" type="box" size="{_f((x1 - x0) / 2)} {_f((y1 - y0) / 2)} 0.01" '
          f'pos="{_f((x0 + x1) / 2)} {_f((y0 + y1) / 2)} -0.01" material="floor{i}" contype="0" conaffinity="0"/>')
    wall_rgb = scene.rooms[0].wall_rgb
    wall_look = 'material="wall"' if wall_image else f'rgba="{_v(wall_rgb)} 1"'
    wh = scene.wall_height
    for j, (x0, y0, x1, y1) in enumerate(_merge_wall_cells(cells)):
        sx, sy = (x1 - x0 + 1) * res / 2, (y1 - y0 + 1) * res / 2
        a(f'    <geom name="wall{j}" type="box" size="{_f(sx)} {_f(sy)} {_f(wh / 2)}" '
          f'pos="{_f(x0 * res + sx)} {_f(y0 * res + sy)} {_f(wh / 2)}" {wall_look} '
          'contype="0" conaffinity="0"/>')
    for j, f in enumerate(scene.furniture):
        cx, cy = (f.x + f.w / 2) * res, (f.y + f.h / 2) * res
        a(f'    <body name="f{j}" pos="{_f(cx)} {_f(cy)} 0" euler="0 0 {_f(_YAW_OF_FACING[f.facing])}">')
        if f.mesh:
            out.extend(furniture_geoms[j])
            a('    </body>')
            continue
        shades = _shades_of(f) if f.image else {}
        for t, size, pos, rgb, euler in _furniture_geoms(f, res):
            shade = shades.get(tuple(rgb))
            look = f'material="{furniture_images[f.image]}{shade}"' if shade else f'rgba="{_v(rgb)} 1"'
            a(f'      <geom type="{t}" size="{_v(size)}" pos="{_v(pos)}" euler="{_v(euler)}" {look} '
              'contype="0" conaffinity="0"/>')
        a('    </body>')
    for i, o in enumerate(scene.objects):
        a(f'    <body name="o{i}" pos="{_v(o.pos)}" euler="0 0 {_f(o.yaw)}">')
        if o.asset:
            out.extend(asset_geoms[i])
            a('    </body>')
            continue
        for p, rgb in lib.object_parts(o.category, o.colour, o.size):
            look = f'rgba="{_v(rgb)} 1"'
            if o.texture and p.colour is None:  # the parts in the object's own colour wear its image
                look = f'material="{tints[(o.texture, o.colour)]}"'
            a(f'      <geom type="{p.type}" size="{_v(p.size)}" pos="{_v(p.pos)}" euler="{_v(p.euler)}" '
              f'{look} contype="0" conaffinity="0"/>')
        a('    </body>')
    a('  </worldbody>')
    a('</mujoco>')
    return "\n".join(out)


# ---------------------------------------------------------------- rendering
class SceneRenderer:
    """Offscreen renderer of one resolution/FOV; :meth:`load` a scene, then :meth:`render` poses.

    One GL context lives as long as the renderer; loading another scene only
    rebuilds the MuJoCo model and its GPU context.
    """

    def __init__(self, width: int = 320, height: int = 240, hfov_deg: float = 90.0):
        self._gl = self._con = None
        self.width, self.height, self.hfov_deg = int(width), int(height), float(hfov_deg)
        self.intrinsics = Intrinsics.from_fov(self.width, self.height, self.hfov_deg)
        self._mj = import_mujoco()
        self._gl = make_gl_context(self.width, self.height)
        self.model = None
        self.scene: Scene | None = None

    def load(self, scene: Scene) -> None:
        """Compile ``scene`` and prepare to render it."""
        mj = self._mj
        xml = build_mjcf(scene, self.width, self.height, self.hfov_deg)
        self._gl.make_current()
        if self._con is not None:
            self._con.free()
        self.model = mj.MjModel.from_xml_string(xml)
        self.data = mj.MjData(self.model)
        mj.mj_forward(self.model, self.data)
        try:
            self._con = mj.MjrContext(self.model, mj.mjtFontScale.mjFONTSCALE_50)
        except mj.FatalError as e:
            raise RenderBackendError(f"MuJoCo could not make its GL context ({e}). "
                                     + _HELP.format(gl=os.environ.get("MUJOCO_GL"))) from None
        mj.mjr_setBuffer(mj.mjtFramebuffer.mjFB_OFFSCREEN, self._con)
        self._con.readDepthMap = mj.mjtDepthMap.mjDEPTH_ZEROFAR
        self._scn = mj.MjvScene(self.model, maxgeom=self.model.ngeom + 16)
        self._opt = mj.MjvOption()
        self._cam = mj.MjvCamera()
        self._cam.type = mj.mjtCamera.mjCAMERA_FIXED
        self._cam.fixedcamid = 0
        self._rect = mj.MjrRect(0, 0, self.width, self.height)
        # geom id → instance id (objects i, furniture 1000 + j, the rest −1)
        inst = np.full(self.model.nbody, -1, dtype=np.int32)
        for b in range(self.model.nbody):
            name = mj.mj_id2name(self.model, mj.mjtObj.mjOBJ_BODY, b) or ""
            if name[:1] == "o" and name[1:].isdigit():
                inst[b] = int(name[1:])
            elif name[:1] == "f" and name[1:].isdigit():
                inst[b] = FURNITURE_ID_BASE + int(name[1:])
        self._geom_inst = inst[self.model.geom_bodyid]
        self._seg_lut: np.ndarray | None = None
        self._rgb = np.empty((self.height, self.width, 3), dtype=np.uint8)
        self._segbuf = np.empty((self.height, self.width, 3), dtype=np.uint8)
        self._depth = np.empty((self.height, self.width), dtype=np.float32)
        self.scene = scene

    def _seg_table(self) -> np.ndarray:
        """Segment colour index (segid + 1) → instance id; the scene's geoms are static, so built once."""
        mj = self._mj
        n = self._scn.ngeom
        if self._seg_lut is None or len(self._seg_lut) != n + 1:
            lut = np.full(n + 1, -1, dtype=np.int32)
            for gi in range(n):
                g = self._scn.geoms[gi]
                if g.objtype == mj.mjtObj.mjOBJ_GEOM and g.segid >= 0:
                    lut[g.segid + 1] = self._geom_inst[g.objid]
            self._seg_lut = lut
        return self._seg_lut

    def render(self, T_world_cam: np.ndarray, segmentation: bool = True
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """RGB (H×W×3 uint8), metric z-depth (H×W float32, 0 = no hit) and instance ids (H×W int32)."""
        if self.model is None:
            raise RuntimeError("SceneRenderer.render called before load(scene)")
        mj = self._mj
        T = np.asarray(T_world_cam, dtype=np.float64)
        R = T[:3, :3] * np.array([1.0, -1.0, -1.0])  # OpenCV axes → MuJoCo camera axes (columns)
        self.data.cam_xpos[0] = T[:3, 3]
        self.data.cam_xmat[0] = R.ravel()
        self._gl.make_current()
        mj.mjv_updateScene(self.model, self.data, self._opt, None, self._cam, mj.mjtCatBit.mjCAT_ALL, self._scn)
        mj.mjr_render(self._rect, self._scn, self._con)
        mj.mjr_readPixels(self._rgb, self._depth, self._rect, self._con)
        rgb = np.flipud(self._rgb).copy()
        d = np.flipud(self._depth).astype(np.float64)
        n, f = ZNEAR, ZFAR
        # reversed-Z buffer (1 at near, 0 at far): z = f·n / (d·(f − n) + n)
        depth = (f * n / (d * (f - n) + n)).astype(np.float32)
        depth[d <= 0.0] = 0.0
        seg = None
        if segmentation:
            flags = self._scn.flags
            flags[mj.mjtRndFlag.mjRND_SEGMENT] = True
            flags[mj.mjtRndFlag.mjRND_IDCOLOR] = True
            try:
                mj.mjr_render(self._rect, self._scn, self._con)
                mj.mjr_readPixels(self._segbuf, None, self._rect, self._con)
            finally:
                flags[mj.mjtRndFlag.mjRND_SEGMENT] = False
                flags[mj.mjtRndFlag.mjRND_IDCOLOR] = False
            s = np.flipud(self._segbuf).astype(np.int32)
            idx = s[..., 0] | (s[..., 1] << 8) | (s[..., 2] << 16)
            lut = self._seg_table()
            seg = lut[np.minimum(idx, len(lut) - 1)]
        return rgb, depth, seg

    def close(self) -> None:
        if self._con is not None:
            try:
                self._gl.make_current()
                self._con.free()
            except Exception:  # noqa: BLE001 - best effort at interpreter shutdown
                pass
            self._con = None
        if self._gl is not None:
            try:
                self._gl.free()
            except Exception:  # noqa: BLE001
                pass
            self._gl = None

    def __del__(self) -> None:
        self.close()


def overview_camera(scene: Scene, pitch_deg: float = 62.0) -> np.ndarray:
    """A T_world_cam looking at the room from above its south wall (for pictures)."""
    res = scene.resolution
    cx, cy = scene.width * res / 2, scene.height * res / 2
    p = math.radians(pitch_deg)
    forward = np.array([0.0, math.cos(p), -math.sin(p)])
    right = np.array([1.0, 0.0, 0.0])
    down = np.cross(forward, right)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2] = right, down, forward
    side = max(scene.height, scene.width) * res
    T[:3, 3] = (cx, cy - side * 0.36, side * 0.62 + 0.6)
    return T
