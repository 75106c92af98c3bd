"""The Hu segmenter's trained confidence at inference: the features and the two logistic regressions.

What :class:`~.detector.HuDetector` evaluates on every look; fitting, reporting and the NULL filter's
tuning are :mod:`.confidence`'s (its module docstring has the model and the commands).
"""

from __future__ import annotations

import math

import numpy as np

DETECTION_FEATURES = ("mean_score", "max_score", "log_area", "rival_score", "log_depth")
NULL_FEATURES = ("max_score", "top16_score")


def features(s: np.ndarray, mask: np.ndarray, depth: np.ndarray | None) -> np.ndarray:
    """f_d of a non-empty mask, or f_n of an empty one (see the module docstring)."""
    import cv2

    if not mask.any():
        flat = s.ravel()
        top = np.partition(flat, flat.size - 16)[-16:] if flat.size > 16 else flat
        return np.array([float(flat.max()), float(top.mean())])
    m = s[mask]
    grown = cv2.dilate(mask.astype(np.uint8), np.ones((19, 19), np.uint8)) > 0
    rival = float(s[~grown].max()) if (~grown).any() else float(s.min())
    z = 1.0
    if depth is not None:
        d = np.asarray(depth, np.float32)[mask]
        d = d[np.isfinite(d) & (d > 0)]
        if d.size:
            z = float(np.median(d))
    return np.array([float(m.mean()), float(m.max()), math.log1p(int(mask.sum())), rival, math.log(max(z, 0.05))])


class Logistic:
    """σ(w · (f − μ)/σ_f + b), a plain-number model that lives in checkpoint meta."""

    def __init__(self, mean, scale, w, b: float):
        self.mean, self.scale = np.asarray(mean, float), np.asarray(scale, float)
        self.w, self.b = np.asarray(w, float), float(b)

    def __call__(self, f: np.ndarray) -> np.ndarray:
        z = ((np.asarray(f, float) - self.mean) / self.scale) @ self.w + self.b
        return 1.0 / (1.0 + np.exp(-np.clip(z, -30, 30)))

    def to_dict(self) -> dict:
        return {"mean": self.mean.tolist(), "scale": self.scale.tolist(), "w": self.w.tolist(), "b": self.b}

    @classmethod
    def from_dict(cls, d: dict) -> Logistic:
        return cls(d["mean"], d["scale"], d["w"], d["b"])

    @classmethod
    def fit(cls, X: np.ndarray, y: np.ndarray, l2: float = 1e-2, iters: int = 50) -> Logistic:
        """Maximum a-posteriori logistic regression (Newton / IRLS) on standardised features."""
        X, y = np.asarray(X, float), np.asarray(y, float)
        if len(y) == 0:
            raise ValueError("no looks to fit the confidence head on")
        mean = X.mean(0)
        scale = X.std(0)
        scale[scale < 1e-9] = 1.0
        Z = np.hstack([(X - mean) / scale, np.ones((len(X), 1))])
        w = np.zeros(Z.shape[1])
        w[-1] = math.log((y.mean() + 1e-3) / (1 - y.mean() + 1e-3))
        reg = np.full(Z.shape[1], l2 * len(y))
        reg[-1] = 0.0
        for _ in range(iters):
            p = 1 / (1 + np.exp(-np.clip(Z @ w, -30, 30)))
            g = Z.T @ (p - y) + reg * w
            H = (Z * (p * (1 - p))[:, None]).T @ Z + np.diag(reg + 1e-9)
            step = np.linalg.solve(H, g)
            w -= step
            if np.abs(step).max() < 1e-8:
                break
        return cls(mean, scale, w[:-1], w[-1])


class ConfidenceHead:
    """The two regressions; ``__call__(s, mask, depth)`` → c in (0, 1)."""

    def __init__(self, detection: Logistic, null: Logistic):
        self.detection, self.null = detection, null

    def __call__(self, s: np.ndarray, mask: np.ndarray, depth: np.ndarray | None) -> float:
        f = features(s, mask, depth)
        return float((self.detection if mask.any() else self.null)(f))

    def to_dict(self) -> dict:
        return {"detection": self.detection.to_dict(), "null": self.null.to_dict(),
                "detection_features": list(DETECTION_FEATURES), "null_features": list(NULL_FEATURES)}

    @classmethod
    def from_dict(cls, d: dict) -> ConfidenceHead:
        return cls(Logistic.from_dict(d["detection"]), Logistic.from_dict(d["null"]))
