"""lcom.plugin.reference: the perfect sensor (SPL's reference searcher) on a fan worked out by hand."""

import numpy as np
import pytest

from lcom.model.fan import FanParams, FanTable
from lcom.model.grid import GridMap, Pose
from lcom.model.problem import SearchProblem
from lcom.plugin.interfaces import Frame
from lcom.plugin.reference import PERFECT_NOISE, PerfectDetector

# 6 x 3 cells of 1 m; a fan of 90° from 0.5 m to 2.5 m
GRID = GridMap(np.zeros((3, 6), dtype=np.int8), 1.0)
PROBLEM = SearchProblem(GRID, FanTable(GRID, FanParams(90.0, 0.5, 2.5)), PERFECT_NOISE)


def test_the_target_is_reported_exactly_when_it_is_in_the_fan():
    det = PerfectDetector()
    east = Pose(0, 1, 1)  # at (0, 1) facing east: (1, 1) and (2, 1) straight ahead are in V, (0, 2) beside is not
    d = det.detect(Frame(pose=east, target_cell=[2, 1]), "the mug", PROBLEM)
    assert d.cell == (2, 1) and type(d.cell) is tuple and d.confidence == 1.0
    for target in [(0, 2), (5, 1)]:  # beside the robot; beyond the range
        d = det.detect(Frame(pose=east, target_cell=target), "the mug", PROBLEM)
        assert d.cell is None and d.confidence == 1.0
    west = Pose(0, 1, 3)  # facing the map's edge: sees nothing, not even (2, 1)
    assert det.detect(Frame(pose=west, target_cell=(2, 1)), "the mug", PROBLEM).cell is None


def test_the_perfect_sensor_needs_the_truth_and_no_images():
    assert PerfectDetector.needs_images is False
    with pytest.raises(ValueError, match=r"^the perfect sensor needs the true target cell in the frame \(Frame.target_cell\)$"):
        PerfectDetector().detect(Frame(pose=Pose(0, 1, 1)), "the mug", PROBLEM)
    assert (PERFECT_NOISE.tpr, PERFECT_NOISE.tnr) == (1.0, 1.0)  # no misses, no false positives
