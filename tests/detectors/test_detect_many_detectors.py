"""detect_many of hu and vild: one image, N expressions, exactly the N detect calls' masks, cells and confidences."""

from __future__ import annotations

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from lcom.model.camera import Camera, Intrinsics, robot_camera_pose  # noqa: E402
from lcom.model.fan import FanParams, FanTable  # noqa: E402
from lcom.model.grid import GridMap, Pose  # noqa: E402
from lcom.model.noise import NoiseParams  # noqa: E402
from lcom.model.problem import SearchProblem  # noqa: E402
from lcom.plugin.interfaces import Frame  # noqa: E402

GRID = GridMap(np.zeros((24, 24), dtype=np.int8), 0.25)
POSE = Pose(12, 1, 0)  # facing north, the synthetic room's 0.8-4 m of depth ahead
PROBLEM = SearchProblem(GRID, FanTable(GRID, FanParams(90.0, 0.5, 4.0)), NoiseParams(0.5, 0.6, 0.9))
EXPRESSIONS = ("the red ball", "the blue box", "the yellow mug")


def frames(n=3):
    """Synthetic RGB-D frames (objects of named colours on a floor and a wall) seen from POSE."""
    from lcom_plugins.detectors.vild.synthetic import render

    cam = Camera(Intrinsics.from_fov(160, 120, 90.0), robot_camera_pose(POSE, GRID, height=1.0, pitch_deg=20.0))
    out = []
    for seed in range(n):
        f = render(np.random.default_rng(seed))
        out.append(Frame(pose=POSE, rgb=f.rgb, depth=f.depth, camera=cam, target_cell=(3, 3)))
    return out


def assert_same(many, single):
    assert len(many) == len(single)
    for a, b in zip(many, single):
        assert a.cell == b.cell and a.confidence == b.confidence  # exactly, not approximately
        assert a.mask.dtype == b.mask.dtype == bool and np.array_equal(a.mask, b.mask)


@pytest.fixture(scope="module")
def tiny_hu(tmp_path_factory):
    """A random Hu net whose scores are spread like a trained one's (masks, raw confidence, no head)."""
    from lcom_plugins.detectors.hu import HuDetector
    from lcom_plugins.detectors.hu import checkpoint as ck
    from lcom_plugins.detectors.hu.model import HuConfig, HuSegmenter

    torch.manual_seed(0)
    model = HuSegmenter(HuConfig(widths=(4, 8, 8, 8), dim=8, hidden=8, text_hidden=16))
    with torch.no_grad():
        for p in model.parameters():
            p.normal_(0.0, 0.6)
    path = tmp_path_factory.mktemp("ckpt") / "tiny.pt"
    ck.save(path, model, (24, 32), {})
    return HuDetector(checkpoint=str(path))


@pytest.fixture(scope="module")
def shipped_hu():
    """The shipped checkpoint: a confidence head that verifies masks with the auxiliary maps."""
    from lcom_plugins.detectors.hu import HuDetector

    det = HuDetector(num_threads=1)
    assert det.confidence_head is not None
    return det


@pytest.fixture(scope="module")
def vild():
    from lcom_plugins.detectors.vild.detector import VildDetector

    return VildDetector(num_threads=1)


@pytest.mark.parametrize("name", ["tiny_hu", "shipped_hu", "vild"])
def test_detect_many_equals_one_detect_call_per_expression(name, request):
    det = request.getfixturevalue(name)
    masks = 0
    for frame in frames():
        many = det.detect_many(frame, EXPRESSIONS, PROBLEM)
        assert_same(many, [det.detect(frame, e, PROBLEM) for e in EXPRESSIONS])
        assert len({d.confidence for d in many}) == len(EXPRESSIONS)  # each expression's own, not one repeated
        masks += sum(d.mask.any() for d in many)
        # the order follows the expressions; one expression is detect's own answer
        assert_same(det.detect_many(frame, EXPRESSIONS[::-1], PROBLEM), many[::-1])
        assert_same(det.detect_many(frame, EXPRESSIONS[1:2], PROBLEM), many[1:2])
    if name != "shipped_hu":  # vild always returns a region; the spread random net has masks
        assert masks >= 3


def test_hu_encodes_the_image_once_and_runs_its_head_per_expression(tiny_hu, monkeypatch):
    calls = {"features": 0, "head": 0}
    model = tiny_hu.model
    features, head = model.features, model.head

    def count(kind, fn):
        def wrapped(*a, **kw):
            calls[kind] += 1
            return fn(*a, **kw)
        return wrapped

    monkeypatch.setattr(model, "features", count("features", features))
    monkeypatch.setattr(model, "head", count("head", head))
    tiny_hu.detect_many(frames(1)[0], EXPRESSIONS, PROBLEM)
    assert calls == {"features": 1, "head": 3}
    for e in EXPRESSIONS:
        tiny_hu.detect(frames(1)[0], e, PROBLEM)
    assert calls == {"features": 4, "head": 6}


def test_vild_proposes_and_encodes_regions_once_and_scores_them_in_one_product(vild, monkeypatch):
    import lcom_plugins.detectors.vild.detector as mod

    calls = {"propose": 0, "regions": 0, "text": []}
    propose, regions, text = mod.propose, vild.backend.encode_regions, vild.backend.encode_text
    monkeypatch.setattr(mod, "propose", lambda *a: calls.__setitem__("propose", calls["propose"] + 1) or propose(*a))
    monkeypatch.setattr(vild.backend, "encode_regions",
                        lambda *a: calls.__setitem__("regions", calls["regions"] + 1) or regions(*a))
    monkeypatch.setattr(vild.backend, "encode_text", lambda t: calls["text"].append(list(t)) or text(t))
    frame = frames(1)[0]
    vild.detect_many(frame, EXPRESSIONS, PROBLEM)
    assert calls == {"propose": 1, "regions": 1, "text": [list(EXPRESSIONS)]}  # every embedding in one [N, D] matrix
    # the scores are the product of the region and text embeddings, by hand
    rs = propose(frame.rgb, frame.depth, vild.proposal_config)
    e, t = regions(frame.rgb, frame.depth, rs), text(list(EXPRESSIONS))
    s = vild.backend.score_many(frame.rgb, frame.depth, rs, EXPRESSIONS)
    assert s.shape == (len(rs), 3) and s.dtype == np.float32
    assert np.allclose(s, e @ t.T, atol=1e-5)
    for j, x in enumerate(EXPRESSIONS):
        assert np.array_equal(s[:, j], vild.backend.score(frame.rgb, frame.depth, rs, x))
    assert vild.backend.score_many(frame.rgb, frame.depth, [], EXPRESSIONS).shape == (0, 3)


def test_an_empty_expression_is_refused_before_any_work(vild, tiny_hu):
    for det in (vild, tiny_hu):
        with pytest.raises(ValueError, match="the language expression is empty"):
            det.detect_many(frames(1)[0], ["the red ball", "  "], PROBLEM)
