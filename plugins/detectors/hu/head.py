"""The Hu segmenter's trained confidence at inference: the features and the two logistic regressions.

What :class:`~.detector.HuDetector` evaluates on every look; fitting, reporting and the NULL filter's
tuning are :mod:`.confidence`'s (its module docstring has the model and the commands).
"""

from __future__ import annotations

import math
import re

import numpy as np

DETECTION_FEATURES = ("mean_score", "max_score", "log_area", "rival_score", "log_depth")
NULL_FEATURES = ("max_score", "top16_score")
#: the segmenter's auxiliary heads that verify a mask against the expression (model.py), in feature order
ATTRIBUTES = ("category", "colour", "size")
#: per attribute: log q(the named class | mask), and whether the expression names a class of it at all
VERIFICATION_FEATURES = tuple(f"{k}_{a}" for a in ATTRIBUTES for k in ("log_p", "named"))
#: the category head's classes 0 and 1 are background and furniture; the named objects' classes follow
OBJECT_OFFSET = {"category": 2}
#: what the expression itself says about how hard the look is: whether it picks the object by a relation
EXPRESSION_FEATURES = ("names_relation",)
#: a spatial relation to other things or to the robot, as a whole word or phrase ("the mug on the desk",
#: "the book on your left", "the lamp behind you"). The segmenter reads category and colour far better than
#: relations: on the training looks a relational expression's masks hit 66 % of the time, the others' 88 %
#: (docs/hu.md), and no statistic of the score map tells which object a relation meant.
RELATION = re.compile(r"\b(on|in|under|behind|beside|near|next to|between|above|below|inside|left of|right of"
                      r"|in front of|on top of|to the (left|right)|your (left|right))\b")


def expression_features(expression: str) -> list[float]:
    """The EXPRESSION_FEATURES of ``expression``: [1 if it names a spatial relation (RELATION), else 0]."""
    return [1.0 if RELATION.search(expression.lower()) else 0.0]


def named_classes(expression: str, classes: dict) -> dict[str, int]:
    """Per attribute, the index of the class the expression names as a whole word ("red", "teddy bear"); −1: none.

    ``classes`` is the checkpoint's ``meta.classes`` (the training vocabulary of the auxiliary heads);
    the first class named, in that list's order, counts.
    """
    text = " " + re.sub(r"[^a-z]+", " ", expression.lower()) + " "
    out = {}
    for a in ATTRIBUTES:
        out[a] = next((j for j, n in enumerate(classes.get(a, ())) if f" {n.replace('_', ' ')} " in text), -1)
    return out


def mask_class_probabilities(aux: dict, mask: np.ndarray) -> dict[str, np.ndarray]:
    """q_a(c | mask): each auxiliary head's softmax [C, h, w] (stride 4) averaged over the mask's pixels.

    A mask pixel reads the stride-4 cell that holds it (nearest upsampling), so a cell counts with the
    number of mask pixels in its 4×4 block. A mask of another size than the network's input (an image
    resized to the training size) is first resized to it (nearest).
    """
    out, counts = {}, {}
    for a, p in aux.items():
        c, h, w = p.shape
        if (h, w) not in counts:  # the heads share one grid: count the mask's pixels per cell once
            m = mask
            if not (4 * h - 3 <= m.shape[0] <= 4 * h and 4 * w - 3 <= m.shape[1] <= 4 * w):
                import cv2

                m = cv2.resize(m.astype(np.uint8), (4 * w, 4 * h), interpolation=cv2.INTER_NEAREST) > 0
            pad = np.zeros((h * 4, w * 4), np.float32)
            pad[:m.shape[0], :m.shape[1]] = m
            counts[h, w] = pad.reshape(h, 4, w, 4).sum((1, 3), dtype=np.float64).ravel()
        n = counts[h, w]
        out[a] = (p.reshape(c, -1) @ n) / max(float(n.sum()), 1.0)
    return out


def verification(q: dict, named: dict) -> list[float]:
    """The VERIFICATION_FEATURES of a mask: [log q(named class), 1] per named attribute, [0, 0] when none is named.

    The category's q is renormalised over the object classes (background and furniture dropped):
    the mask score already says whether this is an object; the category head says which.
    """
    out = []
    for a in ATTRIBUTES:
        j = named.get(a, -1)
        if j < 0 or a not in q:
            out += [0.0, 0.0]
            continue
        qa = np.asarray(q[a], float)[OBJECT_OFFSET.get(a, 0):]
        out += [math.log(max(float(qa[j]) / max(float(qa.sum()), 1e-12), 1e-4)), 1.0]
    return out


def features(s: np.ndarray, mask: np.ndarray, depth: np.ndarray | None, aux: dict | None = None,
             named: dict | None = None, expression: str | None = None) -> np.ndarray:
    """f_d of a non-empty mask, or f_n of an empty one.

    f_d: the DETECTION_FEATURES, then the VERIFICATION_FEATURES when ``aux`` is given, then the
    EXPRESSION_FEATURES when ``expression`` is given.
    """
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
    f = [float(m.mean()), float(m.max()), math.log1p(int(mask.sum())), rival, math.log(max(z, 0.05))]
    if aux is not None:
        f += verification(mask_class_probabilities(aux, mask), named or {})
    if expression is not None:
        f += expression_features(expression)
    return np.array(f)


class Logistic:
    """σ(w · φ(z) + b) on standardised features z = (f − μ)/σ_f, a plain-number model that lives in checkpoint meta.

    φ(z) = z (linear), or with ``quadratic`` z followed by every product z_i z_j, i ≤ j: what one feature
    says about a hit depends on the others, and on the validation looks the quadratic P(hit) ranks the shipped
    weights' masks better than the linear one (AUROC 0.83 against 0.80, docs/hu.md). The products of standardised
    features keep about unit scale, so one L2 penalty serves both kinds of term.
    """

    def __init__(self, mean, scale, w, b: float, quadratic: bool = False):
        self.mean, self.scale = np.asarray(mean, float), np.asarray(scale, float)
        self.w, self.b, self.quadratic = np.asarray(w, float), float(b), bool(quadratic)
        n = len(self.mean)
        if len(self.w) != (n + n * (n + 1) // 2 if self.quadratic else n):
            raise ValueError(f"a {'quadratic' if self.quadratic else 'linear'} regression on {n} features cannot "
                             f"have {len(self.w)} weights")

    @staticmethod
    def expand(z: np.ndarray, quadratic: bool) -> np.ndarray:
        """φ(z) of standardised features z ([n] or [N, n])."""
        if not quadratic:
            return z
        i, j = np.triu_indices(z.shape[-1])
        return np.concatenate([z, z[..., i] * z[..., j]], axis=-1)

    def __call__(self, f: np.ndarray) -> np.ndarray:
        z = self.expand((np.asarray(f, float) - self.mean) / self.scale, self.quadratic) @ self.w + self.b
        return 1.0 / (1.0 + np.exp(-np.clip(z, -30, 30)))

    def to_dict(self) -> dict:
        return {"mean": self.mean.tolist(), "scale": self.scale.tolist(), "w": self.w.tolist(), "b": self.b,
                "quadratic": self.quadratic}

    @classmethod
    def from_dict(cls, d: dict) -> Logistic:
        return cls(d["mean"], d["scale"], d["w"], d["b"], d.get("quadratic", False))  # older heads: linear

    @classmethod
    def fit(cls, X: np.ndarray, y: np.ndarray, l2: float = 1e-2, iters: int = 50, quadratic: bool = False) -> Logistic:
        """Maximum a-posteriori logistic regression (Newton / IRLS) on φ of the standardised features."""
        X, y = np.asarray(X, float), np.asarray(y, float)
        if len(y) == 0:
            raise ValueError("no looks to fit the confidence head on")
        mean = X.mean(0)
        scale = X.std(0)
        scale[scale < 1e-9] = 1.0
        Z = cls.expand((X - mean) / scale, quadratic)
        Z = np.hstack([Z, np.ones((len(X), 1))])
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
        return cls(mean, scale, w[:-1], w[-1], quadratic)


def detection_feature_names(verify: bool, language: bool) -> list[str]:
    """The names of f_d's entries, in order, for a head with or without each optional group."""
    return (list(DETECTION_FEATURES) + (list(VERIFICATION_FEATURES) if verify else [])
            + (list(EXPRESSION_FEATURES) if language else []))


class ConfidenceHead:
    """The two regressions; ``__call__(s, mask, depth, aux, named, expression)`` → c in (0, 1).

    ``verify``: the detection regression also reads the VERIFICATION_FEATURES (the caller then passes the
    auxiliary heads' maps and the expression's named classes); ``language``: it also reads the
    EXPRESSION_FEATURES (the caller passes the expression). The checkpoint lists the features in
    ``detection_features``; a head fitted before a group existed reads the features it was fitted on.
    """

    def __init__(self, detection: Logistic, null: Logistic, verify: bool = False, language: bool = False):
        self.detection, self.null = detection, null
        self.verify, self.language = bool(verify), bool(language)
        n = len(self.detection_features())
        if len(self.detection.mean) != n:
            raise ValueError(f"the confidence head's detection regression reads {len(self.detection.mean)} features; "
                             f"its features need {n} (refit it: python -m lcom_plugins.detectors.hu.confidence)")

    def detection_features(self) -> list[str]:
        return detection_feature_names(self.verify, self.language)

    def __call__(self, s: np.ndarray, mask: np.ndarray, depth: np.ndarray | None, aux: dict | None = None,
                 named: dict | None = None, expression: str | None = None) -> float:
        if mask.any():
            if self.verify and aux is None:
                raise ValueError("this confidence head verifies masks with the auxiliary heads: pass their maps (aux)")
            if self.language and expression is None:
                raise ValueError("this confidence head reads the expression: pass it (expression)")
        f = features(s, mask, depth, aux if self.verify else None, named, expression if self.language else None)
        return float((self.detection if mask.any() else self.null)(f))

    def to_dict(self) -> dict:
        return {"detection": self.detection.to_dict(), "null": self.null.to_dict(),
                "detection_features": self.detection_features(), "null_features": list(NULL_FEATURES)}

    @classmethod
    def from_dict(cls, d: dict) -> ConfidenceHead:
        names = list(d.get("detection_features", DETECTION_FEATURES))
        for verify in (False, True):
            for language in (False, True):
                if detection_feature_names(verify, language) == names:
                    return cls(Logistic.from_dict(d["detection"]), Logistic.from_dict(d["null"]), verify, language)
        raise ValueError(f"unknown confidence-head features {names}; this version reads {list(DETECTION_FEATURES)} "
                         f"+ optionally {list(VERIFICATION_FEATURES)} + optionally {list(EXPRESSION_FEATURES)}")
