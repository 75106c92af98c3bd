"""g_L: the detector's confidence c → the noise (σ, ε_TPR, ε_TNR) of one observation.

docs/design.md §5. The paper bins c at a threshold:

* Hu-style segmenter: c ≥ 1    → (ε_TPR 0.7, σ 0.6), else (0.5, 1.0); ε_TNR fixed.
* ViLD:               c ≥ 0.25 → (ε_TNR 0.1, σ 1.0), else (0.3, 2.0); ε_TPR fixed.

Ablations (``noise=`` in Hydra): ``static`` (the detector's measured values,
fixed), ``dynamic_sigma`` (σ from the bin), ``dynamic_eps`` (ε_TPR and ε_TNR
from the bin), ``dynamic_tpr`` / ``dynamic_tnr`` (one ε from the bin: the
paper's dynamic ε for Hu and for ViLD respectively), ``dynamic_both``. The values come from the detector's ``calibration`` config
section, so every detector carries its own defaults.

Beyond the paper (its future work): ``calibrated`` reads σ, ε_TPR and ε_TNR
off continuous curves over c, fitted on validation data by
``python -m lcom.stats`` (``calibration.curve``: increasing ``confidence``
knots with one value of each parameter per knot; linear interpolation,
clamped at the ends).

A null observation (empty mask) still has a confidence; ``null_policy`` says
what g_L does with it: ``low_bin`` (the paper: a null falls into the
low-confidence bin), ``reported`` (bin the reported confidence like any
other) or ``static`` (use the static values).

``evidence`` is not a g_L: the observation is the pair (z, c), and the
belief update uses :class:`lcom.model.observation_model.EvidenceModel` with the densities
p(c | e) fitted in ``calibration.evidence`` (docs/design.md §4b). The noise
it reports per look (for traces and planners that need one) is the static one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Mapping, Sequence

import numpy as np

from lcom.model.evidence import ConfidenceError, EvidenceParams  # ConfidenceError: also lcom.model.noise's

#: what g_L does with a NULL's confidence unless told otherwise: the one default (NoiseConfig reads it)
DEFAULT_NULL_POLICY = "reported"
MODES = ("static", "dynamic_sigma", "dynamic_eps", "dynamic_tpr", "dynamic_tnr", "dynamic_both", "calibrated",
         "evidence")
#: which of (σ, ε_TPR, ε_TNR) each dynamic mode takes from the confidence bin; the rest stay static
DYNAMIC_KEYS = {"dynamic_sigma": ("sigma",), "dynamic_eps": ("tpr", "tnr"), "dynamic_tpr": ("tpr",),
                "dynamic_tnr": ("tnr",), "dynamic_both": ("sigma", "tpr", "tnr")}
NULL_POLICIES = ("low_bin", "reported", "static")


@dataclass(frozen=True)
class NoiseParams:
    """Noise of one observation: σ (variance, cell units), ε_TPR, ε_TNR."""

    sigma: float
    tpr: float
    tnr: float

    def __post_init__(self) -> None:
        if not (self.sigma > 0 and math.isfinite(self.sigma)):
            raise ValueError(f"sigma must be a positive variance in cell units, got {self.sigma}")
        for k in ("tpr", "tnr"):
            v = getattr(self, k)
            if not 0.0 <= v <= 1.0:
                raise ValueError(f"{k} must be a probability in [0, 1], got {v}")


@dataclass(frozen=True)
class Calibration:
    """A detector's g_L values: static fallbacks plus two confidence bins."""

    static: NoiseParams
    threshold: float
    high: Mapping[str, float] = field(default_factory=dict)  # keys among sigma/tpr/tnr
    low: Mapping[str, float] = field(default_factory=dict)
    curve: Mapping[str, Sequence[float]] | None = None  # confidence knots + sigma/tpr/tnr per knot
    evidence: EvidenceParams | None = None  # noise=evidence: event rates and p(c | e) (lcom.model.evidence)
    #: noise=evidence, a correlated object's looks (``correlated=``): the same detector's rates and densities
    #: fitted on *its* looks (``calibration.correlated.evidence``, docs/design.md §10); None → ``evidence``
    correlated_evidence: EvidenceParams | None = None

    @classmethod
    def from_config(cls, cfg: Mapping, detector: str = "<name>") -> Calibration:
        try:
            static = NoiseParams(**dict(cfg["static"]))
            curve = cfg.get("curve")
            if curve is not None:
                curve = {k: [float(v) for v in vals] for k, vals in dict(curve).items()}
                _check_curve(curve)
            ev = cfg.get("evidence")
            ev = EvidenceParams.from_config(ev, detector) if ev is not None else None
            corr = cfg.get("correlated") or {}
            if not isinstance(corr, Mapping) or set(corr) - {"evidence"}:
                raise ValueError("calibration.correlated may hold only evidence: the densities python -m lcom.stats "
                                 "fits on a correlated object's looks (--looks correlated)")
            corr_ev = corr.get("evidence")
            corr_ev = EvidenceParams.from_config(corr_ev, detector) if corr_ev is not None else None
            cal = cls(static, float(cfg["threshold"]), dict(cfg.get("high", {})), dict(cfg.get("low", {})), curve, ev,
                      corr_ev)
        except KeyError as e:
            raise ValueError(
                f"detector calibration is missing {e.args[0]!r}; it needs static: {{sigma, tpr, tnr}}, "
                "threshold, high: {...}, low: {...}"
            ) from None
        for b in (cal.high, cal.low):
            extra = set(b) - {"sigma", "tpr", "tnr"}
            if extra:
                raise ValueError(f"calibration bins may set only sigma/tpr/tnr, got {sorted(extra)}")
        return cal


def _check_curve(curve: Mapping[str, Sequence[float]]) -> None:
    knots = curve.get("confidence")
    if not knots or len(knots) < 2:
        raise ValueError("calibration.curve needs at least two 'confidence' knots")
    if any(b <= a for a, b in zip(knots, knots[1:])):
        raise ValueError(f"calibration.curve confidence knots must increase strictly, got {list(knots)}")
    for k in ("sigma", "tpr", "tnr"):
        vals = curve.get(k)
        if vals is None or len(vals) != len(knots):
            raise ValueError(f"calibration.curve.{k} needs one value per confidence knot ({len(knots)})")


class NoiseModel:
    """g_L(c) for one detector calibration and one ablation mode."""

    def __init__(self, calibration: Calibration, mode: str = "dynamic_both", null_policy: str = DEFAULT_NULL_POLICY,
                 detector: str = "<name>"):
        if mode not in MODES:
            raise ValueError(f"unknown noise mode {mode!r}; choose one of {', '.join(MODES)}")
        if mode == "evidence" and calibration.evidence is None:
            EvidenceParams.from_config(None, detector)  # raises: names the command that fits the densities
        if mode == "calibrated" and calibration.curve is None:
            raise ValueError(
                "noise=calibrated needs calibration.curve in the detector's config; "
                "fit one on validation data with `python -m lcom.stats`"
            )
        if null_policy not in NULL_POLICIES:
            raise ValueError(f"unknown null_policy {null_policy!r}; choose one of {', '.join(NULL_POLICIES)}")
        self.calibration, self.mode, self.null_policy = calibration, mode, null_policy

    def __call__(self, confidence: float, is_null: bool = False) -> NoiseParams:
        """Return (σ, ε_TPR, ε_TNR) for a look with confidence c."""
        c = float(confidence)
        if not math.isfinite(c):
            raise ConfidenceError(
                f"detector confidence must be a finite number, got {confidence!r}; fix the detector's scoring"
            )
        cal = self.calibration
        if self.mode in ("static", "evidence") or (is_null and self.null_policy == "static"):
            return cal.static
        if self.mode == "calibrated":
            curve = cal.curve
            assert curve is not None
            at = curve["confidence"][0] if (is_null and self.null_policy == "low_bin") else c
            return NoiseParams(*(float(np.interp(at, curve["confidence"], curve[k])) for k in ("sigma", "tpr", "tnr")))
        if is_null and self.null_policy == "low_bin":
            b = cal.low
        else:
            b = cal.high if c >= cal.threshold else cal.low
        return replace(cal.static, **{k: float(b[k]) for k in DYNAMIC_KEYS[self.mode] if k in b})

    @property
    def planning_params(self) -> NoiseParams:
        """The fixed sensor model planners plan with (the static values)."""
        return self.calibration.static


    @property
    def evidence(self) -> EvidenceParams | None:
        """The evidence model's parameters when mode is ``evidence`` (else None)."""
        return self.calibration.evidence if self.mode == "evidence" else None

    @property
    def correlated_evidence(self) -> EvidenceParams | None:
        """The evidence model's parameters for a correlated object's looks when mode is ``evidence``: those fitted
        on its own looks where the calibration has them, else the target's (else None)."""
        if self.mode != "evidence":
            return None
        return self.calibration.correlated_evidence or self.calibration.evidence


def make_noise_model(calibration: Mapping, mode: str, null_policy: str | None = None) -> NoiseModel:
    return NoiseModel(Calibration.from_config(calibration), mode, null_policy or DEFAULT_NULL_POLICY)
