"""Generated mesh objects (plugins/environments/household/shapes): the meshes' geometry against analytic values,
closed outward parts in every family, determinism, sizes, measured colours, train-only pack textures, the command
and one generated object in a rendered room."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from lcom_plugins.environments.household import assets as C
from lcom_plugins.environments.household.shapes import build as B
from lcom_plugins.environments.household.shapes import families as F
from lcom_plugins.environments.household.shapes import mesh as M
from lcom_plugins.environments.household.shapes import surfaces as S
from lcom_plugins.environments.household.shapes import textures as T
from lcom_plugins.environments.household.shapes.__main__ import main as shapes_main


# ---------------------------------------------------------------- geometry
def test_a_revolved_closed_cylinder_has_the_analytic_volume_and_area():
    R, H = 0.05, 0.12
    m = S.revolve(S.solid(np.array([[R, 0.0], [R, H]])), 64)
    assert M.is_closed(m)
    assert M.volume(m) == pytest.approx(np.pi * R * R * H, rel=0.01)
    assert M.area(m) == pytest.approx(2 * np.pi * R * H + 2 * np.pi * R * R, rel=0.01)
    # the sharp edges split the profile: each normal is horizontal (the side) or vertical (the ends), none between
    n = m.normals
    assert np.minimum(np.abs(n[:, 2]), np.hypot(n[:, 0], n[:, 1])).max() < 1e-6
    assert (np.abs(n[:, 2]) < 1e-6).sum() == 2 * 65  # the side's two rings


def test_an_open_vessel_is_its_solid_less_its_cavity():
    R, H, w, f = 0.04, 0.1, 0.004, 0.006
    outer = np.array([[R, 0.0], [R, H / 2], [R, H]])
    m = S.revolve(S.vessel(outer, w, f), 96)
    assert M.is_closed(m)
    assert M.volume(m) == pytest.approx(np.pi * (R * R * H - (R - w) ** 2 * (H - f)), rel=0.01)


def test_the_closed_check_fails_on_a_hole_and_on_a_flipped_face():
    b = S.box(1.0, 2.0, 3.0)
    assert M.is_closed(b) and M.volume(b) == pytest.approx(6.0)
    holed = M.TriMesh(b.vertices, b.faces[1:], b.uv, b.normals)
    flipped = M.TriMesh(b.vertices, np.concatenate([b.faces[:1, ::-1], b.faces[1:]]), b.uv, b.normals)
    assert not M.is_closed(holed) and not M.is_closed(flipped)
    mirrored = b.transformed(scale=(-1.0, 1.0, 1.0))  # a mirror keeps the faces pointing out
    assert M.is_closed(mirrored) and M.volume(mirrored) == pytest.approx(6.0)


@pytest.mark.parametrize("category", sorted(F.FAMILIES))
def test_every_family_makes_closed_outward_parts_within_the_size_range(category):
    lo, hi = F.size_range(category)
    for i in range(6):
        g = B.make_object(category, 3, i)
        for j, p in enumerate(g.shape.parts):
            assert M.is_closed(p.mesh), (g.shape.family, j)
            assert M.volume(p.mesh) > 0, (g.shape.family, j)
        a, b = M.extent(g.shape.parts)
        assert lo <= float((b - a).max()) <= hi
        assert a[2] == pytest.approx(0.0, abs=1e-9)  # it stands on z = 0
        assert g.shape.names[-1] == category.replace("_", " ")


def test_size_ranges_are_the_catalogues_band_about_the_real_size():
    assert F.size_range("mug") == pytest.approx((0.12 * 0.75, 0.12 * 1.33))  # assets.SIZE_TARGETS
    lo, hi = F.size_range("lamp")  # a built-in without a target: its primitive object's longest side
    assert lo <= 0.49 <= hi
    assert F.primitive_extent("box") == pytest.approx(0.18)


def test_held_out_categories_are_never_generated():
    held = F.heldout_categories()
    assert {"carton", "plate", "rack"} <= held  # the shipped catalogue's
    assert not held & set(F.generatable())
    assert set(F.generatable()) >= set(C.lib.CATEGORIES)  # every built-in category has a family
    with pytest.raises(F.GeneratorError, match="held out"):
        F.check_categories(["carton"])


# ---------------------------------------------------------------- determinism
def test_the_same_seed_gives_the_same_bytes_and_another_index_another_mesh():
    a = M.obj_text(B.make_object("mug", 7, 2).mesh)
    assert a == M.obj_text(B.make_object("mug", 7, 2).mesh)
    assert a != M.obj_text(B.make_object("mug", 7, 3).mesh)
    assert a != M.obj_text(B.make_object("mug", 8, 2).mesh)
    # the object depends on (seed, category, index) only, not on what was made before it
    B.make_object("bowl", 7, 0)
    assert a == M.obj_text(B.make_object("mug", 7, 2).mesh)


def test_built_files_are_byte_identical_for_the_same_seed(tmp_path):
    pytest.importorskip("mujoco")
    for d in ("a", "b"):
        B.build(str(tmp_path / d), 2, seed=5, categories=["cup", "book"], progress=False)
    for cat in ("cup", "book"):
        names = sorted(os.listdir(tmp_path / "a" / cat))
        assert len(names) == 4 and names == sorted(os.listdir(tmp_path / "b" / cat))
        for n in names:
            assert (tmp_path / "a" / cat / n).read_bytes() == (tmp_path / "b" / cat / n).read_bytes(), n


# ---------------------------------------------------------------- textures and colour
def test_a_flat_red_object_measures_red_and_a_flat_blue_one_blue(tmp_path):
    pytest.importorskip("mujoco")
    rng = np.random.default_rng(0)
    for word in ("red", "blue"):
        g = B.make_object("ball", 0, 1)
        g.image = T.atlas(T.main_texture(rng, "flat", [word, "white", "black"])[0], [])
        e = B.write_object(g, str(tmp_path))
        assert e["colour"] == word and e["colours"] == [[word, 1.0]]


def test_swatches_are_measured_by_their_share_of_the_surface(tmp_path):
    """A book: boards and spine (main) round a page block whose sides are the paper swatch (its top and bottom,
    hidden under the boards, the cover's). The shares are the areas'."""
    pytest.importorskip("mujoco")
    g = B.make_object("book", 0, 4)
    g.image = T.atlas(T.fill(T.MAIN_SHAPE, (0.1, 0.2, 0.85)), [(0.95, 0.95, 0.95)])
    e = B.write_object(g, str(tmp_path))
    total = sum(M.area(p.mesh) for p in g.shape.parts)
    (pages,) = [p for p in g.shape.parts if p.slot == "paper"]
    sides = ~pages.main_where[pages.mesh.faces].any(1)
    paper = M.area(M.TriMesh(pages.mesh.vertices, pages.mesh.faces[sides], pages.mesh.uv, pages.mesh.normals))
    assert 0 < paper < 0.5 * M.area(pages.mesh)
    assert e["colour"] == "blue"
    from lcom_plugins.environments.household.meshes import read_asset

    stem = tmp_path / "book" / "book_s0_00004"
    shares = dict(C.measure_colours(read_asset(f"{stem}.obj", texture=f"{stem}.png").colours, min_share=0.0))
    assert set(shares) == {"blue", "white"}
    assert shares["white"] == pytest.approx(paper / total, abs=0.01)


def _png(path, rgb) -> str:
    T.write_png(str(path), T.fill((32, 32), rgb))
    return str(path)


def test_pack_textures_come_only_from_train_entries(tmp_path, monkeypatch):
    """A fake catalogue: the one texture only train assets use is the only one cropped; the held-out ones are
    pure cyan, a colour no palette shade, label or text of the generator makes."""
    cyan = (0.0, 1.0, 1.0)
    red = _png(tmp_path / "red.png", (0.9, 0.05, 0.05))
    held, held2, shared = (_png(tmp_path / f"{n}.png", cyan) for n in ("held", "held2", "shared"))
    mine = _png(tmp_path / "mine.png", cyan)

    def entry(i, split, tex, source=""):
        return {"id": f"x/{i}", "category": "box", "split": split, "root": "", "source": source,
                "parts": [{"type": "mesh", "mesh": "m.obj", "texture": tex}]}

    fake = {e["id"]: e for e in [entry(0, "train", red), entry(1, "heldout_asset", held),
                                 entry(2, "heldout_category", held2), entry(3, "train", shared),
                                 entry(4, "heldout_asset", shared), entry(5, "train", mine, source="generated")]}
    monkeypatch.setattr(C, "assets", lambda: fake)
    files = T.pack_textures()
    assert files == [red]
    used = set()
    for i in range(40):
        g = B.make_object("box", 0, i, files)
        if g.texture_kind == "pack":
            used.add(g.pack_texture)
        px = g.image.reshape(-1, 3).astype(int)  # BGR
        assert not ((px[:, 0] > 230) & (px[:, 1] > 230) & (px[:, 2] < 30)).any()
    assert used == {red}
    # the pixel check can fail: offered a held-out image, a crop of it shows its cyan
    g = next(g for i in range(40) if (g := B.make_object("box", 0, i, [held])).texture_kind == "pack")
    px = g.image.reshape(-1, 3).astype(int)
    assert ((px[:, 0] > 230) & (px[:, 1] > 230) & (px[:, 2] < 30)).any()


# ---------------------------------------------------------------- the command and scenes
@pytest.mark.parametrize("argv, says", [
    (["build", "--per-category", "0", "--out", "o"], "--per-category must be 1 to 100000"),
    (["build", "--per-category", "x", "--out", "o"], "whole number"),
    (["build", "--per-category", "1", "--seed", "-1", "--out", "o"], "--seed"),
    (["build", "--per-category", "1", "--out", "o", "--categories", "carton"], "held out"),
    (["build", "--per-category", "1", "--out", "o", "--categories", "teapot"], "unknown category 'teapot'"),
    (["build", "--per-category", "1"], "--out"),
])
def test_bad_values_are_one_error_line_and_exit_2(argv, says, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert shapes_main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ") and says in err[0]
    assert not (tmp_path / "o").exists()


def test_the_command_run_as_a_module_fails_without_a_traceback(tmp_path):
    (tmp_path / "f").write_text("")
    r = subprocess.run([sys.executable, "-m", "lcom_plugins.environments.household.shapes", "build",
                        "--per-category", "1", "--out", str(tmp_path / "f")], capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.strip().splitlines() == [f"error: --out {str(tmp_path / 'f')!r} is a "
                                                                   "file, not a folder"]


@pytest.mark.render
def test_a_generated_object_in_a_household_room_compiles_and_renders(tmp_path, monkeypatch, capsys):
    pytest.importorskip("mujoco")
    from lcom.model.camera import robot_camera_pose
    from lcom.model.grid import Pose
    from lcom_plugins.environments.household.generate import generate_scene, place_object
    from lcom_plugins.environments.household.render import SceneRenderer
    from lcom_plugins.environments.household.scene import Scene

    out = tmp_path / "gen"
    assert shapes_main(["build", "--per-category", "1", "--seed", "2", "--categories", "box", "--out", str(out),
                        "--quiet"]) == 0
    path = str(out / "catalogue.json")
    assert f"env.catalogue={path}" in capsys.readouterr().out
    (e,) = C.read_catalogue(path)
    assert e["split"] == "train" and e["source"] == "generated" and e["names"][-1] == "box"
    assert json.load(open(path))["format"] == C.FORMAT
    monkeypatch.setenv(C.ENV_VAR, path)
    scene = generate_scene(5, 16, 16, room_type="kitchen")
    o = place_object(scene, "", "", asset=e["id"], seed=1)
    i = len(scene.objects) - 1
    scene = Scene.from_dict(scene.to_dict())  # the scene names the asset and validates
    assert scene.objects[i].asset == e["id"] and scene.objects[i].colour == e["colour"]
    r = SceneRenderer(160, 120, 90.0)
    best = 0
    try:
        r.load(scene)
        cells = scene.gridmap.cells
        ox, oy = o.cell
        for y in range(max(1, oy - 3), min(15, oy + 4)):
            for x in range(max(1, ox - 3), min(15, ox + 4)):
                if cells[y, x] == 0:
                    for t in range(4):
                        _, _, seg = r.render(robot_camera_pose(Pose(x, y, t), scene.gridmap, 1.1, 20.0))
                        best = max(best, int((seg == i).sum()))
    finally:
        r.close()
    assert best >= 12  # seen and segmented as object i


# ---------------------------------------------------------------- training data from generated objects
@pytest.fixture()
def generated(tmp_path_factory, monkeypatch):
    """A small generated catalogue registered the way the dataset command registers it (undone afterwards)."""
    pytest.importorskip("mujoco")
    out = tmp_path_factory.mktemp("gen")
    B.build(str(out), 2, seed=4, categories=["box", "ball", "mug", "bottle"], progress=False)
    monkeypatch.setattr(C, "_extra", [])
    return str(out / "catalogue.json")


def test_scenes_draw_their_mesh_objects_from_the_generated_share(generated):
    from lcom_plugins.environments.household.generate import generate_scene

    C.use_catalogue(generated)
    before = generate_scene(3, 16, 16, objects="assets", split="train")
    assert before.to_dict() == generate_scene(3, 16, 16, objects="assets", split="train",
                                              generated_share=None).to_dict()  # no share: as before
    for share in (1.0, 0.0):
        kinds = {o.asset.startswith("generated/") for seed in range(3)
                 for o in generate_scene(seed, 16, 16, objects="assets", split="train",
                                         generated_share=share).objects}
        assert kinds == ({share == 1.0} if C.packs_installed() or share == 1.0 else {True})


@pytest.mark.render
def test_the_dataset_command_trains_on_primitives_and_generated_objects(generated, tmp_path, capsys):
    from lcom_plugins.environments.household import dataset

    out = tmp_path / "data"
    common = ["--out", str(out), "--scenes", "1", "--samples-per-scene", "3", "--width", "64", "--height", "48",
              "--val-frac", "0", "--test-frac", "0", "--no-progress"]
    assert dataset.main(common + ["--objects", "mixed", "--asset-split", "train", "--generated", generated,
                                  "--generated-share", "1"]) == 0
    m = json.load(open(out / "manifest.json"))
    assert m["generated_share"] == 1.0 and m["objects"] == "mixed"
    (scene,) = [json.load(open(out / "scenes" / f)) for f in os.listdir(out / "scenes")]
    meshes = [o["asset"] for o in scene["objects"] if o.get("asset")]
    assert meshes and all(a.startswith("generated/") for a in meshes)
    assert any(not o.get("asset") for o in scene["objects"])  # and primitives
    for bad, says in ((["--objects", "primitives"], "needs --objects assets or mixed"),
                      (["--objects", "mixed", "--asset-split", "heldout"], "--asset-split train"),
                      (["--objects", "mixed", "--asset-split", "train", "--generated-share", "2"], "[0, 1]")):
        with pytest.raises(SystemExit) as e:
            dataset.main(common + bad + ["--generated", generated])
        assert e.value.code == 2 and says in capsys.readouterr().err
    with pytest.raises(SystemExit):  # the shipped catalogue is not one of generated objects
        dataset.main(common + ["--objects", "mixed", "--asset-split", "train", "--generated", C.CATALOGUE_FILE])
    assert "must hold generated train objects only" in capsys.readouterr().err
