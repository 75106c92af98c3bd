"""``viz=rerun``: a live view of a search in Rerun (``rerun-sdk``), or an ``.rrd`` file to open later.

Entities (timeline ``step``, one tick per action):

* ``map/occupancy``  the grid (free / furniture / wall), static; north at the top
* ``map/belief``     the belief b(o) as a heat image over the map
* ``map/robot``      the robot's cell and heading (an arrow); ``map/fan`` the cells of V(r)
* ``map/target``     the true object's cell (when known); ``map/detection`` z of the last Look
* ``camera/rgb``, ``camera/depth``, ``camera/mask``  the Look's images and the detector's mask
* ``log``            the action, z, c and g_L's noise as text

``python -m lcom viz=rerun`` writes ``<run dir>/viz/<task>_r<repeat>.rrd``
(``rerun FILE`` opens it); ``viz_spawn=true`` streams to a viewer it starts.
Map points are in map-image pixels: cell (x, y) is drawn at column x + ½,
row (H − 1 − y) + ½.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

_OCCUPANCY_RGB = {0: (235, 235, 235), 1: (150, 110, 70), 2: (40, 40, 40)}  # FREE, FURNITURE, WALL


def heat(values: np.ndarray) -> np.ndarray:
    """A float H×W image → uint8 RGB (black → red → yellow → white), scaled to its maximum."""
    v = np.asarray(values, dtype=np.float64)
    m = float(v.max()) if v.size and v.max() > 0 else 1.0
    x = np.clip(v / m, 0, 1)
    rgb = np.stack([np.clip(3 * x, 0, 1), np.clip(3 * x - 1, 0, 1), np.clip(3 * x - 2, 0, 1)], -1)
    return (rgb * 255).round().astype(np.uint8)


class RerunView:
    """An episode observer (see :func:`lcom.run.episode.run_episode`) that logs to Rerun."""

    def __init__(self, path: str | os.PathLike | None = None, spawn: bool = False, name: str = "lcom", rr=None):
        if rr is None:
            try:
                import rerun as rr
            except ImportError:
                raise ImportError("viz=rerun needs the Rerun SDK: pip install 'lcom[viz]' (rerun-sdk)") from None
        self.rr = rr
        self.rec = rr.RecordingStream(name)
        if spawn:
            self.rec.spawn()
        else:
            if path is None:
                raise ValueError("RerunView needs a path to save to, or spawn=True")
            Path(path).parent.mkdir(parents=True, exist_ok=True)
            self.rec.save(str(path))
        self.grid = self.problem = self.target = None

    def _pt(self, cell) -> list[float]:
        return [cell[0] + 0.5, self.grid.height - 1 - cell[1] + 0.5]

    def _img(self, flat: np.ndarray) -> np.ndarray:
        return np.asarray(flat).reshape(self.grid.height, self.grid.width)[::-1]

    def episode(self, task, problem, seed: int, belief: np.ndarray, prior=None) -> None:
        rr = self.rr
        self.grid, self.problem = problem.grid, problem
        self.target = tuple(task.target_cell) if task.target_cell is not None else None
        occ = np.zeros((self.grid.height, self.grid.width, 3), np.uint8)
        for k, c in _OCCUPANCY_RGB.items():
            occ[np.asarray(self.grid.cells)[::-1] == k] = c
        self.rec.log("map/occupancy", rr.Image(occ), static=True)
        self.rec.log("log", rr.TextLog(f"{task.task_id}: find {task.language!r} (seed {seed})"), static=True)
        if self.target is not None:
            self.rec.log("map/target", rr.Points2D([self._pt(self.target)], radii=0.45, colors=[(0, 200, 255)]),
                         static=True)
        self.rec.set_time("step", sequence=0)
        self.rec.log("map/belief", rr.Image(heat(self._img(belief))))

    def frame(self, t: int, frame) -> None:
        rr = self.rr
        self.rec.set_time("step", sequence=int(t))
        if frame.rgb is not None:
            self.rec.log("camera/rgb", rr.Image(frame.rgb))
        if frame.depth is not None:
            self.rec.log("camera/depth", rr.DepthImage(np.asarray(frame.depth, np.float32), meter=1.0))

    def step(self, record: dict, belief: np.ndarray, detection=None) -> None:
        rr = self.rr
        t = int(record.get("t", 0))
        self.rec.set_time("step", sequence=t + 1)
        self.rec.log("map/belief", rr.Image(heat(self._img(belief))))
        x, y, th = record["pose"]
        dx, dy = [(0, -0.8), (0.8, 0), (0, 0.8), (-0.8, 0)][int(th)]  # N E S W in image axes (rows grow south)
        self.rec.log("map/robot", rr.Arrows2D(origins=[self._pt((x, y))], vectors=[[dx, dy]], colors=[(0, 255, 0)]))
        fan = self.problem.view((x, y, th)) if self.problem is not None else []
        w = self.grid.width
        pts = [self._pt((int(i) % w, int(i) // w)) for i in np.asarray(fan).ravel()]
        self.rec.log("map/fan", rr.Points2D(pts, radii=0.2, colors=[(0, 255, 0, 90)]))
        z = record.get("z")
        if record.get("action") == "Look":
            self.rec.log("map/detection", rr.Points2D([self._pt(z)] if z else [], radii=0.35, colors=[(255, 0, 255)]))
            if detection is not None and detection.mask is not None:
                self.rec.set_time("step", sequence=t)
                self.rec.log("camera/mask", rr.SegmentationImage(np.asarray(detection.mask, np.uint8)))
                self.rec.set_time("step", sequence=t + 1)
        text = f"t={t} {record.get('action')}"
        if "c" in record:
            text += f"  z={z} c={record['c']:.3f} σ={record.get('sigma')} tpr={record.get('tpr')} tnr={record.get('tnr')}"
        self.rec.log("log", rr.TextLog(text))

    def close(self) -> None:
        try:
            self.rec.flush()
        finally:
            self.rec.disconnect()
