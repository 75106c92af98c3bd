"""Downscaled copies of large textures, so that a scene with mesh objects compiles in a fraction of a second.

MuJoCo decodes every PNG a model names each time the model is compiled; the
packs' textures run to 2048×2048 and 4096×4096, which made a room of catalogued
objects take seconds to load. :func:`texture_file` returns a copy at most
:data:`MAX_SIDE` pixels on a side (an object spans ≤ ~150 px in the robot's
320×240 image), written once into the cache folder (``$LCOM_CACHE`` or
``~/.cache/lcom``, under ``textures/``) and named by the source's path, size and
modification time; smaller textures are used as they are.
"""

from __future__ import annotations

import hashlib
import os
import tempfile

MAX_SIDE = 512
_memo: dict[tuple, str] = {}


def cache_dir() -> str:
    return os.path.join(os.environ.get("LCOM_CACHE") or os.path.join(os.path.expanduser("~"), ".cache", "lcom"),
                        "textures")


def texture_file(path: str, max_side: int = MAX_SIDE, gray: bool = False) -> str:
    """``path``, or a cached copy downscaled to ``max_side`` pixels on its longer side.

    ``gray``: a square grey copy whose mean brightness is 0.8 (contrast kept where it fits in [0, 1]), for a
    material that tints it with an object's colour (:func:`.world.randomise_textures`).
    """
    try:
        st = os.stat(path)
    except OSError:
        return path  # MuJoCo names the missing file when it compiles
    key = (path, st.st_size, st.st_mtime_ns, max_side) + (("gray",) if gray else ())
    if key in _memo:
        return _memo[key]
    from PIL import Image

    with Image.open(path) as im:
        if max(im.size) <= max_side and not gray:
            _memo[key] = path
            return path
        name = hashlib.sha256(repr(key).encode()).hexdigest()[:24] + ".png"
        out = os.path.join(cache_dir(), name)
        if not os.path.exists(out):
            os.makedirs(cache_dir(), exist_ok=True)
            s = min(1.0, max_side / max(im.size))
            size = (max(1, round(im.size[0] * s)), max(1, round(im.size[1] * s)))
            if gray:  # square: a cube texture from one file repeats it on six square faces
                size = (max(size),) * 2
            small = im.convert("RGBA" if im.mode in ("RGBA", "LA", "P") else "RGB").resize(size, Image.LANCZOS)
            if gray:
                import numpy as np

                lum = np.asarray(small.convert("L"), dtype=np.float32) / 255.0
                # shifted to mean 0.8, its contrast kept unless that would clip (then shrunk to fit)
                mu, lo, hi = float(lum.mean()), float(lum.min()), float(lum.max())
                k = min(1.0, 0.2 / (hi - mu) if hi > mu else 1.0, 0.8 / (mu - lo) if mu > lo else 1.0)
                lum = np.clip(0.8 + k * (lum - mu), 0.0, 1.0)
                small = Image.fromarray((lum * 255.0 + 0.5).astype(np.uint8), "L").convert("RGB")
            fd, tmp = tempfile.mkstemp(suffix=".png", dir=cache_dir())
            os.close(fd)
            small.save(tmp, compress_level=1)
            os.replace(tmp, out)  # atomic: concurrent runs never read a half-written file
    _memo[key] = out
    return out
