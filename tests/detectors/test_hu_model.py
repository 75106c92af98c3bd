"""Hu-style segmenter: model shapes, the many-captions-per-image trick, mirroring, and that a tiny model learns."""

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from lcom_plugins.detectors.hu.batches import mirror  # noqa: E402
from lcom_plugins.detectors.hu.model import (  # noqa: E402
    TEXT_DIM,
    HuConfig,
    HuSegmenter,
    coordinate_channels,
    images_to_tensor,
    upsample,
)
from lcom_plugins.detectors.hu.synthetic import make_samples  # noqa: E402
from lcom_plugins.detectors.hu.train import loss_fn  # noqa: E402

TINY = HuConfig(widths=(4, 8, 8, 8), dim=8, hidden=8, text_hidden=16)


def _text(n, seed=0):
    return torch.nn.functional.normalize(torch.randn(n, TEXT_DIM, generator=torch.Generator().manual_seed(seed)), dim=1)


def test_mirroring_swaps_left_and_right_words_only():
    assert mirror("the mug on your left") == "the mug on your right"
    assert mirror("the leftmost cup, right of the bowl") == "the rightmost cup, left of the bowl"
    assert mirror("the lefty bright mug") == "the lefty bright mug"  # whole words only


def test_coordinate_channels_by_hand():
    c = coordinate_channels(2, 4)
    assert c.shape == (8, 2, 4)
    # column 0 of 4: x from −1 to −0.5, centre −0.75; row 1 of 2: y from 0 to 1
    np.testing.assert_allclose(c[:3, 1, 0].numpy(), [-1.0, -0.75, -0.5])
    np.testing.assert_allclose(c[3:6, 1, 0].numpy(), [0.0, 0.5, 1.0])
    np.testing.assert_allclose(c[6:, 0, 0].numpy(), [0.25, 0.5])


@pytest.mark.parametrize("h,w", [(30, 50), (24, 32), (17, 23)])
def test_scores_have_the_image_size_for_odd_sizes(h, w):
    m = HuSegmenter(TINY).eval()
    with torch.no_grad():
        s = m(torch.rand(2, 3, h, w), _text(2))
    assert s.shape == (2, h, w)


def test_the_text_changes_the_scores():
    torch.manual_seed(0)
    m = HuSegmenter(TINY).eval()
    torch.nn.init.normal_(m.film[-1].weight, std=0.5)  # past initialisation, the FiLM head depends on the text
    x = torch.rand(1, 3, 24, 32)
    with torch.no_grad():
        a, b = m(x, _text(1, 1)), m(x, _text(1, 2))
    assert not torch.allclose(a, b)


def test_scoring_many_captions_per_image_equals_one_pass_each():
    # training encodes an image once and gathers its W1·ê for every caption (train.py)
    torch.manual_seed(0)
    m = HuSegmenter(TINY).eval()
    torch.nn.init.normal_(m.film[-1].weight, std=0.5)
    x, t = torch.rand(2, 3, 24, 32), _text(5)
    img = torch.tensor([0, 0, 1, 1, 1])
    with torch.no_grad():
        a = upsample(m.head(m.pre_head(m.features(x))[img], t), (24, 32))
        b = torch.cat([m(x[i: i + 1], t[k: k + 1]) for k, i in enumerate(img.tolist())])
    torch.testing.assert_close(a, b)


@pytest.fixture
def one_thread():
    # Small tensors on a busy 2-core machine: one thread is ~10x faster than two.
    n = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(n)


def test_tiny_model_overfits_a_few_samples(one_thread):
    torch.manual_seed(0)
    d = make_samples(6, seed=1, negatives=0.34)
    phrases = sorted(set(d["expression"]))
    table = _text(len(phrases), seed=3)  # any fixed embedding per phrase stands in for MiniLM here
    text = table[[phrases.index(e) for e in d["expression"]]]
    m = HuSegmenter(HuConfig(widths=(8, 16, 16, 16), dim=16, hidden=32, text_hidden=32))
    opt = torch.optim.Adam(m.parameters(), lr=1e-2)
    rgb = images_to_tensor(d["rgb"])
    mask, pos = torch.from_numpy(d["mask"]), torch.from_numpy(d["positive"])

    def iou():
        m.eval()
        with torch.no_grad():
            pred = m(rgb, text) > 0
        m.train()
        p = pos.numpy()
        inter = (pred & mask).sum((1, 2)).numpy()[p]
        union = (pred | mask).sum((1, 2)).numpy()[p]
        return float(np.mean(inter / np.maximum(union, 1))), pred

    iou0, _ = iou()
    losses = []
    for _ in range(120):
        loss, _ = loss_fn(m(rgb, text), mask, pos, 1.0, 1.0, 4)
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(float(loss.detach()))
    iou1, pred = iou()
    assert np.mean(losses[-10:]) < 0.3 * np.mean(losses[:5])
    assert iou1 > 0.5 and iou1 > iou0 + 0.3
    # and the negatives (target absent) come out empty
    assert not pred[~pos].any()
