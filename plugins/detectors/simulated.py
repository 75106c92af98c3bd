"""Simulated and perfect sensors: detections drawn from the POMDP's own model.

``detector=simulated`` samples z from the LCOM of docs/design.md §4 given the true
target cell, with noise that depends on a confidence c drawn per look: with
probability ``p_high`` the look is "good" (c above the calibration's
threshold, the high bin's noise), else "poor" (c below it, the low bin's
noise). c therefore carries information about accuracy exactly as g_L
assumes, so belief updates with ``noise=dynamic_both`` match the generative
model (the upper bound of docs/design.md §5), while ``noise=static`` does not.

With ``profile=<detector>`` (e.g. ``detector=simulated detector.profile=vild``)
the sensor imitates a trained detector instead: the runner hands it that
detector's fitted calibration, and each look draws its event (TP, wrong
place, miss, false positive, true negative) by the fitted rates, z given the
event, and c from the event's fitted density p(c | e) — the generative model
of ``noise=evidence`` (docs/design.md §4b), so grid experiments run with
realistic confidence.

``detector=perfect`` (:class:`lcom.plugin.reference.PerfectDetector`, owned by the
core because SPL's l_i needs it) reports the target's cell whenever it is in
V and NULL otherwise.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from lcom.api import (
    LCOM,
    Calibration,
    Detection,
    Detector,
    EvidenceModel,
    Frame,
    NoiseModel,
    PerfectDetector,
    Task,
    VoxelEvidenceModel,
    hookimpl,
    yaml_default,
)

from ..checks import number, number_list

HERE = Path(__file__).resolve().parent


def _range(key: str, v) -> list[float]:
    r = number_list(key, v, 2, what="numbers [low, high]")
    if not r[0] <= r[1]:
        raise ValueError(f"{key} must be [low, high] with low <= high, got {v!r}")
    return r


@dataclass
class SimulatedConfig:
    """``detector=simulated``'s options (``detector.<key>=value``): type, default, meaning and check in one place.

    ``calibration`` (the sensor's true noise, and g_L's) is data, not an option: the paper's two Hu-style bins,
    kept in ``simulated.yaml`` beside this file.
    """

    name: str = "simulated"
    p_high: float = 0.5  # probability that a look is "good": c in high_range, the high bin's noise
    # null: the paper's two-bin sensor of the calibration; hu | vild: imitate that detector (its fitted calibration
    # replaces this one; (z, c) drawn from its evidence model, docs/design.md §4b)
    profile: str | None = None
    high_range: list[float] = field(default_factory=lambda: [1.0, 2.0])  # c of a good look: uniform in [low, high]
    low_range: list[float] = field(default_factory=lambda: [0.0, 1.0])  # c of a poor look
    calibration: Any = yaml_default(HERE / "simulated.yaml")

    def __post_init__(self) -> None:
        number("detector.p_high", self.p_high, 0.0, 1.0, "a probability in [0, 1]")
        if self.profile is not None and not (isinstance(self.profile, str) and self.profile.isidentifier()):
            raise ValueError(f"detector.profile must be a detector's name (e.g. vild, hu) or null, got {self.profile!r}")
        self.high_range = _range("detector.high_range", self.high_range)
        self.low_range = _range("detector.low_range", self.low_range)


@dataclass
class PerfectConfig:
    """``detector=perfect``: no options; its ``calibration`` (σ 0.05, TPR = TNR = 1) is in ``perfect.yaml``."""

    name: str = "perfect"
    calibration: Any = yaml_default(HERE / "perfect.yaml")


class SimulatedDetector(Detector):
    """Samples (z, c) from the model; needs only the privileged target cell."""

    needs_images = False
    independent_repeats = True  # every look is a fresh sample
    dims = (2, 3)  # 2D, and 3D over voxels (docs/design.md §11)

    def __init__(self, **options):
        """Keyword options: the fields of :class:`SimulatedConfig` (their defaults and checks live there)."""
        options.pop("name", None)
        options.setdefault("calibration", None)  # set by the runner through set_calibration, not read here
        cfg = SimulatedConfig(**options)
        self.p_high = float(cfg.p_high)
        self.high_range, self.low_range = tuple(cfg.high_range), tuple(cfg.low_range)
        self.profile = cfg.profile
        self._evidence = None  # EvidenceParams when imitating a detector's fitted statistics
        self._ev_model: EvidenceModel | None = None
        self._voxel_ev: VoxelEvidenceModel | None = None
        self._true_noise: NoiseModel | None = None
        self._rng = np.random.default_rng(0)
        self._lcom: LCOM | None = None

    def set_calibration(self, calibration: Calibration) -> None:
        """The runner passes the detector's own ``calibration`` config section here.

        The sensor's true noise is that calibration read with dynamic_both semantics,
        or, with a ``profile``, its fitted evidence model.
        """
        self._true_noise = NoiseModel(calibration, "dynamic_both", "reported")
        if self.profile is not None:
            if calibration.evidence is None:
                from lcom.api import FIT_COMMAND

                raise ValueError(
                    f"detector.profile={self.profile!r} has no fitted evidence densities (calibration.evidence); "
                    f"fit them with `{FIT_COMMAND.replace('<name>', self.profile)}`"
                )
            self._evidence = calibration.evidence
            return
        lo, hi = self.low_range, self.high_range
        if not (lo[1] <= calibration.threshold <= hi[0]):
            raise ValueError(
                f"confidence ranges low={lo} high={hi} must straddle the calibration threshold {calibration.threshold}"
            )

    def reset(self, task: Task, seed: int) -> None:
        self._rng = np.random.default_rng(seed)
        self._lcom = None
        self._ev_model = None

    def detect(self, frame: Frame, language: str, problem) -> Detection:
        if frame.target_cell is None:
            raise ValueError("the simulated sensor needs the true target cell in the frame (Frame.target_cell)")
        if self._true_noise is None:
            raise ValueError("the simulated sensor has no calibration; set detector.calibration in the config")
        if getattr(problem, "table", None) is not None:  # a search in 3D (a SearchProblem3D)
            return self._detect_voxel(frame, problem)
        if self._lcom is None or self._lcom.problem is not problem:
            self._lcom = LCOM(problem)
        if self._evidence is not None:
            if self._ev_model is None or self._ev_model.problem is not problem:
                self._ev_model = EvidenceModel(problem, self._evidence, self._lcom)
            z, c, event = self._ev_model.sample(frame.pose, frame.target_cell, self._rng)
            return Detection(z, c, info={"event": event})
        good = self._rng.random() < self.p_high
        lo, hi = self.high_range if good else self.low_range
        c = float(self._rng.uniform(lo, hi))
        noise = self._true_noise(c)
        z = self._lcom.sample(frame.pose, frame.target_cell, noise, self._rng)
        return Detection(z, c, info={"true_sigma": noise.sigma, "true_tpr": noise.tpr, "true_tnr": noise.tnr})


    def _detect_voxel(self, frame: Frame, problem) -> Detection:
        """(z, c) in 3D: c drawn as in 2D, z ~ the voxel LCOM p(z | o = the true voxel, r) with c's noise."""
        if frame.target_voxel is None:
            raise ValueError("the simulated sensor in 3D needs the true target voxel in the frame (Frame.target_voxel)")
        if self._evidence is not None:  # a profile: (z, c) from its fitted evidence model, over voxels
            if self._voxel_ev is None or self._voxel_ev.lcom is not problem.lcom:
                self._voxel_ev = VoxelEvidenceModel(problem.lcom, self._evidence)
            z, c, event = self._voxel_ev.sample(frame.pose, frame.target_voxel, self._rng)
            return Detection(z, c, info={"event": event})
        good = self._rng.random() < self.p_high
        lo, hi = self.high_range if good else self.low_range
        c = float(self._rng.uniform(lo, hi))
        noise = self._true_noise(c)
        z = problem.lcom.sample(frame.pose, frame.target_voxel, noise, self._rng)
        return Detection(z, c, info={"true_sigma": noise.sigma, "true_tpr": noise.tpr, "true_tnr": noise.tnr})


@hookimpl
def lcom_register_detectors(register):
    # structured configs: types checked at compose time, values by the dataclasses; calibrations from the YAMLs
    register("simulated", SimulatedDetector, description="samples (z, c) from the LCOM model given the true cell",
             config=SimulatedConfig)
    register("perfect", PerfectDetector, description="noise-free: the target's cell whenever it is in V",
             config=PerfectConfig)
