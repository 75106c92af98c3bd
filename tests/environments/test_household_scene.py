"""Household scenes without rendering: generation, grid vs geometry, JSON, validation, language, suites."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from lcom.model.grid import FREE, FURNITURE, WALL
from lcom_plugins.environments.household import generate, language, objects, suites, topdown
from lcom_plugins.environments.household.generate import generate_scene
from lcom_plugins.environments.household.render import build_mjcf
from lcom_plugins.environments.household.scene import (
    ROOM_TYPES,
    Scene,
    SceneError,
    UnknownRoomTypeError,
)

SEEDS = [0, 1, 2, 3, 7, 11, 42, 99]


@pytest.fixture(scope="module")
def paper_tasks():
    return suites.build_suite("paper", 0)


def test_same_seed_same_scene_and_different_seeds_differ():
    a, b, c = generate_scene(5), generate_scene(5), generate_scene(6)
    assert a.to_json() == b.to_json()
    assert a.to_json() != c.to_json()


@pytest.mark.parametrize("rt", list(ROOM_TYPES))
def test_room_types_get_their_required_furniture(rt):
    for seed in range(4):
        s = generate_scene(seed, room_type=rt)
        kinds = {f.kind for f in s.furniture}
        assert set(ROOM_TYPES[rt][0]) <= kinds, (rt, seed, kinds)
        assert all(r.type == rt for r in s.rooms)
        assert len(s.objects) >= 5


def test_library_has_enough_categories_with_colours_and_sizes():
    assert len(objects.CATEGORIES) >= 15
    for c in objects.CATEGORIES.values():
        assert c.colours and all(col in objects.COLOURS for col in c.colours)
        assert c.parts
    # the smallest category stays a few pixels wide at 4 m (320 px, 90 deg: f = 160 px)
    smallest = min(2 * c.radius * objects.SIZES["small"] for c in objects.CATEGORIES.values())
    assert 160 * smallest / 4.0 >= 2.8


@pytest.mark.parametrize("seed", SEEDS)
def test_grid_agrees_with_scene(seed):
    s = generate_scene(seed)
    cells = s.gridmap.cells
    # border walls
    assert (cells[0] == WALL).all() and (cells[-1] == WALL).all()
    assert (cells[:, 0] == WALL).all() and (cells[:, -1] == WALL).all()
    fur = np.zeros_like(cells, dtype=bool)
    for f in s.furniture:
        for x, y in f.cells():
            assert not fur[y, x], "furniture overlaps"
            fur[y, x] = True
    assert np.array_equal(fur, cells == FURNITURE)
    seen = set()
    for o in s.objects:
        x, y = o.cell
        assert (x, y) not in seen
        seen.add((x, y))
        assert s.gridmap.world_to_cell(o.pos[0], o.pos[1]) == (x, y)
        if o.support == "floor":
            assert cells[y, x] == FREE and o.pos[2] == 0.0
        else:
            f = s.furniture[o.support]
            assert (x, y) in f.cells() and math.isclose(o.pos[2], f.top)


def test_free_space_is_connected():
    for seed in SEEDS:
        s = generate_scene(seed)
        assert generate._connected(s.gridmap.cells == FREE)
    big = generate_scene(3, 64, 64)
    assert generate._connected(big.gridmap.cells == FREE)
    assert len(big.rooms) >= 4  # split into several rooms by interior walls


def _solid_points(mujoco, gtype: int, size: np.ndarray, n: int = 9) -> np.ndarray:
    """Points filling a primitive solid in its local frame, boundary included (exact shapes, not AABBs)."""
    u = np.linspace(-1.0, 1.0, n)
    X, Y, Z = np.meshgrid(u, u, u, indexing="ij")
    P = np.stack([X.ravel(), Y.ravel(), Z.ravel()], 1)
    G = mujoco.mjtGeom
    if gtype == G.mjGEOM_BOX:
        return P * size[:3]
    if gtype in (G.mjGEOM_SPHERE, G.mjGEOM_ELLIPSOID):
        radii = np.full(3, size[0]) if gtype == G.mjGEOM_SPHERE else size[:3]
        P = P[(P ** 2).sum(1) <= 1.0 + 1e-9]
        return P * radii
    if gtype == G.mjGEOM_CYLINDER:
        P = P[(P[:, :2] ** 2).sum(1) <= 1.0 + 1e-9]
        return P * np.array([size[0], size[0], size[1]])
    if gtype == G.mjGEOM_CAPSULE:  # a cylinder plus two end spheres
        P = P[(P[:, :2] ** 2).sum(1) <= 1.0 + 1e-9] * np.array([size[0], size[0], size[1] + size[0]])
        return P
    raise AssertionError(f"unexpected geom type {gtype}")


def _geom_world_points(mujoco, m, d, g):
    pts = _solid_points(mujoco, int(m.geom_type[g]), m.geom_size[g])
    R = d.geom_xmat[g].reshape(3, 3)
    return pts @ R.T + d.geom_xpos[g]


@pytest.mark.parametrize("seed", SEEDS[:5] + [1001])
def test_geometry_agrees_with_grid_and_no_object_in_a_wall(seed):
    """Compile the MJCF and check the solids: furniture stays inside its footprint cells, walls cover
    exactly the WALL cells, no object enters a wall cell, and objects rest on their support."""
    mujoco = pytest.importorskip("mujoco")
    size = 40 if seed == 1001 else 16
    s = generate_scene(seed, size, size)
    m = mujoco.MjModel.from_xml_string(build_mjcf(s, 64, 48))
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    res = s.resolution
    cells = s.gridmap.cells
    body_name = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b) or "" for b in range(m.nbody)]
    wall_area = 0.0
    lowest: dict[int, float] = {}
    for g in range(m.ngeom):
        gname = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or ""
        bname = body_name[m.geom_bodyid[g]]
        pts = _geom_world_points(mujoco, m, d, g)
        # shrink by 1 mm so that faces lying exactly on a cell border count for the inner cell
        centre = pts.mean(0)
        inner = centre + (pts - centre) * (1 - 1e-3 / max(np.abs(pts - centre).max(), 1e-3))
        cx = np.floor(inner[:, 0] / res).astype(int)
        cy = np.floor(inner[:, 1] / res).astype(int)
        if gname.startswith("wall"):
            assert (cells[cy, cx] == WALL).all()
            wall_area += 4 * m.geom_size[g][0] * m.geom_size[g][1]
        elif bname.startswith("f"):
            f = s.furniture[int(bname[1:])]
            assert (cx >= f.x).all() and (cx < f.x + f.w).all() and (cy >= f.y).all() and (cy < f.y + f.h).all(), (
                f.kind, pts.min(0), pts.max(0))
        elif bname.startswith("o"):
            i = int(bname[1:])
            assert ((cx >= 0) & (cy >= 0) & (cx < s.width) & (cy < s.height)).all()
            assert not (cells[cy, cx] == WALL).any(), (s.objects[i], pts.min(0), pts.max(0))
            lowest[i] = min(lowest.get(i, np.inf), pts[:, 2].min())
    assert math.isclose(wall_area, (cells == WALL).sum() * res * res, rel_tol=1e-6)
    # objects rest on their support: no floating, no sinking
    for i, o in enumerate(s.objects):
        assert lowest[i] == pytest.approx(o.pos[2], abs=0.02), o


def test_json_round_trip_is_exact(tmp_path):
    s = generate_scene(17)
    p = tmp_path / "s.json"
    s.save(str(p))
    t = Scene.load(str(p))
    assert t.to_json() == s.to_json()
    assert build_mjcf(t) == build_mjcf(s)


def _bad(d, path, value):
    d = json.loads(json.dumps(d))
    cur = d
    for k in path[:-1]:
        cur = cur[k]
    if value is KeyError:
        del cur[path[-1]]
    else:
        cur[path[-1]] = value
    return d


@pytest.mark.parametrize(
    "path,value,field",
    [
        (("width",), KeyError, "width"),
        (("rooms", 0, "type"), "garage", "rooms[0].type"),
        (("objects", 0, "category"), "spaceship", "objects[0].category"),
        (("objects", 0, "colour"), "octarine", "objects[0].colour"),
        (("objects", 0, "pos"), [-5.0, 0.1, 0.0], "objects[0].pos"),
        (("furniture", 0, "kind"), "piano", "furniture[0].kind"),
        (("furniture", 0, "facing"), 7, "furniture[0].facing"),
        (("grid",), ["#" * 16] * 3, "grid"),
        (("light_dir",), "up", "light_dir"),
        (("format",), "something-else", "format"),
    ],
)
def test_scene_validation_names_the_field(path, value, field):
    d = generate_scene(3).to_dict()
    with pytest.raises(SceneError) as e:
        Scene.from_dict(_bad(d, path, value))
    assert field in str(e.value)


def test_validation_catches_grid_furniture_mismatch():
    d = generate_scene(3).to_dict()
    rows = list(d["grid"])
    r = rows[2]
    rows[2] = r[:1] + ("=" if r[1] == "." else ".") + r[2:]
    with pytest.raises(SceneError, match="grid|furniture"):
        Scene.from_dict(_bad(d, ("grid",), rows))
    with pytest.raises(SceneError, match="not valid JSON"):
        Scene.from_json("{oops")


def test_unknown_category_and_room_type_list_valid_ones():
    with pytest.raises(objects.UnknownCategoryError) as e:
        objects.category("spaceship")
    assert "mug" in str(e.value) and "teddy_bear" in str(e.value)
    with pytest.raises(UnknownRoomTypeError) as e:
        generate_scene(0, room_type="garage")
    for rt in ROOM_TYPES:
        assert rt in str(e.value)
    with pytest.raises(suites.UnknownSuiteError, match="paper"):
        suites.build_suite("nope")


# ---------------------------------------------------------------- language
def test_parse_inverts_phrase():
    rng = __import__("random").Random(5)
    for _ in range(300):
        cat = rng.choice(list(objects.CATEGORIES))
        spec = {"category": cat}
        if rng.random() < 0.6:
            spec["colour"] = rng.choice(list(objects.COLOURS))
        if rng.random() < 0.4:
            spec["size"] = rng.choice(language.SIZE_WORDS)
        if rng.random() < 0.5:
            spec["support"] = rng.choice(["floor", "coffee table", "tv stand", "bed", "table"])
        if rng.random() < 0.4:
            spec["side"] = rng.choice(language.SIDES)
        for t in language.TEMPLATES:
            assert language.parse(language.phrase(spec, t)) == spec


def parse_expression(expr: str) -> dict:
    return language.parse(expr)


def test_every_target_expression_is_unique_in_its_scene(paper_tasks):
    assert len(paper_tasks) == 30
    for t in paper_tasks:
        s = t.scene
        spec = parse_expression(t.language)
        assert "category" in spec, t.language
        hits = [i for i, o in enumerate(s.objects) if language.matches(s, o, spec, t.start)]
        assert hits == [t.info["target_index"]], (t.language, hits)


def test_expressions_vary_and_use_relations(paper_tasks):
    exprs = [t.language for t in suites.build_suite("large", 0, n=120)]
    assert len({e.split(" the ")[0] for e in exprs if " the " in e}) >= 4  # several templates
    assert any(" on the " in e for e in exprs)
    assert any(p in e for e in exprs for p in language.SIDE_PHRASES.values())
    assert any(any(w in e.split() for w in objects.COLOURS) for e in exprs)
    assert any(any(w in e.split() for w in language.SIZE_WORDS) for e in exprs)


def test_vocabulary_covers_every_generated_word(paper_tasks):
    vocab = set(language.all_words())
    assert vocab == set(language.VOCABULARY)
    rng = __import__("random").Random(0)
    for t in paper_tasks:
        assert set(language.tokenize(t.language)) <= vocab
        for i in range(len(t.scene.objects)):
            e = language.refer(t.scene, i, t.start, rng)
            if e:
                assert set(language.tokenize(e)) <= vocab
        spec = language.absent_spec(t.scene, rng)
        assert not any(language.matches(t.scene, o, spec) for o in t.scene.objects)


def test_side_of_follows_the_heading():
    from lcom.model.grid import Pose

    p = Pose(4, 4, 0)  # facing north, centre at (1.125, 1.125)
    assert language.side_of(p, (1.125, 2.0)) == "ahead"
    assert language.side_of(p, (0.2, 1.2)) == "left"  # west of a north-facing robot
    assert language.side_of(p, (2.0, 1.2)) == "right"
    assert language.side_of(p, (1.125, 0.3)) == "behind"
    assert language.side_of(Pose(4, 4, 1), (1.125, 2.0)) == "left"  # facing east, north is left


# ---------------------------------------------------------------- suites
def test_suites_sizes_and_tasks(paper_tasks):
    assert len({t.scene.seed for t in paper_tasks}) == 15
    assert {t.info["room_type"] for t in paper_tasks} == set(ROOM_TYPES)
    for t in paper_tasks:
        assert t.grid.width == t.grid.height == 16
        assert t.grid.is_free(t.start.x, t.start.y)
        assert tuple(t.scene.objects[t.info["target_index"]].cell) == t.target_cell
    again = suites.build_suite("paper", 0, n=7)
    assert [a.task_id for a in again] == [t.task_id for t in paper_tasks[:7]]
    assert [a.language for a in again] == [t.language for t in paper_tasks[:7]]
    other = suites.build_suite("paper", 1, n=4)
    assert [t.scene.seed for t in other] != [t.scene.seed for t in paper_tasks[:4]]


@pytest.mark.slow
def test_large_and_big_suites():
    large = suites.build_suite("large", 0)
    assert len(large) == 300 and len({t.scene.seed for t in large}) == 100
    big = suites.build_suite("big", 0, n=4)
    assert all(t.grid.width == 64 and t.grid.height == 64 for t in big)


def test_topdown_image_marks_walls_furniture_and_objects():
    s = generate_scene(4)
    k = 8
    img = topdown.topdown_image(s, px_per_cell=k)
    assert img.shape == (16 * k, 16 * k, 3) and img.dtype == np.uint8
    # north-west corner is a wall (dark); a furniture cell carries the furniture colour
    assert img[2, 2].max() < 80
    f = s.furniture[0]
    fx, fy = f.x, f.y
    pix = img[(16 - 1 - fy) * k + k // 2, fx * k + k // 2] / 255.0
    objs_here = [o for o in s.objects if tuple(o.cell) == (fx, fy)]
    if not objs_here:
        assert np.allclose(pix, f.rgb, atol=0.02)
