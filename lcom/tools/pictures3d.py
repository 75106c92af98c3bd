"""``python -m lcom.pictures`` for a search in 3D (``env.dims=3``): the voxel belief replayed from the trace,
drawn as its 2D marginal Σ_k b(x, y, k) over the top-down map.

As in 2D (:mod:`lcom.tools.pictures`), the belief is recomputed from the trace: each Look's z (a voxel or
null) and c through the run's voxel observation model — the LCOM at the noise g_L chose, or the evidence
model — and each failed Find(X, Y, Z) zeroing its voxel; the replayed entropy is checked against the logged
one. A panel shows the marginal, the 2D footprint of the visible volume V(r) (the cells under its voxels),
the robot's heading, the detection's cell and the object's; its title gives the step, the camera's pitch and
height, and c.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lcom.model.frustum import Pose3
from lcom.model.noise import NoiseParams
from lcom.model.voxel_belief import VoxelBelief
from lcom.model.voxel_observation import VoxelEvidenceModel
from lcom.run.episode import run_task
from lcom.run.episode3d import problem3d
from lcom.run.factory import build_search
from lcom.run.rundir import EPISODES


class Footprint:
    """The cells under a 3D pose's visible volume, with the 2D fan's ``cells(pose)`` interface for drawing."""

    def __init__(self, table):
        self.table = table

    def cells(self, pose) -> np.ndarray:
        vm = self.table.vmap
        return np.unique(self.table.voxels(Pose3(*(int(v) for v in pose))) % vm.grid.n_cells)


def replay3d(cfg, rec: dict, run_dir, error) -> dict:
    """The task, the view footprints and the belief's 2D marginal after every step of a 3D episode."""
    search = build_search(cfg, env=True, detector=False, planner=False)
    noise = search.noise
    try:
        task = run_task(search.env, int(cfg.seed), rec["task_id"], Path(run_dir) / EPISODES)
    finally:
        search.env.close()
    if task is None:
        raise error(f"the environment no longer makes task {rec['task_id']!r} from seed {cfg.seed}")
    problem = problem3d(search, task, search.detector_class, noise)  # repeats_informative reads a class attribute
    ev = VoxelEvidenceModel(problem.lcom, noise.evidence) if noise.evidence is not None else None
    belief = VoxelBelief(problem.vmap)
    informative = problem.repeat_looks_informative
    frames, logged, ours = [belief.marginal().copy()], [], []
    for step in rec["trace"]:
        a = step["action"]
        pose = tuple(int(v) for v in step["pose"])
        if a == "Look":
            z = tuple(int(v) for v in step["z"]) if step.get("z") is not None else None
            if not step.get("repeat") or informative:
                p3 = Pose3(*pose)
                belief.update(ev.likelihood(p3, z, float(step["c"])) if ev is not None else
                              problem.lcom.likelihood(p3, z, NoiseParams(step["sigma"], step["tpr"], step["tnr"])))
        elif a.startswith("Find(") and step.get("reward", 0) < 0:
            belief.zero(tuple(int(v) for v in a[5:-1].split(",")))
        frames.append(belief.marginal().copy())
        logged.append(step.get("entropy"))
        ours.append(round(belief.entropy(), 6))
    return {"task": task, "fan": Footprint(problem.table), "record": rec, "beliefs": frames,
            "entropy_logged": logged, "entropy_replayed": ours, "dims": 3}
