"""lcom.detect.mask_detector: the frame checks, depth alignment and h_L = projection ∘ segment, on frames made by hand."""

import numpy as np
import pytest

from lcom.detect.mask_detector import FrameError, MaskDetector, aligned_depth, check_frame
from lcom.model.camera import Camera, Intrinsics, robot_camera_pose
from lcom.model.fan import FanParams, FanTable
from lcom.model.grid import GridMap, Pose
from lcom.model.noise import NoiseParams
from lcom.model.problem import SearchProblem
from lcom.plugin.interfaces import Frame

GRID = GridMap(np.zeros((12, 12), dtype=np.int8), 0.25)
POSE = Pose(2, 0, 0)  # facing north; the camera at (0.625, 0.125, 1.0) (tests/model/test_projection.py's level case)
K4 = Intrinsics.from_fov(4, 4, 90.0)  # f = 2, cx = cy = 1.5


def _cam(k=K4):
    return Camera(k, robot_camera_pose(POSE, GRID, height=1.0, pitch_deg=0.0))


def _frame(h=4, w=4, **kw):
    k = Intrinsics(2.0, 2.0, (w - 1) / 2, (h - 1) / 2, w, h)
    args = {"rgb": np.zeros((h, w, 3), np.uint8), "depth": np.ones((h, w), np.float32), "camera": _cam(k)}
    return Frame(pose=POSE, **{**args, **kw})


class Scripted(MaskDetector):
    """Returns a fixed mask and confidence; remembers what it was given."""

    def __init__(self, mask, confidence):
        self.mask, self.confidence, self.calls = mask, confidence, []

    def segment(self, rgb, depth, language):
        self.calls.append((rgb, depth, language))
        return self.mask, self.confidence


def _problem():
    return SearchProblem(GRID, FanTable(GRID, FanParams(90.0, 0.5, 4.0)), NoiseParams(0.5, 0.6, 0.9))


def test_good_frames_pass_the_check():
    check_frame(_frame())
    check_frame(_frame(3, 5))  # not square: rows are the height
    check_frame(_frame(depth=np.ones((4, 4), np.float64)))  # any float depth
    dk = Intrinsics(1.0, 1.0, 0.5, 1.0, 2, 3)  # a separate 2-wide, 3-high depth camera
    check_frame(_frame(depth=np.ones((3, 2), np.float32), depth_camera=Camera(dk, np.eye(4))))


@pytest.mark.parametrize("change, says", [
    ({"rgb": None}, "needs RGB-D frames with a camera"),
    ({"depth": None}, "needs RGB-D frames with a camera"),
    ({"camera": None}, "needs RGB-D frames with a camera"),
    ({"rgb": np.zeros((3, 5), np.uint8)}, "rgb must be uint8 HxWx3, got uint8 (3, 5)"),
    ({"rgb": np.zeros((3, 5, 4), np.uint8)}, "rgb must be uint8 HxWx3, got uint8 (3, 5, 4)"),
    ({"rgb": np.zeros((3, 5, 3), np.float32)}, "rgb must be uint8 HxWx3, got float32 (3, 5, 3)"),
    ({"depth": np.ones((3, 5, 1), np.float32)}, "depth must be an HxW float image in metres, got float32 (3, 5, 1)"),
    ({"depth": np.ones((3, 5), np.uint16)}, "depth must be an HxW float image in metres, got uint16 (3, 5)"),
    ({"depth": np.ones((5, 3), np.float32)}, "depth shape (5, 3) does not match rgb (3, 5)"),
    ({"depth": np.ones((3, 5), np.float32), "depth_camera": Camera(Intrinsics(1, 1, 1, 1, 3, 5), np.eye(4))},
     "depth is 5x3 but depth_camera's intrinsics are 3x5"),
    ({"camera": Camera(Intrinsics(2, 2, 1, 2, 3, 5), np.eye(4))}, "camera intrinsics are 3x5 but the image is 5x3"),
])
def test_bad_frames_are_refused_naming_what_is_wrong(change, says):
    frame = _frame(3, 5, **change)
    with pytest.raises(FrameError) as e:
        check_frame(frame)
    assert says in str(e.value)


def test_aligned_depth_is_the_frames_own_without_a_depth_camera_and_registered_with_one():
    f = _frame()
    assert aligned_depth(f) is f.depth
    # RGB camera = the world frame; the depth camera 1 m ahead of it on its axis, same 3x3 intrinsics
    # (f = 2, c = 1): a depth pixel (u, v) at 2 m is p = ((u - 1), (v - 1), 2), in the RGB camera (u - 1, v - 1, 3),
    # which projects to u' = 2 (u - 1) / 3 + 1 → rint: the same pixel, at z = 3 m.
    k = Intrinsics(2.0, 2.0, 1.0, 1.0, 3, 3)
    T_depth = np.eye(4)
    T_depth[2, 3] = 1.0
    frame = Frame(pose=POSE, rgb=np.zeros((3, 3, 3), np.uint8), depth=np.full((3, 3), 2.0, np.float32),
                  camera=Camera(k, np.eye(4)), depth_camera=Camera(k, T_depth))
    got = aligned_depth(frame)
    assert got.shape == (3, 3) and np.allclose(got, 3.0)


def test_detect_projects_the_mask_through_the_aligned_depth():
    # tests/model/test_projection.py's level case: pixels (3, 1) and (3, 2) at 2 m from the pose's camera → cell (8, 8)
    mask = np.zeros((4, 4), int)
    mask[1, 3] = mask[2, 3] = 1  # any truthy mask
    depth = np.full((4, 4), 9.0, np.float32)
    depth[1, 3] = depth[2, 3] = 2.0
    rgb = np.full((4, 4, 3), 7, np.uint8)
    frame = Frame(pose=POSE, rgb=rgb, depth=depth, camera=_cam())
    det = Scripted(mask, np.float32(0.75))
    d = det.detect(frame, "the red mug", _problem())
    assert d.cell == (8, 8) and d.confidence == 0.75 and type(d.confidence) is float
    assert d.mask.dtype == bool and d.mask.sum() == 2 and d.mask[1, 3]
    (got_rgb, got_depth, language), = det.calls
    assert got_rgb is rgb and got_depth is depth and language == "the red mug"
    assert MaskDetector.needs_images is True


def test_detect_with_an_empty_mask_is_null_with_its_confidence():
    frame = _frame()
    d = Scripted(np.zeros((4, 4), bool), 0.125).detect(frame, "mug", _problem())
    assert d.cell is None and d.confidence == 0.125 and d.mask is not None and not d.mask.any()


def test_detect_segments_the_registered_depth_with_a_depth_camera():
    k = Intrinsics(2.0, 2.0, 1.0, 1.0, 3, 3)
    T_depth = np.eye(4)
    T_depth[2, 3] = 1.0
    frame = Frame(pose=POSE, rgb=np.zeros((3, 3, 3), np.uint8), depth=np.full((3, 3), 2.0, np.float32),
                  camera=Camera(k, np.eye(4)), depth_camera=Camera(k, T_depth))
    det = Scripted(np.zeros((3, 3), bool), 0.5)
    det.detect(frame, "mug", _problem())
    assert np.allclose(det.calls[0][1], 3.0)  # registered into the RGB camera, not the raw 2 m


@pytest.mark.parametrize("language", ["", "   ", None])
def test_detect_refuses_an_empty_expression_and_a_bad_frame(language):
    det = Scripted(np.zeros((4, 4), bool), 0.5)
    with pytest.raises(ValueError, match="the language expression is empty"):
        det.detect(_frame(), language, _problem())
    with pytest.raises(FrameError):
        det.detect(_frame(rgb=None), "mug", _problem())
    assert det.calls == []


def test_keep_component_keeps_the_blob_with_the_highest_total_or_the_peak():
    from lcom.detect.mask_detector import keep_component

    s = np.zeros((5, 9))
    s[1:4, 0:3] = 1.0  # a 3×3 blob of total 9
    s[2, 6] = 5.0  # a one-pixel blob holding the peak, total 5
    mask = s > 0
    total = keep_component(mask, s, "total")
    assert total.sum() == 9 and total[2, 1] and not total[2, 6]
    peak = keep_component(mask, s, "peak")
    assert peak.sum() == 1 and peak[2, 6]
    assert np.array_equal(keep_component(mask, s, "all"), mask)
    one = np.zeros_like(mask)
    one[0, 0] = True
    assert np.array_equal(keep_component(one, s, "total"), one)  # a single component stays as it is
    with pytest.raises(ValueError, match="component must be one of total, peak, all"):
        keep_component(mask, s, "biggest")
