"""Hu-style segmenter: tokenizer, model shapes, and that a tiny model can learn."""

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from lcom_plugins.detectors.hu.model import (  # noqa: E402
    HuConfig,
    HuSegmenter,
    coordinate_channels,
    images_to_tensor,
    pad_tokens,
)
from lcom_plugins.detectors.hu.synthetic import make_samples  # noqa: E402
from lcom_plugins.detectors.hu.train import loss_fn, mirror_ids  # noqa: E402
from lcom_plugins.detectors.hu.vocab import UNK, Vocabulary, words  # noqa: E402


def test_tokenizer_lowercases_and_maps_unknown_words_to_unk():
    v = Vocabulary.build(["the red mug", "The blue bowl, on the LEFT"])
    assert v.tokens[:2] == ["<pad>", UNK]
    assert words("The blue bowl, on the LEFT!") == ["the", "blue", "bowl", "on", "the", "left"]
    ids = v.encode("the purple mug")
    assert ids[0] == v.index["the"] and ids[1] == 1 and ids[2] == v.index["mug"]
    assert v.unknown_words("the purple mug") == ["purple"]
    with pytest.raises(ValueError, match="no words"):
        v.encode("  ,, ")


def test_vocabulary_rejects_a_malformed_token_list():
    with pytest.raises(ValueError):
        Vocabulary(["mug", "cup"])


def test_mirroring_swaps_left_and_right():
    v = Vocabulary.build(["the mug on the left", "the cup on the right"])
    assert mirror_ids(v.encode("the mug on the left"), v) == v.encode("the mug on the right")


def test_coordinate_channels_by_hand():
    c = coordinate_channels(2, 4)
    assert c.shape == (8, 2, 4)
    # column 0 of 4: x from −1 to −0.5, centre −0.75; row 1 of 2: y from 0 to 1
    np.testing.assert_allclose(c[:3, 1, 0].numpy(), [-1.0, -0.75, -0.5])
    np.testing.assert_allclose(c[3:6, 1, 0].numpy(), [0.0, 0.5, 1.0])
    np.testing.assert_allclose(c[6:, 0, 0].numpy(), [0.25, 0.5])


@pytest.mark.parametrize("fusion,bow", [("concat", False), ("concat_mul", False), ("concat_mul", True)])
def test_scores_have_the_image_size_for_odd_sizes(fusion, bow):
    m = HuSegmenter(HuConfig(vocab_size=10, widths=(4, 8, 8, 8), visual_dim=8, fuse_dim=8, fusion=fusion,
                             text_bow=bow)).eval()
    tok, lengths = pad_tokens([[2, 3], [4, 5, 6]])
    with torch.no_grad():
        s = m(torch.rand(2, 3, 30, 50), tok, lengths)
    assert s.shape == (2, 30, 50)


def test_bag_of_words_padding_does_not_change_the_text_vector():
    m = HuSegmenter(HuConfig(vocab_size=10, widths=(4, 8, 8, 8), visual_dim=8, fuse_dim=8, text_bow=True)).eval()
    with torch.no_grad():
        a = m.encode_text(*pad_tokens([[2, 3]]))
        b = m.encode_text(*pad_tokens([[2, 3], [4, 5, 6, 7, 8]]))[:1]
    torch.testing.assert_close(a, b)


def test_the_text_changes_the_scores():
    torch.manual_seed(0)
    m = HuSegmenter(HuConfig(vocab_size=10, widths=(4, 8, 8, 8), visual_dim=8, fuse_dim=8)).eval()
    x = torch.rand(1, 3, 24, 32)
    with torch.no_grad():
        a = m(x, *pad_tokens([[2, 3]]))
        b = m(x, *pad_tokens([[4, 5]]))
    assert not torch.allclose(a, b)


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
    vocab = Vocabulary.build(d["expression"])
    m = HuSegmenter(HuConfig(vocab_size=len(vocab), widths=(8, 16, 16, 16), visual_dim=16, fuse_dim=32))
    opt = torch.optim.Adam(m.parameters(), lr=1e-2)
    rgb = images_to_tensor(d["rgb"])
    tok, lengths = pad_tokens([vocab.encode(e) for e in d["expression"]])
    mask, pos = torch.from_numpy(d["mask"]), torch.from_numpy(d["positive"])

    def iou():
        m.eval()
        with torch.no_grad():
            pred = m(rgb, tok, lengths) > 0
        m.train()
        p = pos.numpy()
        inter = (pred & mask).sum((1, 2)).numpy()[p]
        union = (pred | mask).sum((1, 2)).numpy()[p]
        return float(np.mean(inter / np.maximum(union, 1))), pred

    iou0, _ = iou()
    losses = []
    for _ in range(100):
        loss, _ = loss_fn(m(rgb, tok, lengths), mask, pos, 1.0, 1.0, 4)
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(float(loss.detach()))
    iou1, pred = iou()
    assert np.mean(losses[-10:]) < 0.3 * np.mean(losses[:5])
    assert iou1 > 0.5 and iou1 > iou0 + 0.3
    # and the negatives (target absent) come out empty
    assert not pred[~pos].any()


def test_split_fusion_equals_hu_tiling():
    # W·[v̂; tile(t̂); xy; v̂⊙u] computed literally must equal the model's split form.
    import torch.nn.functional as F

    torch.manual_seed(0)
    m = HuSegmenter(HuConfig(vocab_size=10, widths=(4, 8, 8, 8), visual_dim=8, fuse_dim=8)).eval()
    x = torch.rand(2, 3, 24, 32)
    tok, lengths = pad_tokens([[2, 3], [4, 5, 6]])
    with torch.no_grad():
        v = F.normalize(m.encode_image(x), dim=1)
        t = F.normalize(m.encode_text(tok, lengths), dim=1)
        b, d, fh, fw = v.shape
        tiled = torch.cat([v, t[:, :, None, None].expand(-1, -1, fh, fw),
                           coordinate_channels(fh, fw).expand(b, -1, -1, -1),
                           v * m.text_to_visual(t)[:, :, None, None]], 1)
        wp = m.fuse_pixel.weight
        w = torch.cat([wp[:, :d], m.fuse_text.weight[:, :, None, None], wp[:, d:]], 1)
        s = m.score(F.relu(F.conv2d(tiled, w, m.fuse_pixel.bias)))
        s = F.interpolate(s, size=(24, 32), mode="bilinear", align_corners=False)[:, 0]
        torch.testing.assert_close(s, m(x, tok, lengths))
