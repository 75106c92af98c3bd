"""The shipped weights on frames the household simulator renders from scenes it never trained on."""

import math
import random

import numpy as np
import pytest

torch = pytest.importorskip("torch")
household = pytest.importorskip("lcom_plugins.environments.household")

from lcom.model.camera import Camera, robot_camera_pose  # noqa: E402
from lcom.model.fan import FanParams, FanTable  # noqa: E402
from lcom.model.grid import FREE, Direction, Pose  # noqa: E402
from lcom.model.noise import NoiseParams  # noqa: E402
from lcom.model.problem import SearchProblem  # noqa: E402
from lcom.plugin.interfaces import Frame  # noqa: E402
from lcom_plugins.detectors.hu import HuDetector  # noqa: E402
from lcom_plugins.detectors.hu import checkpoint as ck  # noqa: E402

pytestmark = pytest.mark.render
N_SCENES = 12  # 3 of each room type


def _renderer():
    from lcom_plugins.environments.household.render import RenderBackendError, SceneRenderer

    try:
        return SceneRenderer(320, 240, 90.0)
    except RenderBackendError as e:  # a missing GL backend must not hide these checks
        pytest.fail(f"no MuJoCo GL backend: {e}")


def _plain_view(scene, renderer, i):
    """The pose 1–2 m from object i, facing it, where it shows the most pixels (≥ 300)."""
    o = scene.objects[i]
    res = scene.resolution
    occupied = {tuple(x.cell) for x in scene.objects}
    best = None
    for y, x in np.argwhere(scene.gridmap.cells == FREE):
        if (int(x), int(y)) in occupied:
            continue
        dx, dy = o.pos[0] - (x + 0.5) * res, o.pos[1] - (y + 0.5) * res
        if not 1.0 <= math.hypot(dx, dy) <= 2.0:
            continue
        for t in range(4):
            bearing = (math.degrees(math.atan2(dy, dx) - Direction(t).yaw) + 180) % 360 - 180
            if abs(bearing) < 25:
                pose = Pose(int(x), int(y), t)
                T = robot_camera_pose(pose, scene.gridmap, 1.1, 20.0)
                rgb, depth, seg = renderer.render(T)
                n = int((seg == i).sum())
                if n >= 300 and (best is None or n > best[0]):
                    best = (n, pose, T, rgb, depth)
    return best


def make_cases():
    """(scene, pose, frame, target cell, expression, absent expression) per unseen scene."""
    from lcom_plugins.environments.household import language
    from lcom_plugins.environments.household.generate import generate_scene
    from lcom_plugins.environments.household.suites import derive_seed

    renderer = _renderer()
    out = []
    try:
        for k in range(N_SCENES):
            scene = generate_scene(derive_seed("hu-shipped-test", k), 16, 16,
                                   room_type=("kitchen", "living_room", "bedroom", "bathroom")[k % 4])
            renderer.load(scene)
            rng = random.Random(k)
            for i in rng.sample(range(len(scene.objects)), len(scene.objects)):
                view = _plain_view(scene, renderer, i)
                if view is None:
                    continue
                _, pose, T, rgb, depth = view
                expr = language.refer(scene, i, pose, random.Random(i))
                absent = language.phrase(language.absent_spec(scene, rng), "the {np}{rel}")
                if expr is None:
                    continue
                cam = Camera(renderer.intrinsics, T)
                out.append((scene, pose, Frame(pose=pose, rgb=rgb, depth=depth, camera=cam),
                            tuple(scene.objects[i].cell), expr, absent))
                break
    finally:
        renderer.close()
    assert len(out) == N_SCENES
    return out


@pytest.fixture(scope="module")
def cases():
    return make_cases()


@pytest.fixture(scope="module")
def det():
    return HuDetector()  # checkpoint=None → the shipped hu_negatives.pt


def test_shipped_weights_exist_and_load_weights_only():
    path = ck.resolve(None)
    assert path.name == "hu_negatives.pt" and path.stat().st_size < 5_000_000
    raw = torch.load(path, weights_only=True)
    assert raw["format"] == ck.FORMAT and raw["meta"]["negatives"] is True and raw["image_size"] == [240, 320]
    det = HuDetector()
    assert det.threshold == raw["meta"]["threshold"]  # the threshold tuned on validation scenes
    assert det.confidence_head is not None  # the trained confidence ships with the weights


def _problem(scene):
    return SearchProblem(scene.gridmap, FanTable(scene.gridmap, FanParams()), NoiseParams(1.0, 0.6, 0.9))


def test_detects_a_plainly_visible_target(cases, det):
    # Held-out TPR 0.702 on the fresh test set (MODEL_CARD.md); a plainly visible target 1-2 m ahead is found at the
    # right cell in most of these unseen scenes, and the trained confidence P(hit) separates the
    # visible targets from absent objects in the same frames.
    hits, c_visible, c_absent = 0, [], []
    for scene, _pose, frame, cell, expr, absent in cases:
        d = det.detect(frame, expr, _problem(scene))
        hits += d.cell is not None and math.dist(d.cell, cell) <= 1.5
        c_visible.append(d.confidence)
        c_absent.append(det.detect(frame, absent, _problem(scene)).confidence)
    assert hits >= 6, f"only {hits} of {N_SCENES} plainly visible targets found"  # 7 measured (previous weights: 4)
    assert np.mean(c_visible) > np.mean(c_absent)


def test_absent_object_gives_null(cases, det):
    nulls = 0
    for scene, _pose, frame, _cell, _, absent in cases:
        d = det.detect(frame, absent, _problem(scene))
        assert np.isfinite(d.confidence)
        nulls += d.cell is None
    assert nulls >= N_SCENES - 1, f"only {nulls}/{N_SCENES} absent objects gave NULL"


def test_the_ablation_without_negatives_says_null_less_often(cases, det):
    # the paper's point: trained without negatives, the segmenter marks *something* for an absent object.
    # Held-out TNR 0.504 against 0.926 (fresh test set; MODEL_CARD.md); on these 12 plain cases
    # 9 NULLs against 12.
    ablation = HuDetector(checkpoint="hu_no_negatives")
    nulls = sum(ablation.detect(f, absent, _problem(sc)).cell is None for sc, _, f, _, _, absent in cases)
    with_negatives = sum(det.detect(f, absent, _problem(sc)).cell is None for sc, _, f, _, _, absent in cases)
    assert with_negatives >= N_SCENES - 1 and nulls <= with_negatives - 3, \
        f"{nulls}/{N_SCENES} absent objects gave NULL without negatives, {with_negatives} with them"


def test_passes_the_conformance_checker(det):
    from lcom.plugin.testing import check_detector
    from lcom_plugins.environments.household import HouseholdEnv

    env = HouseholdEnv(suite="smoke")
    try:
        check_detector(det, env=env, looks=24)
    finally:
        env.close()
