"""ViLD embedding backends: open_clip with a random-init model (offline), bad input, text cache."""

from __future__ import annotations

import json

import numpy as np
import pytest

from lcom_plugins.detectors.vild.backends import EmbeddingBackend, hide_triton, normalize_expression
from lcom_plugins.detectors.vild.proposals import propose
from lcom_plugins.detectors.vild.synthetic import render

# A CLIP small enough for CI: same code path as ViT-B-32, ~3 M parameters (mostly the token table).
TINY = {"embed_dim": 32, "vision_cfg": {"image_size": 32, "layers": 1, "width": 32, "head_width": 16, "patch_size": 8},
        "text_cfg": {"context_length": 77, "vocab_size": 49408, "width": 32, "heads": 2, "layers": 1}}


@pytest.fixture(scope="module")
def tiny_config(tmp_path_factory):
    with hide_triton():  # an EGL-rendering test may have run in this process: see hide_triton
        pytest.importorskip("open_clip")
    p = tmp_path_factory.mktemp("clip") / "lcom-tiny-clip.json"
    p.write_text(json.dumps(TINY))
    return str(p)


@pytest.fixture(scope="module")
def frame():
    return render(np.random.default_rng(3))


def test_open_clip_random_init_scores_regions(tiny_config, frame):
    from lcom_plugins.detectors.vild.detector import VildDetector

    det = VildDetector(backend="open_clip", model=tiny_config, pretrained=None, templates=["{}.", "a photo of {}."])
    b = det.backend
    assert b.dim == 32 and b.image_size == 32
    regions = propose(frame.rgb, frame.depth)
    e = b.encode_regions(frame.rgb, frame.depth, regions)
    assert e.shape == (len(regions), 32)
    np.testing.assert_allclose(np.linalg.norm(e, axis=1), 1.0, atol=1e-5)
    # Prompt ensembling: the text embedding is the normalised mean of the templates' embeddings.
    import torch

    with torch.inference_mode():
        per = b.model.encode_text(b.tokenizer(["red ball.", "a photo of red ball."])).float()
    per = torch.nn.functional.normalize(per, dim=-1).mean(0)
    np.testing.assert_allclose(b.encode_text(["red ball"])[0], (per / per.norm()).numpy(), atol=1e-5)
    mask, c = det.segment(frame.rgb, frame.depth, "red ball")
    scores = b.score(frame.rgb, frame.depth, regions, "red ball")
    assert c == pytest.approx(float(scores.max()), abs=1e-6)
    assert mask.any() and np.array_equal(mask, regions[int(np.argmax(scores))].mask)


def test_open_clip_loads_a_local_checkpoint(tiny_config, tmp_path, frame):
    import torch

    from lcom_plugins.detectors.vild.backends import OpenClipBackend

    a = OpenClipBackend(tiny_config, pretrained=None)
    ckpt = tmp_path / "tiny.pt"
    torch.save(a.model.state_dict(), ckpt)
    b = OpenClipBackend(tiny_config, pretrained=str(ckpt))
    regions = propose(frame.rgb, frame.depth)
    np.testing.assert_allclose(a.encode_regions(frame.rgb, frame.depth, regions),
                               b.encode_regions(frame.rgb, frame.depth, regions), atol=1e-5)
    np.testing.assert_allclose(a.encode_text(["a mug"]), b.encode_text(["a mug"]), atol=1e-5)


def test_open_clip_bad_input(tiny_config):
    from lcom_plugins.detectors.vild.backends import OpenClipBackend

    with pytest.raises(ValueError, match=r"unknown open_clip model 'ViT-Nope'.*ViT-B-32"):
        OpenClipBackend("ViT-Nope")
    with pytest.raises(FileNotFoundError, match="checkpoint not found"):
        OpenClipBackend("ViT-B-32", pretrained="/no/such/clip.pt")
    with pytest.raises(ValueError, match="unknown pretrained tag 'bogus'.*openai"):
        OpenClipBackend("ViT-B-32", pretrained="bogus")
    with pytest.raises(FileNotFoundError, match="model config not found"):
        OpenClipBackend("/no/such/config.json")
    with pytest.raises(ValueError, match="'{}'"):
        OpenClipBackend(tiny_config, templates=["no placeholder"])


def test_minilm_missing_weights_is_a_clear_error(tmp_path):
    from lcom_plugins.detectors.vild.detector import VildDetector

    with pytest.raises(FileNotFoundError, match="region-encoder weights not found.*train"):
        VildDetector(weights=str(tmp_path / "missing.pt"))
    with pytest.raises(ValueError, match="unknown ViLD embedding backend"):
        VildDetector(backend="clip4")


def test_minilm_weights_by_shipped_name(tmp_path, monkeypatch):
    import shutil

    pytest.importorskip("torch")
    from lcom_plugins.detectors.vild import backends

    shipped = tmp_path / "weights"
    shipped.mkdir()
    shutil.copy(backends.DEFAULT_WEIGHTS, shipped / "other_encoder.pt")
    monkeypatch.setattr(backends, "WEIGHTS_DIR", shipped)
    b = backends.MiniLMBackend(weights="other_encoder")
    assert b.weights == shipped / "other_encoder.pt"
    with pytest.raises(FileNotFoundError, match=r"shipped: \['other_encoder'\]"):
        backends.MiniLMBackend(weights="nope")


class _Counting(EmbeddingBackend):
    dim = 3

    def __init__(self):
        super().__init__()
        self.calls = []

    def _encode_text(self, texts):
        self.calls.append(list(texts))
        return np.array([[len(t), 1.0, 0.0] for t in texts])

    def encode_regions(self, rgb, depth, regions):  # pragma: no cover - not used
        raise NotImplementedError


def test_text_cache_encodes_each_expression_once():
    b = _Counting()
    e1 = b.encode_text(["The red mug.", "a ball"])
    e2 = b.encode_text(["the  red mug", "A ball"])
    assert b.calls == [["a ball", "the red mug"]]
    np.testing.assert_allclose(e1, e2)
    np.testing.assert_allclose(np.linalg.norm(e1, axis=1), 1.0)
    assert normalize_expression("  Find the RED mug. ") == "find the red mug"


def test_hide_triton_blocks_the_import_only_inside_the_block():
    # In a fresh interpreter: another test may already have imported triton here.
    import subprocess
    import sys

    code = (
        "import sys\n"
        "from lcom_plugins.detectors.vild.backends import hide_triton\n"
        "with hide_triton('cpu'):\n"
        "    try:\n"
        "        import triton\n"
        "        raise SystemExit('triton imported inside hide_triton')\n"
        "    except ImportError:\n"
        "        pass\n"
        "assert 'triton' not in sys.modules\n"
        "print('ok')\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr
