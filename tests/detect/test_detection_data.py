"""lcom.detect.detection_data: the detector dataset format, on hand-written shards (two shards of a split, a limit
across them, the camera of each sample, and shards or folders that cannot be read)."""

import numpy as np
import pytest

from lcom.detect.detection_data import (
    DatasetError,
    camera_of,
    iter_pooled,
    iter_samples,
    load_split,
    manifest,
    shard_paths,
)


def write_shard(path, n, first, h=4, w=6):
    """``n`` samples numbered from ``first``: every array encodes the sample's number, so order can be checked."""
    idx = np.arange(first, first + n)
    K = np.zeros((n, 3, 3))
    K[:, 0, 0], K[:, 1, 1], K[:, 0, 2], K[:, 1, 2], K[:, 2, 2] = 100.0 + idx, 200.0 + idx, 3.0, 2.0, 1.0
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, 0, 3] = idx
    np.savez(path, rgb=np.full((n, h, w, 3), 1, np.uint8) * idx[:, None, None, None].astype(np.uint8),
             depth=np.full((n, h, w), 1.5, np.float16), mask=np.zeros((n, h, w), bool) | (idx % 2 == 0)[:, None, None],
             positive=idx % 2 == 0, expression=np.array([f"the mug {i}" for i in idx]), K=K, T_world_cam=T,
             target_xyz=np.stack([idx, idx * 2, idx * 3], axis=1).astype(float))


@pytest.fixture()
def data(tmp_path):
    write_shard(tmp_path / "val-0000.npz", 3, 0)
    write_shard(tmp_path / "val-0001.npz", 2, 3)
    write_shard(tmp_path / "test-0000.npz", 1, 9)
    return tmp_path


def test_samples_of_a_split_in_order_across_its_shards(data):
    got = list(iter_samples(data, "val"))
    assert [s.index for s in got] == [0, 1, 2, 3, 4]
    assert [s.expression for s in got] == [f"the mug {i}" for i in range(5)]
    assert [s.positive for s in got] == [True, False, True, False, True]
    assert [int(s.rgb[0, 0, 0]) for s in got] == [0, 1, 2, 3, 4]
    s = got[3]
    assert s.depth.dtype == np.float32 and s.mask.dtype == bool and not s.mask.any()
    assert s.target_xyz.tolist() == [3.0, 6.0, 9.0] and s.target_xyz.dtype == np.float64
    # the camera: fx, fy, cx, cy from K (fx ≠ fy here), the image size from the arrays, the extrinsics
    i = s.camera.intrinsics
    assert (i.fx, i.fy, i.cx, i.cy, i.width, i.height) == (103.0, 203.0, 3.0, 2.0, 6, 4)
    assert s.camera.T_world_cam[0, 3] == 3.0
    assert [s.index for s in iter_samples(data, "val", limit=4)] == [0, 1, 2, 3]


def test_pooled_folders_give_their_samples_one_folder_after_the_other(data, tmp_path_factory):
    other = tmp_path_factory.mktemp("other")
    write_shard(other / "val-0000.npz", 2, 20)
    got = list(iter_pooled([data, other], "val"))
    assert [s.expression for s in got] == [f"the mug {i}" for i in (0, 1, 2, 3, 4, 20, 21)]
    assert [s.index for s in got] == [0, 1, 2, 3, 4, 0, 1]  # each folder's own numbering
    assert [s.expression for s in iter_pooled([other, data], "val", limit=1)] == ["the mug 20", "the mug 0"]


def test_load_split_concatenates_the_shards_and_stops_at_the_limit(data):
    whole = load_split(data, "val", keys=("expression", "target_xyz"))
    assert set(whole) == {"expression", "target_xyz"}
    assert whole["expression"].tolist() == [f"the mug {i}" for i in range(5)]
    assert whole["target_xyz"][:, 0].tolist() == [0, 1, 2, 3, 4]
    part = load_split(data, "val", keys=("expression",), limit=4)
    assert part["expression"].tolist() == [f"the mug {i}" for i in range(4)]
    assert load_split(data, "test", keys=("K",))["K"].shape == (1, 3, 3)


def test_camera_of_reads_fx_and_fy_from_their_own_entries():
    K = np.array([[500.0, 0.0, 160.0], [0.0, 400.0, 120.0], [0.0, 0.0, 1.0]])
    cam = camera_of(K, np.eye(4), height=240, width=320)
    assert (cam.intrinsics.fx, cam.intrinsics.fy, cam.intrinsics.cx, cam.intrinsics.cy) == (500.0, 400.0, 160.0, 120.0)
    assert (cam.intrinsics.width, cam.intrinsics.height) == (320, 240)


def test_folders_and_shards_that_cannot_be_read_are_named(tmp_path, data):
    with pytest.raises(DatasetError, match="does not exist; build one with"):
        shard_paths(tmp_path / "nowhere", "val")
    with pytest.raises(DatasetError, match="no train-"):
        shard_paths(data, "train")
    np.savez(tmp_path / "val-0002.npz", rgb=np.zeros((1, 2, 2, 3), np.uint8))
    with pytest.raises(DatasetError, match=r"val-0002.npz.*lacks arrays \['depth'"):
        list(iter_samples(tmp_path, "val"))
    with pytest.raises(DatasetError, match=r"val-0002.npz.*lacks arrays \['mask'\]"):
        load_split(tmp_path, "val", keys=("rgb", "mask"))
    (tmp_path / "val-0003.npz").write_bytes(b"not a zip")
    with pytest.raises(DatasetError, match="cannot read shard"):
        load_split(tmp_path, "val", keys=("rgb",))
    assert manifest(tmp_path) == {}
    (tmp_path / "manifest.json").write_text('{"scenes": 3}')
    assert manifest(tmp_path) == {"scenes": 3}


def test_load_split_stops_reading_shards_once_the_limit_is_reached(data):
    # a shard that cannot be read after the limit is never opened
    (data / "val-0009.npz").write_bytes(b"not a zip")
    got = load_split(data, "val", keys=("expression",), limit=3)  # the first shard holds 3 samples
    assert got["expression"].tolist() == [f"the mug {i}" for i in range(3)]
    with pytest.raises(DatasetError, match="cannot read shard"):
        load_split(data, "val", keys=("expression",), limit=6)


def test_samples_and_cameras_are_float64_whatever_the_shard_stores(tmp_path):
    n = 2
    np.savez(tmp_path / "val-0000.npz", rgb=np.zeros((n, 4, 6, 3), np.uint8), depth=np.ones((n, 4, 6), np.float16),
             mask=np.zeros((n, 4, 6), bool), positive=np.ones(n, bool), expression=np.array(["a", "b"]),
             K=np.tile(np.array([[5, 0, 3], [0, 6, 2], [0, 0, 1]], np.int32), (n, 1, 1)),
             T_world_cam=np.tile(np.eye(4, dtype=np.int32), (n, 1, 1)),
             target_xyz=np.array([[0.1, 0.2, 0.3]] * n, np.float32))
    s = next(iter(iter_samples(tmp_path, "val")))
    assert s.target_xyz.dtype == np.float64 and s.target_xyz[0] == np.float64(np.float32(0.1))
    assert s.camera.T_world_cam.dtype == np.float64
    cam = camera_of(np.array([[5, 0, 3], [0, 6, 2], [0, 0, 1]], np.int32), np.eye(4, dtype=np.int32), 4, 6)
    assert isinstance(cam.intrinsics.fx, float) and cam.T_world_cam.dtype == np.float64
