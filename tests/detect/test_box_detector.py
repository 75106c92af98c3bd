"""lcom.detect.box_detector: a box cut to its object's depth mode, by hand, and the base class's contract."""

import numpy as np
import pytest

from lcom.detect.box_detector import BoxDetector, box_mask, box_pixels, depth_modes
from lcom.model.camera import Camera, Intrinsics, robot_camera_pose
from lcom.model.fan import FanParams, FanTable
from lcom.model.grid import GridMap, Pose
from lcom.model.noise import NoiseParams
from lcom.model.problem import SearchProblem
from lcom.model.projection import mask_to_cell
from lcom.plugin.interfaces import Frame


def test_box_pixels_clip_to_the_image_and_refuse_bad_boxes():
    assert box_pixels((1.2, 2.0, 3.5, 4.0), (10, 10)) == (slice(2, 4), slice(1, 4))
    assert box_pixels((-5, -5, 50, 50), (6, 8)) == (slice(0, 6), slice(0, 8))
    rows, cols = box_pixels((20, 20, 30, 30), (6, 8))  # wholly outside: empty
    assert rows.stop - rows.start == 0 and cols.stop - cols.start == 0
    with pytest.raises(ValueError, match="x1 >= x0"):
        box_pixels((5, 0, 2, 3), (10, 10))
    with pytest.raises(ValueError, match="finite"):
        box_pixels((0, 0, np.nan, 3), (10, 10))


def test_depth_modes_by_hand():
    # 2 cm bins: 30 pixels at 1.01 m (bin 50), 10 at 1.51 m (bin 75), 60 at 2.01 m (bin 100)
    d = np.r_[np.full(30, 1.01), np.full(10, 1.51), np.full(60, 2.01)]
    np.testing.assert_allclose(depth_modes(d, 0.02, 0.1), [1.0, 1.5, 2.0])
    np.testing.assert_allclose(depth_modes(d, 0.02, 0.2), [1.0, 2.0])  # 10 % is below a 20 % share
    np.testing.assert_allclose(depth_modes(d, 0.02, 0.9), [2.0])  # no bin holds 90 %: the largest
    assert depth_modes(np.zeros(0)).size == 0
    with pytest.raises(ValueError, match="bin must be > 0"):
        depth_modes(d, 0.0)


def _scene():
    """A 20×20 depth image: a wall at 3 m, a mug (rows 6-15, columns 6-13) at 1.03-1.1 m, and an occluder at
    0.5 m in the box's left edge (columns 4-5). The mug's box is (4, 4, 16, 16)."""
    depth = np.full((20, 20), 3.0, np.float32)
    depth[6:16, 6:14] = np.linspace(1.03, 1.1, 8)[None, :]
    depth[4:16, 4:6] = 0.5
    return depth


def test_the_box_becomes_the_object_in_its_middle_not_the_wall_behind_or_the_occluder_in_front():
    depth = _scene()
    m = box_mask((4, 4, 16, 16), depth)
    expected = np.zeros_like(m)
    expected[6:16, 6:14] = True
    assert np.array_equal(m, expected)
    # three modes: the occluder (the nearest), the mug, the wall (the most common depth): the middle wins
    d = depth[4:16, 4:16].ravel()
    np.testing.assert_allclose(depth_modes(d), [0.5, 1.04, 3.0], atol=0.021)
    values, counts = np.unique(d, return_counts=True)
    assert values[counts.argmax()] == 3.0


def test_invalid_depth_none_and_boxes_outside_give_an_empty_mask():
    depth = _scene()
    assert not box_mask(None, depth).any()
    assert not box_mask((30, 30, 40, 40), depth).any()
    holes = depth.copy()
    holes[4:16, 4:16] = np.nan
    assert not box_mask((4, 4, 16, 16), holes).any()
    zero = depth.copy()
    zero[6:16, 6:14] = 0.0  # no return: not a valid depth, never in the mask
    assert not box_mask((4, 4, 16, 16), zero)[6:16, 6:14].any()
    with pytest.raises(ValueError, match="HxW"):
        box_mask((0, 0, 2, 2), np.ones((2, 2, 1)))


def test_the_window_follows_its_parameters():
    depth = _scene()
    wide = box_mask((4, 4, 16, 16), depth)
    narrow = box_mask((4, 4, 16, 16), depth, near=0.0, far=0.0)  # one 2 cm bin: 2 or 3 of the mug's 8 columns
    assert narrow.any() and not (narrow & ~wide).any() and 20 <= narrow.sum() <= 30
    assert box_mask((4, 4, 16, 16), depth, far=3.0).sum() > wide.sum()  # reaches back to the wall


GRID = GridMap(np.zeros((12, 12), dtype=np.int8), 0.25)
POSE = Pose(2, 0, 0)  # facing north


class Scripted(BoxDetector):
    def __init__(self, found):
        self.found, self.calls = found, []

    def boxes(self, rgb, expressions):
        self.calls.append(list(expressions))
        return self.found[: len(expressions)] if isinstance(self.found, list) else self.found


def _frame():
    k = Intrinsics.from_fov(20, 20, 90.0)
    cam = Camera(k, robot_camera_pose(POSE, GRID, height=1.0, pitch_deg=0.0))
    return Frame(pose=POSE, rgb=np.zeros((20, 20, 3), np.uint8), depth=_scene(), camera=cam)


def test_detect_projects_the_box_mask_as_a_mask_detector_would_and_detect_many_asks_once():
    frame = _frame()
    problem = SearchProblem(GRID, FanTable(GRID, FanParams(90.0, 0.5, 4.0)), NoiseParams(0.5, 0.6, 0.9))
    det = Scripted([((4, 4, 16, 16), 0.8), (None, 0.2)])
    a, b = det.detect_many(frame, ["the mug", "the cat"], problem)
    assert det.calls == [["the mug", "the cat"]]  # one call for both expressions
    expected = mask_to_cell(box_mask((4, 4, 16, 16), frame.depth), frame.depth, frame.camera, GRID,
                            problem.view(POSE))
    assert a.cell == expected and a.cell is not None and a.confidence == 0.8
    assert b.cell is None and b.confidence == 0.2 and not b.mask.any()
    single = det.detect(frame, "the mug", problem)
    assert single.cell == a.cell and single.confidence == a.confidence


def test_a_boxes_method_that_returns_the_wrong_count_is_named():
    det = Scripted(((1, 1, 2, 2), 0.5))  # a tuple, not one result per expression
    with pytest.raises(ValueError, match=r"Scripted.boxes returned 2 results for 1 expressions"):
        det.segment(np.zeros((4, 4, 3), np.uint8), np.ones((4, 4)), "x")
