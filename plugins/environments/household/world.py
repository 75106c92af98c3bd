"""``world=assets``: rooms dressed with the LIBERO packs' floor, wall and wood textures, and varied light.

:func:`dress` turns a generated scene's flat looks into the packs' images:
each room a floor texture (kitchens and bathrooms tiles or stone, the other
rooms wood or stone), the walls one plaster or paint texture, every wooden
piece of furniture (tables, desk, shelf, nightstand, TV stand, wardrobe) one
wood texture, ceramic furniture (sink, bathtub, toilet) the ceramic texture;
about two in three counters, nightstands, desks and tables become one of the
packs' furniture meshes (:data:`.assets.LIBERO_FURNITURE`), stretched to the
piece's footprint and top height; the light's colour temperature varies. The choices come from their own RNG
(``seed`` of the scene, namespace ``world``), so the layout, the objects and the
light direction are those of the procedural scene with the same seed. Paths
are relative to the pack root (:func:`.catalogue.pack_root`), kept in the scene
file, so a dressed scene re-renders the same pixels on any machine with the packs.
"""

from __future__ import annotations

import hashlib
import os
import random

from . import assets as cat_lib

TEX = "textures/"
FLOORS_WOOD = tuple(TEX + f for f in ("dapper_gray_floor.png", "dark_floor_texture.png", "light_floor.png",
                                      "rustic_floor.png", "seamless_wood_planks_floor.png", "gray_floor.png"))
FLOORS_TILE = tuple(TEX + f for f in ("brown_ceramic_tile.png", "gray_ceramic_tile.png", "grigia_caldera_porcelain_floor.png",
                                      "light-gray-floor-tile.png", "marble_floor.png",
                                      "tile_grigia_caldera_porcelain_floor.png", "white_marble_floor.png"))
WALLS = tuple(TEX + f for f in ("canvas_sky_blue.png", "cream-plaster.png", "dark_blue_wall.png", "dark_gray_plaster.png",
                                "dark_green_plaster_wall.png", "gray_plaster.png", "gray_wall.png", "light-gray-plaster.png",
                                "light_blue_wall.png", "light_gray_plaster.png", "light_grey_plaster.png",
                                "meeka-beige-plaster.png", "new_light_gray_plaster.png", "smooth_light_gray_plaster.png",
                                "stucco_wall.png", "white_wall.png", "yellow_linen_wall_texture.png"))
WOODS = tuple(TEX + f for f in ("martin_novak_wood_table.png", "table_light_wood.png"))
CERAMIC = TEX + "ceramic.png"
#: every image a scene may name (validation lists these)
IMAGES = frozenset(FLOORS_WOOD + FLOORS_TILE + WALLS + WOODS + (CERAMIC,))
WOODEN = ("table", "coffee_table", "desk", "shelf", "nightstand", "tv_stand", "wardrobe")
CERAMIC_KINDS = ("sink", "bathtub", "toilet")
#: metres one texture image spans on floors / walls / furniture
TEXTURE_METRES = {"floor": 1.0, "wall": 1.5, "furniture": 0.8}


def _seed(seed: int) -> int:
    return int.from_bytes(hashlib.sha256(f"world:{seed}".encode()).digest()[:4], "little")


def dress(scene) -> None:
    """Give ``scene``'s rooms, walls and furniture the packs' textures and a light tint (in place)."""
    rng = random.Random(_seed(scene.seed))
    wall = rng.choice(WALLS)
    for r in scene.rooms:
        r.floor_image = rng.choice(FLOORS_TILE if r.type in ("kitchen", "bathroom") else FLOORS_WOOD + FLOORS_TILE[4:])
        r.wall_image = wall
    wood = rng.choice(WOODS)
    meshes = cat_lib.furniture_meshes()
    for f in scene.furniture:
        f.image = wood if f.kind in WOODEN else CERAMIC if f.kind in CERAMIC_KINDS else ""
        fit = sorted(k for k, e in meshes.items() if f.kind in e["kinds"])
        # a pack mesh where one fits, for about two pieces in three (the rest keep their textured primitives)
        f.mesh = rng.choice(fit) if fit and rng.random() < 0.67 else ""
    # colour temperature from warm (incandescent) to cool (daylight), mean white
    t = rng.uniform(-1.0, 1.0)
    scene.light_tint = [round(1.0 + 0.08 * t, 3), 1.0, round(1.0 - 0.1 * t, 3)]


def object_textures() -> tuple[str, ...]:
    """The images a primitive object may wear (domain randomisation, ``generate_scene(textures=p)``).

    The room textures above and the textures of the *train* split's catalogued
    assets (labels, prints, wood grain), as paths relative to the pack root;
    held-out assets' images never appear, so no held-out pattern is seen in
    training. Sorted, so a seed picks the same image on every machine.
    """
    if "textures" not in _pool:
        out = set(IMAGES)
        root = cat_lib.pack_root()
        for e in cat_lib.assets().values():
            if e["split"] != "train" or e.get("root") != "libero":
                continue
            for p in e["parts"]:
                if p.get("texture"):
                    out.add(os.path.relpath(cat_lib.resolve_path(e, p["texture"]), root))
        _pool["textures"] = tuple(sorted(out))
    return _pool["textures"]


_pool: dict[str, tuple[str, ...]] = {}


def randomise_textures(scene, fraction: float) -> None:
    """Give about ``fraction`` of ``scene``'s primitive objects a pack image, tinted by their colour (in place).

    Domain randomisation for detector training: the object keeps its colour
    word, since the renderer multiplies a grey copy of the image
    (:func:`.texcache.texture_file` ``gray=True``) by the colour, but its
    surface carries a real pattern instead of a flat colour. The choices come
    from their own RNG (namespace ``textures``), so the layout and objects are
    those of the untextured scene with the same seed.
    """
    if not 0.0 <= fraction <= 1.0:
        raise ValueError(f"textures must be a fraction in [0, 1], got {fraction!r}")
    if fraction == 0.0:
        return
    pool = object_textures()
    rng = random.Random(int.from_bytes(hashlib.sha256(f"textures:{scene.seed}".encode()).digest()[:4], "little"))
    for o in scene.objects:
        pick, image = rng.random() < fraction, rng.choice(pool)
        if pick and not o.asset:
            o.texture = image


def check_object_texture(rel: str, where: str) -> str:
    if rel and rel not in object_textures():
        raise ValueError(f"field '{where}' names {rel!r}, not one of the images a primitive object may wear "
                         f"(lcom_plugins.environments.household.world.object_textures())")
    return rel


def image_path(rel: str) -> str:
    """Absolute path of a pack image (raises the install hint when the packs are absent)."""
    return os.path.join(cat_lib.pack_root(), rel)


def check_image(rel: str, where: str) -> str:
    if rel and rel not in IMAGES:
        raise ValueError(f"field '{where}' names {rel!r}, not one of the packs' room textures "
                         f"({', '.join(sorted(IMAGES))})")
    return rel
