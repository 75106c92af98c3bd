"""The search POMDP of docs/design.md §2 as one object planners and detectors share."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from lcom.model.evidence import EvidenceParams
from lcom.model.fan import FanParams, FanTable
from lcom.model.grid import GridMap, Pose
from lcom.model.noise import NoiseParams

#: γ of the paper's PO-UCT (docs/design.md §8); the run's ``discount`` default (lcom.run.config)
DISCOUNT = 0.9
#: δ, the null event's additive smoothing (docs/design.md §4); the run's ``delta`` default
DELTA = 1e-3


@dataclass(frozen=True)
class Rewards:
    """R: Move −2, Look −1, Find +1000 at o_d, −1000 elsewhere (paper §IV-A)."""

    move: float = -2.0
    look: float = -1.0
    find_success: float = 1000.0
    find_failure: float = -1000.0


@dataclass(eq=False)
class SearchProblem:
    """Map M, fan table V(·), the fixed planning sensor model, R and γ.

    ``planning_noise`` is the static sensor model planners simulate with;
    ``delta`` is the additive smoothing δ of the null event (docs/design.md §4).
    ``repeat_looks_informative`` is False when a second look from a pose in
    ``belief.looked`` adds nothing (the belief update skips it): planners
    should then value such a Look at its cost only. ``evidence`` is the
    fitted (z, c) model of docs/design.md §4b when the belief is updated with
    it (``noise=evidence``), else None: planners may simulate looks with it.
    """

    grid: GridMap
    fan: FanTable
    planning_noise: NoiseParams
    rewards: Rewards = field(default_factory=Rewards)
    discount: float = DISCOUNT
    delta: float = DELTA
    repeat_looks_informative: bool = True
    evidence: EvidenceParams | None = None

    @classmethod
    def build(cls, grid: GridMap, fan_params: FanParams, planning_noise: NoiseParams, **kw) -> SearchProblem:
        return cls(grid, FanTable(grid, fan_params), planning_noise, **kw)

    def view(self, pose: Pose) -> np.ndarray:
        """Flat cell indices of V(pose)."""
        return self.fan.cells(pose)
