"""Textures of generated objects: flat colours, patterns, several-colour labels, printed text, pack images.

Every colour starts from one of :data:`.objects.COLOURS`'s words and is shaded (hue, saturation and value
jittered a little), so a texture is not always the palette's exact RGB; the word an object is catalogued
with is *measured* from its texture afterwards (:mod:`.build`, through :func:`.meshes.read_asset` and
:func:`.assets.make_entry`), never taken from the word a texture started from.

Pack images: with the LIBERO packs installed, crops of the textures of the catalogue's **train** assets
(:func:`pack_textures`): a texture that any held-out entry (``heldout_asset`` or ``heldout_category``)
also uses is never cropped, so no held-out object's look reaches the training objects.

The atlas (:func:`atlas`) is the image an OBJ names: the object's main texture above, a strip of flat
swatches (leaves, caps, pages) along the bottom (:data:`.mesh.STRIP`).
"""

from __future__ import annotations

import colorsys
import os

import numpy as np

from .. import assets as cat_lib
from .. import objects as lib
from ..texcache import texture_file
from .mesh import MAIN_V0, STRIP

#: the atlas's side in pixels
SIDE = 256
#: the main texture's pixels (rows, columns) above the strip
MAIN_SHAPE = (round(SIDE * (1 - MAIN_V0)), SIDE)
KINDS = ("flat", "stripes", "checks", "dots", "noise", "label", "text", "pack")
WORDS = ("fresh", "organic", "classic", "natural", "premium", "home", "daily", "pure", "golden", "extra",
         "original", "light", "crisp", "family", "kitchen", "garden", "royal", "sunny", "ocean", "mountain",
         "valley", "farm", "deluxe", "select", "choice", "best", "good", "new", "star", "max", "mini", "super")
_SYLLABLES = ("ka", "lo", "mi", "ra", "te", "zu", "no", "vi", "sa", "po", "ge", "da", "fi", "ku", "be", "lu")
_FONTS = ("FONT_HERSHEY_SIMPLEX", "FONT_HERSHEY_DUPLEX", "FONT_HERSHEY_TRIPLEX", "FONT_HERSHEY_COMPLEX")


def shade(rng: np.random.Generator, word: str) -> np.ndarray:
    """A shade of a colour word: RGB in [0, 1], hue ±0.015 turn, saturation and value ×0.85–1.1."""
    h, s, v = colorsys.rgb_to_hsv(*lib.check_colour(word))
    h = (h + rng.uniform(-0.015, 0.015)) % 1.0
    s = float(np.clip(s * rng.uniform(0.85, 1.1), 0, 1))
    v = float(np.clip(v * rng.uniform(0.85, 1.1), 0, 1))
    return np.array(colorsys.hsv_to_rgb(h, s, v))


def bgr(rgb) -> tuple[int, int, int]:
    r, g, b = (int(round(255 * float(np.clip(c, 0, 1)))) for c in rgb)
    return b, g, r


def fill(shape, rgb) -> np.ndarray:
    img = np.empty((*shape, 3), np.uint8)
    img[:] = bgr(rgb)
    return img


def random_words(rng: np.random.Generator, k: int) -> list[str]:
    """``k`` words: from :data:`WORDS`, or made of two or three syllables (brand-like)."""
    out = []
    for _ in range(k):
        if rng.random() < 0.5:
            out.append(str(WORDS[rng.integers(len(WORDS))]))
        else:
            out.append("".join(_SYLLABLES[i] for i in rng.integers(len(_SYLLABLES), size=int(rng.integers(2, 4)))))
    return [w.upper() if rng.random() < 0.5 else w.capitalize() for w in out]


def put_text(img: np.ndarray, rng: np.random.Generator, text: str, rgb, box: tuple[int, int, int, int]) -> None:
    """Print ``text`` in ``box`` (x0, y0, x1, y1) as large as fits, in one of the Hershey fonts."""
    import cv2

    font = getattr(cv2, _FONTS[int(rng.integers(len(_FONTS)))])
    x0, y0, x1, y1 = box
    thick = int(rng.integers(1, 4))
    (w, h), base = cv2.getTextSize(text, font, 1.0, thick)
    s = max(0.3, min((x1 - x0) * 0.92 / max(w, 1), (y1 - y0) * 0.8 / max(h + base, 1)))
    (w, h), base = cv2.getTextSize(text, font, s, thick)
    org = (int(x0 + (x1 - x0 - w) / 2), int(y0 + (y1 - y0 + h) / 2))
    cv2.putText(img, text, org, font, s, bgr(rgb), thick, cv2.LINE_AA)


def contrast(rgb) -> np.ndarray:
    """Black or white, whichever stands out on ``rgb``."""
    lum = 0.299 * rgb[0] + 0.587 * rgb[1] + 0.114 * rgb[2]
    return np.full(3, 0.05) if lum > 0.55 else np.full(3, 0.95)


# ---------------------------------------------------------------- patterns
def stripes(shape, rng, c1, c2) -> np.ndarray:
    img = fill(shape, c1)
    n = int(rng.integers(2, 9))
    horizontal = rng.random() < 0.6
    L = shape[0] if horizontal else shape[1]
    width = rng.uniform(0.2, 0.5)
    for i in range(n):
        a, b = int(L * i / n), int(L * (i + width) / n)
        if horizontal:
            img[a:b] = bgr(c2)
        else:
            img[:, a:b] = bgr(c2)
    return img


def checks(shape, rng, c1, c2) -> np.ndarray:
    n = int(rng.integers(2, 9))
    yy, xx = np.mgrid[0:shape[0], 0:shape[1]]
    m = ((yy * n // shape[0]) + (xx * 2 * n // shape[1])) % 2 == 1
    img = fill(shape, c1)
    img[m] = bgr(c2)
    return img


def dots(shape, rng, c1, c2) -> np.ndarray:
    import cv2

    img = fill(shape, c1)
    n = int(rng.integers(4, 12))
    r = max(2, int(shape[1] / n * rng.uniform(0.15, 0.35)))
    for i in range(n):
        for j in range(max(1, n * shape[0] // shape[1])):
            cx = int((i + 0.5 + 0.5 * (j % 2)) * shape[1] / n) % shape[1]
            cy = int((j + 0.5) * shape[1] / n)
            cv2.circle(img, (cx, cy), r, bgr(c2), -1, cv2.LINE_AA)
    return img


def noise(shape, rng, c1, amount: float | None = None) -> np.ndarray:
    """The colour under smooth, blotchy brightness noise plus a fine grain (fur, fruit skin, fabric)."""
    import cv2

    amount = rng.uniform(0.08, 0.25) if amount is None else amount
    coarse = rng.normal(0.0, 1.0, (int(rng.integers(3, 9)), int(rng.integers(3, 9))))
    smooth = cv2.resize(coarse, (shape[1], shape[0]), interpolation=cv2.INTER_CUBIC)
    k = 1.0 + amount * np.clip(smooth, -2, 2) / 2 + rng.normal(0.0, amount / 4, shape)
    rgb = np.clip(np.asarray(c1)[None, None, :] * k[..., None], 0, 1)
    return np.ascontiguousarray((rgb[..., ::-1] * 255 + 0.5).astype(np.uint8))


def label(shape, rng, cols: list[np.ndarray], picture: np.ndarray | None = None) -> np.ndarray:
    """A several-colour label: a background, a band across it (a picture or another colour) with words,
    thin rules above and below; the background may carry a second line of words."""
    H, W = shape
    img = fill(shape, cols[0])
    a = int(H * rng.uniform(0.15, 0.45))
    b = min(H, a + int(H * rng.uniform(0.25, 0.5)))
    if picture is not None:
        img[a:b] = _resized(picture, (b - a, W))
    else:
        img[a:b] = bgr(cols[1])
    rule = max(2, H // 40)
    img[max(0, a - rule):a] = img[b:min(H, b + rule)] = bgr(cols[2 % len(cols)])
    band = cols[1] if picture is None else np.asarray(picture[..., ::-1].reshape(-1, 3).mean(0)) / 255
    put_text(img, rng, " ".join(random_words(rng, int(rng.integers(1, 3)))), contrast(band), (4, a, W - 4, b))
    if rng.random() < 0.6:
        y0 = b + rule + 2
        if H - y0 > 12:
            put_text(img, rng, random_words(rng, 1)[0], contrast(cols[0]), (8, y0, W - 8, min(H, y0 + H // 6)))
    return img


def text(shape, rng, c1) -> np.ndarray:
    """Words printed over a plain colour, in rows."""
    img = fill(shape, c1)
    rows = int(rng.integers(1, 5))
    ink = contrast(c1) if rng.random() < 0.7 else shade(rng, str(rng.choice(list(lib.COLOURS))))
    for i in range(rows):
        y0 = int(shape[0] * (i + 0.15) / rows)
        put_text(img, rng, " ".join(random_words(rng, int(rng.integers(1, 3)))), ink,
                 (6, y0, shape[1] - 6, int(shape[0] * (i + 0.85) / rows)))
    return img


def _resized(img: np.ndarray, shape) -> np.ndarray:
    import cv2

    return cv2.resize(img, (shape[1], shape[0]), interpolation=cv2.INTER_AREA)


# ---------------------------------------------------------------- pack images (train split only)
_images: dict[str, np.ndarray] = {}


def pack_textures() -> list[str]:
    """The texture files of the catalogue's train assets (never one a held-out asset also uses), sorted.

    Generated entries (``source: generated``) are not sources; neither is an asset whose files are absent
    (the packs not installed).
    """
    train, held = set(), set()
    for e in cat_lib.assets().values():
        if e.get("source") == "generated":
            continue
        for p in e["parts"]:
            if not p.get("texture"):
                continue
            try:
                f = cat_lib.resolve_path(e, p["texture"])
            except cat_lib.CatalogueError:
                continue
            (train if e["split"] == "train" else held).add(f)
    return sorted(f for f in train - held if os.path.isfile(f))


def pack_image(path: str) -> np.ndarray:
    """A pack texture's pixels (BGR), read from its downscaled cached copy."""
    if path not in _images:
        import cv2

        img = cv2.imread(texture_file(path), cv2.IMREAD_COLOR)
        if img is None:
            raise ValueError(f"{path}: not a readable image")
        _images[path] = img
    return _images[path]


def pack_crop(rng: np.random.Generator, files: list[str], shape) -> tuple[np.ndarray, str]:
    """A random crop (a quarter to all of each side) of one of ``files``, resized to ``shape``; and its file."""
    f = files[int(rng.integers(len(files)))]
    img = pack_image(f)
    h, w = img.shape[:2]
    ch, cw = max(4, int(h * rng.uniform(0.25, 1.0))), max(4, int(w * rng.uniform(0.25, 1.0)))
    y, x = int(rng.integers(0, h - ch + 1)), int(rng.integers(0, w - cw + 1))
    return _resized(img[y:y + ch, x:x + cw], shape), f


# ---------------------------------------------------------------- choosing and composing
def main_texture(rng: np.random.Generator, kind: str, words: list[str], files: list[str] | None = None,
                 shape=MAIN_SHAPE) -> tuple[np.ndarray, str]:
    """The main texture of ``kind`` from shades of ``words`` (its first word the ground colour), and the pack
    file it cropped ("" if none). ``pack`` falls back to ``label`` when no pack file is given."""
    cols = [shade(rng, w) for w in words]
    if kind == "pack" and not files:
        kind = "label"
    if kind == "flat":
        return fill(shape, cols[0]), ""
    if kind == "stripes":
        return stripes(shape, rng, cols[0], cols[1]), ""
    if kind == "checks":
        return checks(shape, rng, cols[0], cols[1]), ""
    if kind == "dots":
        return dots(shape, rng, cols[0], cols[1]), ""
    if kind == "noise":
        return noise(shape, rng, cols[0]), ""
    if kind == "text":
        return text(shape, rng, cols[0]), ""
    if kind == "label":
        return label(shape, rng, cols), ""
    if kind == "pack":
        if rng.random() < 0.5:
            return pack_crop(rng, files, shape)
        pic, f = pack_crop(rng, files, (shape[0] // 2, shape[1]))
        return label(shape, rng, cols, picture=pic), f
    raise ValueError(f"unknown texture kind {kind!r}; choose one of {', '.join(KINDS)}")


def atlas(main: np.ndarray, swatches: list) -> np.ndarray:
    """The image an object's OBJ names: ``main`` over the top, the swatches' RGB in cells along the bottom."""
    img = np.empty((SIDE, SIDE, 3), np.uint8)
    top = MAIN_SHAPE[0]
    img[:top] = _resized(main, MAIN_SHAPE) if main.shape[:2] != MAIN_SHAPE else main
    strip = round(SIDE * STRIP)
    img[top:SIDE - strip] = img[top - 1]
    img[SIDE - strip:] = bgr((0.5, 0.5, 0.5))
    for k, rgb in enumerate(swatches):
        img[SIDE - strip:, k * SIDE // len(swatches):(k + 1) * SIDE // len(swatches)] = bgr(rgb)
    return img


def write_png(path: str, img: np.ndarray) -> None:
    import cv2

    if not cv2.imwrite(path, img, [cv2.IMWRITE_PNG_COMPRESSION, 6]):
        raise OSError(f"cannot write {path}")
