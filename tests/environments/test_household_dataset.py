"""The detector-training dataset builder: format, splits by scene, positives and negatives."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("mujoco")
pytestmark = pytest.mark.render

from lcom.model.grid import Pose  # noqa: E402
from lcom_plugins.environments.household import dataset, language  # noqa: E402
from lcom_plugins.environments.household import objects as lib  # noqa: E402
from lcom_plugins.environments.household.scene import Scene  # noqa: E402


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    out = tmp_path_factory.mktemp("ds")
    dataset.main(["--out", str(out), "--scenes", "4", "--samples-per-scene", "8", "--seed", "3", "--width", "96",
                  "--height", "72", "--shard-size", "10", "--no-progress", "--min-pixels", "8"])
    return str(out)


def test_manifest_and_shards(built):
    m = json.load(open(f"{built}/manifest.json"))
    assert m["format"] == "lcom-household-dataset" and m["width"] == 96 and m["height"] == 72
    assert set(m["splits"]) == {"train", "val", "test"}
    seeds = [set(m["splits"][s]["scenes"]) for s in ("train", "val", "test")]
    assert all(seeds) and not (seeds[0] & seeds[1] or seeds[0] & seeds[2] or seeds[1] & seeds[2])
    assert sum(m["splits"][s]["samples"] for s in m["splits"]) == 32
    assert m["vocabulary"] == list(language.VOCABULARY)
    train = dataset.load_split(built, "train")
    n = len(train["positive"])
    assert n == m["splits"]["train"]["samples"] and len(m["splits"]["train"]["shards"]) == -(-n // 10)
    shapes = {"rgb": ((n, 72, 96, 3), np.uint8), "depth": ((n, 72, 96), np.float16),
              "mask": ((n, 72, 96), np.bool_), "segmentation": ((n, 72, 96), np.int16),
              "K": ((n, 3, 3), np.float32), "T_world_cam": ((n, 4, 4), np.float32),
              "target_xyz": ((n, 3), np.float32), "positive": ((n,), np.bool_)}
    for k, (shape, dt) in shapes.items():
        assert train[k].shape == shape and train[k].dtype == dt, k
    for k in ("expression", "category", "colour", "objects"):
        assert train[k].dtype.kind == "U"
    # splits hold the scenes the manifest says
    assert set(train["scene_seed"].tolist()) <= seeds[0]


def test_positives_and_negatives_are_what_they_claim(built):
    for split in ("train", "val", "test"):
        for s in dataset.iter_samples(built, split):
            scene = Scene.load(f"{built}/scenes/{int(s['scene_seed'])}.json")
            seg, mask = s["segmentation"], s["mask"]
            tid = int(s["target_id"])
            objs = json.loads(s["objects"])
            visible = {o["id"]: o["pixels"] for o in objs}
            assert visible == {int(i): int((seg == i).sum()) for i in np.unique(seg[(seg >= 0) & (seg < 1000)])}
            if s["positive"]:
                assert np.array_equal(mask, seg == tid) and mask.sum() >= 8
                o = scene.objects[tid]
                assert s["category"] == o.category and s["colour"] == o.colour
                assert np.allclose(s["target_xyz"], o.pos, atol=1e-4)
            else:
                assert not mask.any()
                if s["negative_kind"] == "hidden":
                    assert tid >= 0 and tid not in visible
                else:
                    assert s["negative_kind"] == "absent" and tid == -1 and np.isnan(s["target_xyz"]).all()
            # the expression names exactly its object (or none at all for an absent one)
            assert set(language.tokenize(s["expression"])) <= set(language.VOCABULARY)
            pose = Pose(*map(int, s["pose"]))
            spec = language.parse(s["expression"])
            hits = [i for i, o in enumerate(scene.objects) if language.matches(scene, o, spec, pose)]
            assert hits == ([] if tid < 0 else [tid]), (s["expression"], hits)


def test_about_half_negatives_and_distances_spread(tmp_path):
    m = dataset.build(str(tmp_path), scenes=3, samples_per_scene=20, seed=1, width=64, height=48, progress=False,
                      min_pixels=4)
    d = {k: np.concatenate([dataset.load_split(str(tmp_path), s)[k] for s in ("train", "val", "test")])
         for k in ("positive", "distance", "negative_kind")}
    frac = d["positive"].mean()
    assert 0.3 < frac < 0.7
    dist = d["distance"][d["positive"]]
    assert dist.min() < 1.5 and dist.max() > 2.5
    assert {"hidden", "absent"} <= set(d["negative_kind"].tolist())
    assert m["splits"]["train"]["samples"] > 0


def test_missing_dataset_says_how_to_build(tmp_path):
    with pytest.raises(FileNotFoundError, match="household.dataset"):
        dataset.load_split(str(tmp_path), "train")
    with pytest.raises(ValueError, match="valid: train, val, test"):
        list(dataset.iter_samples(str(tmp_path), "dev"))


def test_search_looks_label_the_fan_not_the_pixels(tmp_path):
    """--looks search: positive means the target's cell is in V(pose), as the POMDP's o ∈ V; only asked splits."""
    from lcom.model.fan import FanParams, FanTable

    out = tmp_path / "looks"
    dataset.main(["--out", str(out), "--scenes", "3", "--samples-per-scene", "12", "--seed", "5", "--width", "64",
                  "--height", "48", "--looks", "search", "--splits", "val", "--no-progress"])
    m = json.load(open(f"{out}/manifest.json"))
    assert m["looks"] == "search" and m["splits"]["train"]["samples"] == 0 and m["splits"]["val"]["samples"] == 12
    samples = list(dataset.iter_samples(str(out), "val"))
    assert 2 <= sum(bool(s["positive"]) for s in samples) <= 10
    for s in samples:
        scene = Scene.load(f"{out}/scenes/{int(s['scene_seed'])}.json")
        fan = FanTable(scene.gridmap, FanParams())
        o = scene.objects[int(s["target_id"])]
        pose = Pose(*(int(v) for v in s["pose"]))
        assert bool(s["positive"]) == fan.contains(pose, tuple(o.cell))
        # the mask is the target's visible pixels when in view (possibly none), empty otherwise
        seg = s["segmentation"]
        assert np.array_equal(s["mask"], (seg == int(s["target_id"])) if s["positive"] else np.zeros_like(s["mask"]))


def test_correlated_looks_name_the_correlated_object_nearest_some_target_and_label_its_fan(tmp_path):
    """--looks correlated: C's bare noun; positive iff C's cell (its object nearest a target, in the target's
    room) is in V(pose); a room without C gives an absent negative."""
    from lcom.model.fan import FanParams, FanTable
    from lcom_plugins.environments.household.cooccurrence import load_table, nearest_in_room

    out = tmp_path / "corr"
    dataset.main(["--out", str(out), "--scenes", "4", "--samples-per-scene", "10", "--seed", "2", "--width", "64",
                  "--height", "48", "--looks", "correlated", "--val-frac", "1", "--test-frac", "0", "--splits",
                  "val", "--no-progress"])
    assert json.load(open(f"{out}/manifest.json"))["looks"] == "correlated"
    samples = list(dataset.iter_samples(str(out), "val"))
    kinds = {str(s["negative_kind"]) for s in samples}
    assert any(s["positive"] for s in samples) and {"hidden", "absent"} <= kinds
    table = load_table()
    choices = {c for c in lib.CATEGORIES if table.choose_correlated(c)}
    chosen = {table.choose_correlated(c) for c in choices}
    for s in samples:
        assert s["expression"] == language.phrase({"category": str(s["category"])})
        assert str(s["category"]) in chosen
        scene = Scene.load(f"{out}/scenes/{int(s['scene_seed'])}.json")
        tid = int(s["target_id"])
        if s["negative_kind"] == "absent":
            assert tid == -1 and not s["mask"].any()
            continue
        o = scene.objects[tid]
        assert o.category == s["category"]
        # C is the nearest of its category to some object whose correlated category it is, in that object's room
        assert any(nearest_in_room(scene, i, o.category) == tid for i, t in enumerate(scene.objects)
                   if table.choose_correlated(t.category) == o.category)
        pose = Pose(*(int(v) for v in s["pose"]))
        assert bool(s["positive"]) == FanTable(scene.gridmap, FanParams()).contains(pose, tuple(o.cell))
        seg = s["segmentation"]
        assert np.array_equal(s["mask"], (seg == tid) if s["positive"] else np.zeros_like(s["mask"]))
