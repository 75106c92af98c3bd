"""Making generated objects and writing them as a catalogue scenes use like any other.

Object ``i`` of a category under seed ``S`` draws everything from its own Generator
``np.random.default_rng([S, category_index, i])`` (:func:`object_rng`): the family's proportions first,
then its size (:func:`.families.size_range`), then its texture; so its mesh, and its OBJ file's bytes,
depend on (S, category, i) only, whatever else is generated beside it.

Each object is written as ``DIR/<category>/<category>_s<S>_<i>.obj`` with its atlas ``.png``, read back
through MuJoCo (:func:`.meshes.read_asset`) and catalogued by :func:`.assets.make_entry`, so its colour
words are measured from its texture exactly as a catalogued asset's are. Entries have split ``train``,
``source: generated`` and a ``generator`` field (seed, index, family, texture kind, the pack image cropped).
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from .. import assets as cat_lib
from .. import objects as lib
from ..meshes import read_asset
from . import textures
from .families import FAMILIES, LOOKS, category_index, check_categories, generatable, palette, size_range
from .mesh import Shape, TriMesh, assemble, extent, rescaled, write_obj

CATALOGUE_NAME = "catalogue.json"


@dataclass
class Generated:
    """One object before it is written: its mesh (atlas UVs), its texture atlas (BGR), what made them."""

    category: str
    seed: int
    index: int
    shape: Shape
    mesh: TriMesh
    image: np.ndarray
    size: float
    texture_kind: str
    pack_texture: str


def object_rng(seed: int, category: str, index: int) -> np.random.Generator:
    return np.random.default_rng([int(seed), category_index(category), int(index)])


def texture_words(rng: np.random.Generator, category: str) -> list[str]:
    """Three colour words: the ground from the category's palette, two others for patterns and labels."""
    first = str(rng.choice(list(palette(category))))
    others = [w for w in lib.COLOURS if w != first]
    return [first, *(str(w) for w in rng.choice(others, size=2, replace=False))]


def make_object(category: str, seed: int, index: int, pack_files: Sequence[str] = ()) -> Generated:
    """Object ``index`` of ``category`` under ``seed`` (``pack_files``: train-split images it may crop)."""
    rng = object_rng(seed, category, index)
    shape = FAMILIES[category](rng)
    lo, hi = size_range(category)
    size = float(rng.uniform(lo, hi))
    parts = rescaled(shape.parts, size)
    names = list(shape.swatches)
    mesh = assemble(parts, names)
    looks = LOOKS[category]
    kinds = list(looks)
    p = np.array([looks[k] for k in kinds])
    kind = str(rng.choice(kinds, p=p / p.sum()))
    main, src = textures.main_texture(rng, kind, texture_words(rng, category), list(pack_files))
    image = textures.atlas(main, [shape.swatches[k] for k in names])
    return Generated(category, seed, index, Shape(parts, shape.swatches, shape.names, shape.family), mesh, image,
                     size, kind if kind != "pack" or pack_files else "label", src)


def _pack_name(path: str) -> str:
    if not path:
        return ""
    try:
        return os.path.relpath(path, cat_lib.pack_root()) if cat_lib.packs_installed() else path
    except ValueError:  # pragma: no cover - another drive (Windows)
        return path


def write_object(g: Generated, out: str) -> dict[str, Any]:
    """Write the object's OBJ and PNG under ``out`` and return its catalogue entry (colours measured)."""
    out = os.path.abspath(out)
    folder = os.path.join(out, g.category)
    os.makedirs(folder, exist_ok=True)
    stem = f"{g.category}_s{g.seed}_{g.index:05d}"
    obj, png = os.path.join(folder, stem + ".obj"), os.path.join(folder, stem + ".png")
    write_obj(obj, g.mesh, stem)
    textures.write_png(png, g.image)
    raw = read_asset(obj, texture=png)
    lo, hi = extent(g.shape.parts)
    e = cat_lib.make_entry(raw, f"generated/s{g.seed}/{stem}", g.category, g.shape.names, root=out, source=obj,
                           up="+z", size=float((hi - lo).max()), split="train")
    e["source"] = "generated"
    e["split_rule"] = False
    e["generator"] = {"seed": g.seed, "index": g.index, "family": g.shape.family, "texture": g.texture_kind,
                      "pack_texture": _pack_name(g.pack_texture)}
    return e


def build(out: str, per_category: int, seed: int = 0, categories: Sequence[str] | None = None,
          progress: bool = True) -> list[dict]:
    """Generate ``per_category`` objects of each category (default: every generatable one) into ``out`` and
    write ``out/catalogue.json``; return its entries."""
    cats = check_categories(list(categories)) if categories else generatable()
    files = textures.pack_textures()
    entries = []
    for c in cats:
        for i in range(per_category):
            e = write_object(make_object(c, seed, i, files), out)
            entries.append(e)
            if progress:
                print(f"  {e['id']:40s} {e['generator']['family']:18s} {e['colour']:7s} "
                      f"{e['generator']['texture']:7s} h {e['height']:.3f} r {e['radius']:.3f}", file=sys.stderr)
    cat_lib.write_catalogue(os.path.join(out, CATALOGUE_NAME), entries,
                            note=f"generated by `python -m lcom_plugins.environments.household.shapes build "
                                 f"--per-category {per_category} --seed {seed}` (every entry split train)")
    return entries
