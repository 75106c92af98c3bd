"""The perfect sensor: SPL's reference searcher (docs/design.md §6, §7).

SPL needs l_i, the length of a good search for task i; lcom takes it from a
search with a noise-free detector that reports the target's cell whenever it
is in the fan region V and NULL otherwise. It is part of the metric, so the
core owns it; the simulated-sensor plugin registers it as ``detector=perfect``
for direct use.
"""

from __future__ import annotations

from lcom.model.noise import NoiseParams
from lcom.plugin.interfaces import Detection, Detector, Frame

#: the perfect sensor's g_L (static): σ small, no false positives or misses
PERFECT_NOISE = NoiseParams(0.05, 1.0, 1.0)


class PerfectDetector(Detector):
    """z = the target's cell if it is in V, else NULL; confidence 1 (in 3D: the target's voxel, V its volume)."""

    needs_images = False
    dims = (2, 3)  # searches it supports: 2D, and 3D over voxels (docs/design.md §11)

    def detect(self, frame: Frame, language: str, problem) -> Detection:
        if getattr(problem, "table", None) is not None:  # a search in 3D: lcom.model.problem3d.SearchProblem3D
            if frame.target_voxel is None:
                raise ValueError("the perfect sensor in 3D needs the true target voxel in the frame (Frame.target_voxel)")
            seen = problem.table.contains(frame.pose, frame.target_voxel)
            return Detection(tuple(frame.target_voxel) if seen else None, 1.0)
        if frame.target_cell is None:
            raise ValueError("the perfect sensor needs the true target cell in the frame (Frame.target_cell)")
        seen = problem.fan.contains(frame.pose, frame.target_cell)
        return Detection(tuple(frame.target_cell) if seen else None, 1.0)
