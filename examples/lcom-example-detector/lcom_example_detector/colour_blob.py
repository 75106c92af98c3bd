"""``detector=colour_blob``: an image detector a plugin author writes in an afternoon.

It reads the colour word of the expression ("the *red* mug on the table"),
keeps the pixels whose CIE Lab colour lies within ``max_distance`` of that
colour (lightness weighted ``lightness_weight``: shading changes L far more
than a*, b*), and returns the largest connected blob of at least
``min_pixels`` pixels. Its confidence is the blob's mean closeness,
1 − distance / max_distance, in (0, 1]; a NULL (no colour word, no blob)
reports the best closeness in the image (0 if none), so a near miss reads
higher than nothing at all.

Subclassing :class:`lcom.detect.mask_detector.MaskDetector` is all it takes: the
core projects the mask with depth into a cell of the fan region, checks
frames, and times nothing it does not need to. Its g_L calibration in
``__init__.py`` was measured as the plugin guide says (docs/plugin_guide.md
§5)::

    python -m lcom_plugins.environments.household.dataset --out data/household_looks --scenes 330 \\
        --samples-per-scene 60 --seed 1 --looks search --splits val,test
    python -m lcom.stats detector=colour_blob data=data/household_looks split=val
"""

from __future__ import annotations

import re

import numpy as np

from lcom.api import MaskDetector

#: colour words → sRGB in [0, 1] (the household simulator's palette; a real deployment measures its own)
PALETTE = {
    "red": (0.80, 0.10, 0.10), "green": (0.15, 0.65, 0.20), "blue": (0.12, 0.25, 0.85),
    "yellow": (0.95, 0.85, 0.10), "orange": (0.95, 0.50, 0.08), "purple": (0.50, 0.15, 0.65),
    "pink": (0.95, 0.50, 0.70), "white": (0.93, 0.93, 0.93), "black": (0.06, 0.06, 0.06),
    "brown": (0.45, 0.28, 0.12), "grey": (0.50, 0.50, 0.52), "gray": (0.50, 0.50, 0.52),
}
_WORD = re.compile(r"[a-z]+")


def lab(rgb_uint8: np.ndarray) -> np.ndarray:
    """uint8 RGB [..., 3] → float CIE Lab (L in 0..100, a*, b* centred on 0)."""
    import cv2

    x = cv2.cvtColor(np.ascontiguousarray(rgb_uint8.reshape(-1, 1, 3)), cv2.COLOR_RGB2LAB).astype(np.float32)
    x = x.reshape(rgb_uint8.shape)
    x[..., 0] *= 100.0 / 255.0
    x[..., 1:] -= 128.0
    return x


def colour_word(language: str) -> str | None:
    """The first palette colour named in ``language`` (None if it names none)."""
    for w in _WORD.findall(language.lower()):
        if w in PALETTE:
            return w
    return None


class ColourBlobDetector(MaskDetector):
    """The largest blob of the expression's colour."""

    def __init__(self, max_distance: float = 25.0, lightness_weight: float = 0.35, min_pixels: int = 6):
        if not max_distance > 0:
            raise ValueError(f"max_distance must be > 0 (a Lab distance), got {max_distance!r}")
        if not 0.0 <= lightness_weight <= 1.0:
            raise ValueError(f"lightness_weight must be in [0, 1], got {lightness_weight!r}")
        if isinstance(min_pixels, bool) or not isinstance(min_pixels, int) or min_pixels < 1:
            raise ValueError(f"min_pixels must be an integer >= 1, got {min_pixels!r}")
        self.max_distance, self.lightness_weight, self.min_pixels = float(max_distance), float(lightness_weight), min_pixels
        self._prototypes = {k: lab((np.array(v) * 255).round().astype(np.uint8)[None, None])[0, 0]
                            for k, v in PALETTE.items()}

    def closeness(self, rgb: np.ndarray, colour: str) -> np.ndarray:
        """1 − (weighted Lab distance to ``colour``) / max_distance per pixel, clipped at 0."""
        d = lab(rgb) - self._prototypes[colour]
        d[..., 0] *= self.lightness_weight
        return np.clip(1.0 - np.sqrt((d * d).sum(-1)) / self.max_distance, 0.0, 1.0)

    def segment(self, rgb: np.ndarray, depth: np.ndarray, language: str) -> tuple[np.ndarray, float]:
        import cv2

        rgb = np.asarray(rgb)
        if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
            raise ValueError(f"rgb must be an HxWx3 uint8 image, got {rgb.dtype} {rgb.shape}")
        empty = np.zeros(rgb.shape[:2], bool)
        colour = colour_word(language)
        if colour is None:
            return empty, 0.0
        close = self.closeness(rgb, colour)
        n, labels, stats, _ = cv2.connectedComponentsWithStats((close > 0).astype(np.uint8), connectivity=8)
        if n <= 1:
            return empty, 0.0
        areas = stats[1:, cv2.CC_STAT_AREA]
        best = int(np.argmax(areas)) + 1
        if areas[best - 1] < self.min_pixels:
            return empty, float(close.max())
        mask = labels == best
        return mask, float(close[mask].mean())
