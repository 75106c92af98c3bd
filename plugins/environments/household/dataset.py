"""Detector-training dataset from household scenes: (RGB, depth, expression, mask) samples.

Command::

    python -m lcom_plugins.environments.household.dataset --out DIR --scenes N \\
        --samples-per-scene K --seed S [--width 320 --height 240 --hfov 90 \\
        --camera-height 1.1 --pitch 20 --room-size 16 --val-frac 0.1 --test-frac 0.1 \\
        --negative-frac 0.5 --shard-size 128 --min-pixels 12] [--objects mixed --asset-split train \\
        --generated DIR/catalogue.json --generated-share 0.5]

Scenes are generated from ``derive_seed("dataset", S, i)`` (never a task-suite
scene) and split **by scene** into train / val / test. Robot poses are grid
poses (cell centres, headings N/E/S/W) as the search uses, with the camera of
:func:`lcom.model.camera.robot_camera_pose`; positives are spread over distance bins
(0.5–1.5, 1.5–2.5, 2.5–3.5, 3.5–5 m) so detection difficulty varies.

Layout of ``DIR``::

    manifest.json            # parameters, splits (scene seeds, shard files, counts), vocabulary
    scenes/<seed>.json       # every scene (lcom-household-scene JSON; rebuilds the pixels)
    train-0000.npz ...       # np.savez_compressed shards, split by scene
    val-0000.npz ...
    test-0000.npz ...

Each shard holds, for its N samples (H×W the image size):

=================  ==================  ===================================================
key                dtype, shape        meaning
=================  ==================  ===================================================
rgb                uint8 [N,H,W,3]     colour image
depth              float16 [N,H,W]     metric z-depth (m), 0 where nothing was hit
mask               bool [N,H,W]        the named object's visible pixels; all False for a negative
positive           bool [N]            the expression's object is visible (≥ min-pixels pixels)
expression         unicode [N]         the referring expression (unique in its scene)
category, colour   unicode [N]         the named object's category and colour words
K                  float32 [N,3,3]     intrinsics (OpenCV)
T_world_cam        float32 [N,4,4]     extrinsics, camera → world (OpenCV camera axes)
target_xyz         float32 [N,3]       the named object's base centre (world, m); NaN if absent
segmentation       int16 [N,H,W]       instance ids: object i, furniture 1000+j, −1 background
objects            unicode [N]         JSON per sample: list of visible objects
                                       {"id", "category", "colour", "size", "expression"
                                       (its own unique expression from this pose, or null),
                                       "pixels"}
negative_kind      unicode [N]         "" (positive), "hidden" (object in scene, not in view)
                                       or "absent" (no object in the scene matches)
target_id          int16 [N]           index of the named object in its scene, −1 if absent
target_pixels      int32 [N]           visible pixel count of the named object
distance           float32 [N]         horizontal camera-to-object distance (m), NaN if absent
pose               int16 [N,3]         robot pose (x, y, θ)
scene_seed         int64 [N]           the scene (scenes/<seed>.json)
asset, asset_split unicode [N]         only with --objects assets/mixed: the named object's
                                       catalogued asset id and its split ("" if absent)
=================  ==================  ===================================================

``--looks search`` builds a different kind of dataset: the looks a search
takes, for calibrating g_L and the evidence densities (``python -m lcom.stats``)
rather than for training. Each sample is a scene object named (as a search
task names it, from a random start pose) and a look from a pose drawn
uniformly among the reachable poses whose fan region V contains the object's
cell (half the samples, ``positive`` = the POMDP's o ∈ V) or does not (the
other half). The target may then be occluded or a few pixels wide while
"in view": exactly the looks the observation model has to explain, which a
detector dataset's positives (≥ min-pixels visible, spread over distance
bins) over-represent the easy side of (docs/results.md measured the gap).
``--looks correlated`` builds the same kind of looks for the object a search asks for beside its target
(``correlated=``): :mod:`.correlated_looks`.

A negative is a sample whose expression's object is not visible from the pose
(80 % of them from views that show other objects):
either an object of the scene that is out of view ("hidden", zero pixels) or an
attribute set that no object in the scene has ("absent", often a near miss of a
visible object: same category in another colour, or same colour in another
category).

Load with :func:`iter_samples` (one dict per sample) or :func:`load_split`
(concatenated arrays).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import random
import sys
from typing import Iterator, Sequence

import numpy as np

from lcom.api import FREE, Direction, Pose, robot_camera_pose

from . import assets as cat_lib
from . import language
from . import objects as lib
from .cooccurrence import load_table
from .correlated_looks import correlated_look
from .generate import OBJECT_KINDS, asset_pool, check_objects, generate_scene
from .scene import ROOM_TYPES, Scene
from .suites import derive_seed, target_filter

FORMAT = "lcom-household-dataset"
VERSION = 1
DIST_BINS = ((0.5, 1.5), (1.5, 2.5), (2.5, 3.5), (3.5, 5.0))
SPLITS = ("train", "val", "test")
#: ``--looks``: training samples, a target's search looks, a correlated object's search looks (correlated_looks.py)
LOOKS = ("detector", "search", "correlated")


def split_scenes(n: int, seed: int, val_frac: float, test_frac: float) -> dict[str, list[int]]:
    """Scene indices per split (each split gets at least one scene when n ≥ 3 and its fraction > 0)."""
    idx = list(range(n))
    random.Random(derive_seed("split", seed)).shuffle(idx)
    n_val = max(1 if n >= 3 and val_frac > 0 else 0, int(round(n * val_frac)))
    n_test = max(1 if n >= 3 and test_frac > 0 else 0, int(round(n * test_frac)))
    return {"val": sorted(idx[:n_val]), "test": sorted(idx[n_val:n_val + n_test]),
            "train": sorted(idx[n_val + n_test:])}


def _bearing_dist(pose: Pose, xy, res: float) -> tuple[float, float]:
    cx, cy = (pose.x + 0.5) * res, (pose.y + 0.5) * res
    dx, dy = xy[0] - cx, xy[1] - cy
    b = math.degrees(math.atan2(dy, dx) - Direction(pose.theta).yaw)
    return (b + 180.0) % 360.0 - 180.0, math.hypot(dx, dy)


class SceneSampler:
    """Draws positive and negative samples from one scene with a loaded renderer."""

    def __init__(self, scene: Scene, renderer, rng: random.Random, camera_height: float, pitch_deg: float,
                 min_pixels: int, split: str | None = None, primitives_named: bool = False):
        self.scene, self.r, self.rng = scene, renderer, rng
        # the objects a sample may name: all, or (an asset split) the catalogued assets of that split
        # (with ``primitives_named``, objects=mixed, the primitive objects too)
        allowed = target_filter(split)
        if allowed is not None and primitives_named:
            in_split = allowed
            allowed = lambda o: not o.asset or in_split(o)  # noqa: E731
        self.named = None if allowed is None else [i for i, o in enumerate(scene.objects) if allowed(o)]
        self.labels = split is not None
        self.h, self.pitch, self.min_pixels = camera_height, pitch_deg, min_pixels
        grid = scene.gridmap
        occupied = {tuple(o.cell) for o in scene.objects}
        self.poses = [Pose(int(x), int(y), t) for y, x in np.argwhere(grid.cells == FREE)
                      if (int(x), int(y)) not in occupied for t in range(4)]
        self.hfov = renderer.hfov_deg

    def _render(self, pose: Pose):
        T = robot_camera_pose(pose, self.scene.gridmap, self.h, self.pitch)
        rgb, depth, seg = self.r.render(T)
        return T, rgb, depth, seg

    def _objects_json(self, seg: np.ndarray, pose: Pose) -> tuple[str, dict[int, int]]:
        ids, counts = np.unique(seg[(seg >= 0) & (seg < 1000)], return_counts=True)
        pix = {int(i): int(c) for i, c in zip(ids, counts)}
        out = []
        for i, c in pix.items():
            o = self.scene.objects[i]
            out.append({"id": i, "category": o.category, "colour": o.colour, "size": o.size,
                        "expression": language.refer(self.scene, i, pose, random.Random(i)), "pixels": c})
        return json.dumps(out), pix

    def _record(self, pose, T, rgb, depth, seg, expr, cat, colour, target_id, kind):
        objs, pix = self._objects_json(seg, pose)
        res = self.scene.resolution
        if target_id >= 0:
            o = self.scene.objects[target_id]
            xyz = np.array(o.pos, dtype=np.float32)
            dist = _bearing_dist(pose, o.pos, res)[1]
            mask = seg == target_id if kind == "" else np.zeros(seg.shape, dtype=bool)
        else:
            xyz = np.full(3, np.nan, dtype=np.float32)
            dist = float("nan")
            mask = np.zeros(seg.shape, dtype=bool)
        rec = {
            "rgb": rgb, "depth": depth.astype(np.float16), "mask": mask, "positive": kind == "",
            "expression": expr, "category": cat, "colour": colour,
            "K": self.r.intrinsics.K.astype(np.float32), "T_world_cam": T.astype(np.float32),
            "target_xyz": xyz, "segmentation": seg.astype(np.int16), "objects": objs, "negative_kind": kind,
            "target_id": target_id, "target_pixels": pix.get(target_id, 0) if kind == "" else 0,
            "distance": dist, "pose": np.array(pose, dtype=np.int16), "scene_seed": self.scene.seed,
        }
        if self.labels:  # asset datasets: which asset is named and its split ("" for an absent object)
            a = self.scene.objects[target_id].asset if target_id >= 0 else ""
            rec["asset"] = a
            rec["asset_split"] = cat_lib.asset(a)["split"] if a else ""
        return rec

    def _pick(self) -> int | None:
        """The index of an object to name (any object, or one of the split's assets)."""
        if self.named is None:
            return self.rng.randrange(len(self.scene.objects))
        return self.rng.choice(self.named) if self.named else None

    def positive(self, tries: int = 30) -> dict | None:
        """The target visible with ≥ min_pixels pixels, from a pose in a random distance bin."""
        res = self.scene.resolution
        for _ in range(tries):
            lo, hi = self.rng.choice(DIST_BINS)
            i = self._pick()
            if i is None:
                return None
            o = self.scene.objects[i]
            cand = []
            for p in self.poses:
                b, d = _bearing_dist(p, o.pos, res)
                if lo <= d < hi and abs(b) < self.hfov / 2 - 5:
                    cand.append(p)
            if not cand:
                continue
            pose = self.rng.choice(cand)
            T, rgb, depth, seg = self._render(pose)
            n = int((seg == i).sum())
            if n < self.min_pixels:
                continue
            expr = language.refer(self.scene, i, pose, self.rng)
            if expr is None:
                continue
            return self._record(pose, T, rgb, depth, seg, expr, o.category, o.colour, i, "")
        return None

    def negative(self, tries: int = 30) -> dict | None:
        """An expression whose object is not visible: a hidden scene object, or an absent one.

        80 % of negatives come from views that show at least one object."""
        # mostly views that show some objects: a blank wall is too easy a negative
        want_objects = self.rng.random() < 0.8
        for k in range(tries):
            pose = self.rng.choice(self.poses)
            T, rgb, depth, seg = self._render(pose)
            visible = set(np.unique(seg[(seg >= 0) & (seg < 1000)]).tolist())
            if want_objects and not visible and k < tries - 5:
                continue
            if self.rng.random() < 0.5:
                hidden = [i for i in (range(len(self.scene.objects)) if self.named is None else self.named)
                          if i not in visible]
                if not hidden:
                    continue
                i = self.rng.choice(hidden)
                expr = language.refer(self.scene, i, pose, self.rng)
                if expr is None:
                    continue
                o = self.scene.objects[i]
                return self._record(pose, T, rgb, depth, seg, expr, o.category, o.colour, i, "hidden")
            near = self.scene.objects[self.rng.choice(sorted(visible))] if visible else None
            spec = language.absent_spec(self.scene, self.rng, near)
            expr = language.phrase(spec, self.rng.choice(language.TEMPLATES))
            return self._record(pose, T, rgb, depth, seg, expr, spec["category"], spec["colour"], -1, "absent")
        return None


    def search_look(self, fan, in_view: bool, tries: int = 30) -> dict | None:
        """A look as a search takes it: target named from a random start, pose with o ∈ V (or ∉ V)."""
        for _ in range(tries):
            i = self._pick()
            if i is None:
                return None
            o = self.scene.objects[i]
            cell = tuple(o.cell)
            cand = [p for p in self.poses if fan.contains(p, cell) == in_view]
            if not cand:
                continue
            expr = language.refer(self.scene, i, pose=self.rng.choice(self.poses), rng=self.rng)
            if expr is None:
                continue
            pose = self.rng.choice(cand)
            T, rgb, depth, seg = self._render(pose)
            rec = self._record(pose, T, rgb, depth, seg, expr, o.category, o.colour, i, "" if in_view else "hidden")
            rec["mask"] = seg == i  # the visible pixels, possibly none (occluded, too small) while o ∈ V
            rec["target_pixels"] = int(rec["mask"].sum())
            if not in_view:
                rec["mask"][:] = False
            return rec
        return None


_STR_KEYS = ("expression", "category", "colour", "objects", "negative_kind", "asset", "asset_split")


def _stack(samples: list[dict]) -> dict[str, np.ndarray]:
    out = {}
    for k in samples[0]:
        vals = [s[k] for s in samples]
        if k in _STR_KEYS:
            out[k] = np.array(vals, dtype=np.str_)
        elif k == "target_id":
            out[k] = np.array(vals, dtype=np.int16)
        elif k == "target_pixels":
            out[k] = np.array(vals, dtype=np.int32)
        elif k == "distance":
            out[k] = np.array(vals, dtype=np.float32)
        elif k == "scene_seed":
            out[k] = np.array(vals, dtype=np.int64)
        elif k == "positive":
            out[k] = np.array(vals, dtype=bool)
        else:
            out[k] = np.stack(vals)
    return out


def build(out: str, scenes: int, samples_per_scene: int, seed: int = 0, width: int = 320, height: int = 240,
          hfov_deg: float = 90.0, camera_height: float = 1.1, pitch_deg: float = 20.0, room_size: int = 16,
          val_frac: float = 0.1, test_frac: float = 0.1, negative_frac: float = 0.5, shard_size: int = 128,
          min_pixels: int = 12, progress: bool = True, command: Sequence[str] | None = None,
          looks: str = "detector", splits: Sequence[str] = SPLITS, fan_params=None, objects: str = "primitives",
          asset_split: str = "all", world: str = "procedural", textures: float = 0.0,
          generated_share: float | None = None) -> dict:
    """Build the dataset into ``out``; returns the manifest (also written to ``out/manifest.json``).

    ``objects`` / ``asset_split`` / ``world`` / ``textures``: as the suites' (:func:`.generate.generate_scene`),
    plus ``world="mixed"``: each scene dressed (``assets``) or not by a draw from its seed, half and half;
    with ``assets`` the named objects are the catalogued assets of ``asset_split``, with ``mixed``
    those and the primitive objects
    and every sample carries ``asset`` and ``asset_split`` (for ``python -m lcom.stats``'s per-split rows).
    ``generated_share``: the share of mesh objects drawn from generated objects (:mod:`.shapes`, a catalogue
    registered with ``use_catalogue``), the rest from the other catalogued assets.
    """
    from tqdm import tqdm

    from .render import SceneRenderer

    if scenes < 1 or samples_per_scene < 1:
        raise ValueError("need at least one scene and one sample per scene")
    if looks not in LOOKS:
        raise ValueError(f"looks must be 'detector' (training samples), 'search' (calibration looks) or "
                         f"'correlated' (looks for a correlated object), got {looks!r}")
    bad = sorted(set(splits) - set(SPLITS))
    if bad:
        raise ValueError(f"unknown splits {bad}; valid: {', '.join(SPLITS)}")
    from lcom.api import FanParams, FanTable

    fan_params = fan_params or FanParams()
    check_objects(objects)
    cat_lib.check_split(asset_split)
    labelled = objects != "primitives"
    if world not in WORLDS:
        raise ValueError(f"unknown world {world!r}; choose one of {', '.join(WORLDS)}")
    os.makedirs(os.path.join(out, "scenes"), exist_ok=True)
    split_of = {}
    for split, idx in split_scenes(scenes, seed, val_frac, test_frac).items():
        for i in idx:
            split_of[i] = split
    renderer = SceneRenderer(width, height, hfov_deg)
    table = load_table() if looks == "correlated" else None
    types = list(ROOM_TYPES)
    buffers: dict[str, list[dict]] = {s: [] for s in SPLITS}
    info = {s: {"scenes": [], "shards": [], "samples": 0, "positives": 0} for s in SPLITS}

    def flush(split: str) -> None:
        buf = buffers[split]
        if not buf:
            return
        name = f"{split}-{len(info[split]['shards']):04d}.npz"
        np.savez_compressed(os.path.join(out, name), **_stack(buf))
        info[split]["shards"].append(name)
        info[split]["samples"] += len(buf)
        info[split]["positives"] += int(sum(s["positive"] for s in buf))
        buffers[split] = []

    bar = tqdm(total=scenes * samples_per_scene, desc="household dataset", unit="sample", disable=not progress)
    for i in range(scenes):
        sseed = derive_seed("dataset", seed, i)
        split = split_of[i]
        if split not in splits:
            bar.update(samples_per_scene)
            continue
        scene = generate_scene(sseed, room_size, room_size, room_type=types[i % 4] if room_size <= 22 else None,
                               name=f"dataset-{seed}-{i:04d}", objects=objects, split=asset_split,
                               world=scene_world(world, sseed), textures=textures, generated_share=generated_share)
        scene.save(os.path.join(out, "scenes", f"{sseed}.json"))
        info[split]["scenes"].append(sseed)
        renderer.load(scene)
        rng = random.Random(derive_seed("samples" if looks == "detector" else "search-looks", seed, i))
        sampler = SceneSampler(scene, renderer, rng, camera_height, pitch_deg, min_pixels,
                               split=asset_split if labelled else None, primitives_named=objects == "mixed")
        fan = FanTable(scene.gridmap, fan_params) if looks != "detector" else None
        for _ in range(samples_per_scene):
            want_neg = rng.random() < negative_frac
            if looks == "search":
                s = sampler.search_look(fan, not want_neg)
            elif looks == "correlated":
                s = correlated_look(sampler, fan, table, not want_neg)
            else:
                s = sampler.negative() if want_neg else sampler.positive()
                if s is None:
                    s = sampler.positive() if want_neg else sampler.negative()
            if s is not None:
                buffers[split].append(s)
                if len(buffers[split]) >= shard_size:
                    flush(split)
            bar.update(1)
    bar.close()
    for s in SPLITS:
        flush(s)
    renderer.close()
    manifest = {
        "format": FORMAT, "version": VERSION, "seed": seed, "scenes": scenes,
        "samples_per_scene": samples_per_scene, "width": width, "height": height, "hfov_deg": hfov_deg,
        "camera_height": camera_height, "pitch_deg": pitch_deg, "room_size": room_size,
        "negative_frac": negative_frac, "min_pixels": min_pixels, "distance_bins": DIST_BINS,
        "looks": looks, "fan": {"fov_deg": fan_params.fov_deg, "min_range": fan_params.min_range,
                                "max_range": fan_params.max_range},
        "splits": info, "vocabulary": list(language.VOCABULARY), "categories": sorted(lib.CATEGORIES),
        "colours": list(lib.COLOURS), "command": list(command) if command else None,
    }
    if textures:
        manifest.update(textures=textures)
    if generated_share is not None:
        manifest.update(generated_share=generated_share)
    if labelled or world != "procedural":
        manifest.update(objects=objects, asset_split=asset_split, world=world,
                        assets=sorted({e["id"] for e in asset_pool(asset_split)}) if labelled else [])
    with open(os.path.join(out, "manifest.json"), "w", encoding="utf-8") as f:
        json.dump(manifest, f, indent=1)
    return manifest


#: ``--world``: every scene procedural, every scene dressed, or each by a draw from its seed
WORLDS = ("procedural", "assets", "mixed")


def scene_world(world: str, scene_seed: int) -> str:
    """The look of one scene of a ``world`` dataset (``mixed``: dressed for half the scene seeds)."""
    if world != "mixed":
        return world
    return "assets" if random.Random(derive_seed("world", scene_seed)).random() < 0.5 else "procedural"


# ---------------------------------------------------------------- loading
def _manifest(root: str) -> dict:
    path = os.path.join(root, "manifest.json")
    if not os.path.exists(path):
        raise FileNotFoundError(f"{path} not found: build the dataset with "
                                "`python -m lcom_plugins.environments.household.dataset --out {root} ...`")
    with open(path, encoding="utf-8") as f:
        return json.load(f)


def shard_paths(root: str, split: str) -> list[str]:
    if split not in SPLITS:
        raise ValueError(f"unknown split {split!r}; valid: {', '.join(SPLITS)}")
    return [os.path.join(root, s) for s in _manifest(root)["splits"][split]["shards"]]


def iter_samples(root: str, split: str, keys: Sequence[str] | None = None) -> Iterator[dict]:
    """Yield one dict per sample of ``split`` (``keys``: only these arrays; ``objects`` stays a JSON string)."""
    for path in shard_paths(root, split):
        with np.load(path) as z:
            names = list(keys) if keys is not None else list(z.files)
            arrays = {k: z[k] for k in names}
        n = len(next(iter(arrays.values())))
        for j in range(n):
            yield {k: (v[j].item() if v.ndim == 1 and v.dtype.kind in "U" else v[j]) for k, v in arrays.items()}


def load_split(root: str, split: str, keys: Sequence[str] | None = None) -> dict[str, np.ndarray]:
    """All shards of ``split`` concatenated: key → array with N rows."""
    parts: dict[str, list[np.ndarray]] = {}
    for path in shard_paths(root, split):
        with np.load(path) as z:
            for k in (keys if keys is not None else z.files):
                parts.setdefault(k, []).append(z[k])
    return {k: np.concatenate(v) for k, v in parts.items()}


def _use_generated(p: argparse.ArgumentParser, a) -> None:
    """Register ``--generated`` catalogues after checking they hold generated train objects only."""
    if a.objects == "primitives" or a.asset_split != "train":
        p.error("--generated is for training data: it needs --objects assets or mixed and --asset-split train")
    if not 0.0 <= a.generated_share <= 1.0:
        p.error(f"--generated-share must be a share in [0, 1], got {a.generated_share}")
    for f in a.generated:
        try:
            entries = cat_lib.read_catalogue(f)
        except cat_lib.CatalogueError as e:
            p.error(str(e))
        bad = [e["id"] for e in entries if e.get("source") != "generated" or e["split"] != "train"]
        if bad or not entries:
            p.error(f"--generated {f!r} must hold generated train objects only"
                    + (f" ({bad[0]!r} is not one)" if bad else " (it is empty)"))
    cat_lib.use_catalogue(*a.generated)


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m lcom_plugins.environments.household.dataset",
                                description="Build a detector-training dataset from household scenes.")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--scenes", type=int, default=40)
    p.add_argument("--samples-per-scene", type=int, default=40)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--width", type=int, default=320)
    p.add_argument("--height", type=int, default=240)
    p.add_argument("--hfov", type=float, default=90.0, help="horizontal field of view, degrees")
    p.add_argument("--camera-height", type=float, default=1.1)
    p.add_argument("--pitch", type=float, default=20.0, help="camera pitch down, degrees")
    p.add_argument("--room-size", type=int, default=16, help="room side in cells (0.25 m)")
    p.add_argument("--val-frac", type=float, default=0.1)
    p.add_argument("--test-frac", type=float, default=0.1)
    p.add_argument("--negative-frac", type=float, default=0.5)
    p.add_argument("--shard-size", type=int, default=128)
    p.add_argument("--min-pixels", type=int, default=12, help="fewest visible target pixels for a positive")
    p.add_argument("--looks", choices=LOOKS, default="detector",
                   help="detector: training samples; search: looks as a search takes them (o in V or not), "
                        "to calibrate g_L and the evidence densities; correlated: a correlated object's looks "
                        "beside a search for a target (its own evidence densities, calibration.correlated)")
    p.add_argument("--splits", default="train,val,test", help="comma-separated splits to build (others skipped)")
    p.add_argument("--fan-max-range", type=float, default=None, help="--looks search: the fan's max range (m)")
    p.add_argument("--objects", choices=OBJECT_KINDS, default="primitives",
                   help="primitives | assets (catalogued mesh objects, docs/household.md) | mixed")
    p.add_argument("--asset-split", choices=cat_lib.SPLIT_CHOICES, default="all",
                   help="with --objects assets/mixed: the split of the named objects")
    p.add_argument("--world", choices=WORLDS, default="procedural",
                   help="assets: rooms dressed with the asset packs' textures; mixed: half the scenes")
    p.add_argument("--textures", type=float, default=0.0,
                   help="share of primitive objects wearing a pack image tinted by their colour "
                        "(domain randomisation, docs/household.md)")
    p.add_argument("--catalogue", action="append", help="your own catalogue file (repeatable)")
    p.add_argument("--generated", action="append", metavar="FILE",
                   help="a catalogue of generated training objects (python -m lcom_plugins.environments.household."
                        "shapes build; repeatable); needs --objects assets/mixed --asset-split train")
    p.add_argument("--generated-share", type=float, default=0.5,
                   help="with --generated: the share of mesh objects that are generated ones (default 0.5)")
    p.add_argument("--no-progress", action="store_true")
    a = p.parse_args(argv)
    if not 0.0 <= a.textures <= 1.0:
        p.error(f"--textures must be a share in [0, 1], got {a.textures}")
    if a.catalogue:
        cat_lib.use_catalogue(*a.catalogue)
    if a.generated:
        _use_generated(p, a)
    from lcom.api import FanParams

    fan = FanParams(max_range=a.fan_max_range) if a.fan_max_range else FanParams()
    m = build(a.out, a.scenes, a.samples_per_scene, a.seed, a.width, a.height, a.hfov, a.camera_height, a.pitch,
              a.room_size, a.val_frac, a.test_frac, a.negative_frac, a.shard_size, a.min_pixels,
              progress=not a.no_progress, command=sys.argv if argv is None else ["dataset", *argv],
              looks=a.looks, splits=[x for x in a.splits.split(",") if x], fan_params=fan, objects=a.objects,
              asset_split=a.asset_split, world=a.world, textures=a.textures,
              generated_share=a.generated_share if a.generated else None)
    for s in SPLITS:
        d = m["splits"][s]
        print(f"{s}: {len(d['scenes'])} scenes, {d['samples']} samples ({d['positives']} positive), "
              f"{len(d['shards'])} shards")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
