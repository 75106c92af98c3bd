"""The Hu-style referring-expression segmenter (Hu et al. 2016), scaled for CPU.

    image (3×H×W) ─► fully convolutional encoder ─► visual map v  (C_v × H/s × W/s, s = stride)
    expression    ─► word embeddings ─► LSTM ─► text vector t (C_t)
                     (``text_bow``: t += W · mean word embedding, so that a word's
                     meaning reaches t without the LSTM having to carry it)
    fused(p) = [ v̂(p) ; t̂ ; xy(p) ; v̂(p) ⊙ W t̂ ]      (̂ = L2-normalised, xy = 8 coordinate channels)
    score(p) = 1×1 conv ∘ ReLU ∘ 1×1 conv (fused(p))     raw per-pixel score (a logit)
    scores    = bilinear upsampling ×s to H×W

Hu et al. concatenate v̂, t̂ and the spatial coordinates and apply 1×1
convolutions; ``fusion="concat_mul"`` (default) also concatenates the
element-wise product of v̂ with a projection of t̂, which lets a small model
learn "red AND mug" with fewer hidden units. ``fusion="concat"`` is Hu's.

Stride: the default encoder keeps a stride-4 map. At 320×240 with a 90°
field of view, f = 160 px, so a 10 cm mug at 4 m spans 4 px: one feature cell
at stride 4, nothing at stride 8 (docs/design.md §6). Coarser stride-8 and
stride-16 maps give context (furniture, "on the left") and are added back
at stride 4 (a feature pyramid), which is cheap.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
import torch.nn.functional as F
from torch import nn
from torch.nn.utils.rnn import pack_padded_sequence

# ImageNet statistics are a fine normaliser for rendered RGB too.
_MEAN = (0.485, 0.456, 0.406)
_STD = (0.229, 0.224, 0.225)


@dataclass
class HuConfig:
    """Architecture hyper-parameters: plain values, saved in every checkpoint."""

    vocab_size: int
    embed_dim: int = 32
    text_dim: int = 64
    widths: tuple = (16, 32, 64, 96)  # stride 2, 4, 8, 16
    visual_dim: int = 48
    fuse_dim: int = 64
    fusion: str = "concat_mul"
    text_bow: bool = False  # add a projection of the mean word embedding to the LSTM state

    def to_dict(self) -> dict:
        d = asdict(self)
        d["widths"] = list(self.widths)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> HuConfig:
        d = dict(d)
        d["widths"] = tuple(d.get("widths", cls.widths))
        return cls(**d)


def _conv(cin: int, cout: int, stride: int = 1, dilation: int = 1) -> nn.Sequential:
    return nn.Sequential(
        nn.Conv2d(cin, cout, 3, stride, padding=dilation, dilation=dilation, bias=False),
        nn.BatchNorm2d(cout),
        nn.ReLU(inplace=True),
    )


def coordinate_channels(h: int, w: int, device=None) -> torch.Tensor:
    """Hu et al.'s 8 spatial channels per feature cell: x/y min, centre, max in [−1, 1], and 1/w, 1/h."""
    xs = torch.arange(w, device=device, dtype=torch.float32)
    ys = torch.arange(h, device=device, dtype=torch.float32)
    xmin, xmax = xs / w * 2 - 1, (xs + 1) / w * 2 - 1
    ymin, ymax = ys / h * 2 - 1, (ys + 1) / h * 2 - 1
    X = torch.stack([xmin, (xmin + xmax) / 2, xmax]).view(3, 1, w).expand(3, h, w)
    Y = torch.stack([ymin, (ymin + ymax) / 2, ymax]).view(3, h, 1).expand(3, h, w)
    inv = torch.tensor([1.0 / w, 1.0 / h], device=device).view(2, 1, 1).expand(2, h, w)
    return torch.cat([X, Y, inv], 0)


class HuSegmenter(nn.Module):
    """Image + token ids → per-pixel raw scores (logits) at image size."""

    def __init__(self, cfg: HuConfig):
        super().__init__()
        if cfg.fusion not in ("concat", "concat_mul"):
            raise ValueError(f"fusion must be 'concat' or 'concat_mul', got {cfg.fusion!r}")
        self.cfg = cfg
        w2, w4, w8, w16 = cfg.widths
        self.register_buffer("mean", torch.tensor(_MEAN).view(1, 3, 1, 1), persistent=False)
        self.register_buffer("std", torch.tensor(_STD).view(1, 3, 1, 1), persistent=False)
        self.stem = _conv(3, w2, 2)
        self.s4 = nn.Sequential(_conv(w2, w4, 2), _conv(w4, w4))
        self.s8 = nn.Sequential(_conv(w4, w8, 2), _conv(w8, w8))
        self.s16 = nn.Sequential(_conv(w8, w16, 2), _conv(w16, w16, dilation=2))
        d = cfg.visual_dim
        self.lat4, self.lat8, self.lat16 = nn.Conv2d(w4, d, 1), nn.Conv2d(w8, d, 1), nn.Conv2d(w16, d, 1)
        self.embed = nn.Embedding(cfg.vocab_size, cfg.embed_dim, padding_idx=0)
        self.lstm = nn.LSTM(cfg.embed_dim, cfg.text_dim, batch_first=True)
        if cfg.text_bow:
            self.bow = nn.Linear(cfg.embed_dim, cfg.text_dim)
        # The first 1×1 convolution over [v̂; t̂; xy; v̂⊙Wt̂] is split into its per-pixel
        # part (fuse_pixel) and the text part, which is the same at every pixel:
        # W·[v̂; t̂; …] = W_pix·[v̂; xy; …] + W_t·t̂, a per-image bias. Identical to
        # tiling t̂ over the map (Hu et al.), without materialising the tiled map.
        pixel_in = d + 8
        if cfg.fusion == "concat_mul":
            self.text_to_visual = nn.Linear(cfg.text_dim, d)
            pixel_in += d
        self.fuse_pixel = nn.Conv2d(pixel_in, cfg.fuse_dim, 1)
        self.fuse_text = nn.Linear(cfg.text_dim, cfg.fuse_dim, bias=False)
        self.score = nn.Conv2d(cfg.fuse_dim, 1, 1)
        self.stride = 4

    def encode_text(self, tokens: torch.Tensor, lengths: torch.Tensor) -> torch.Tensor:
        """[B, L] token ids (0-padded) and [B] lengths → [B, text_dim] final LSTM state."""
        emb = self.embed(tokens)
        packed = pack_padded_sequence(emb, lengths.cpu(), batch_first=True, enforce_sorted=False)
        _, (h, _) = self.lstm(packed)
        if not self.cfg.text_bow:
            return h[-1]
        mean = emb.sum(1) / lengths.clamp(min=1).to(emb.dtype)[:, None]  # padding embeds to 0
        return h[-1] + self.bow(mean)

    def encode_image(self, rgb: torch.Tensor) -> torch.Tensor:
        """[B, 3, H, W] floats in [0, 1] → [B, visual_dim, ⌈H/4⌉, ⌈W/4⌉]."""
        x = (rgb - self.mean) / self.std
        f4 = self.s4(self.stem(x))
        f8 = self.s8(f4)
        f16 = self.s16(f8)
        p8 = self.lat8(f8) + F.interpolate(self.lat16(f16), size=f8.shape[-2:], mode="nearest")
        return self.lat4(f4) + F.interpolate(p8, size=f4.shape[-2:], mode="nearest")

    def forward(self, rgb: torch.Tensor, tokens: torch.Tensor, lengths: torch.Tensor) -> torch.Tensor:
        """Raw per-pixel scores [B, H, W] (logits; > 0 means "the expression's object")."""
        h, w = rgb.shape[-2:]
        v = F.normalize(self.encode_image(rgb), dim=1)
        t = F.normalize(self.encode_text(tokens, lengths), dim=1)
        b, _, fh, fw = v.shape
        parts = [v, coordinate_channels(fh, fw, v.device).expand(b, -1, -1, -1)]
        if self.cfg.fusion == "concat_mul":
            parts.append(v * self.text_to_visual(t)[:, :, None, None])
        hidden = self.fuse_pixel(torch.cat(parts, 1)) + self.fuse_text(t)[:, :, None, None]
        scores = self.score(F.relu(hidden))
        return F.interpolate(scores, size=(h, w), mode="bilinear", align_corners=False)[:, 0]


def images_to_tensor(rgb) -> torch.Tensor:
    """uint8 [B, H, W, 3] (numpy or tensor) → float [B, 3, H, W] in [0, 1]."""
    t = torch.as_tensor(rgb)
    return t.permute(0, 3, 1, 2).float().div_(255.0)


def pad_tokens(batch: list[list[int]]) -> tuple[torch.Tensor, torch.Tensor]:
    """Token-id lists → ([B, L] zero-padded ids, [B] lengths)."""
    lengths = torch.tensor([len(b) for b in batch], dtype=torch.long)
    out = torch.zeros(len(batch), int(lengths.max()), dtype=torch.long)
    for i, b in enumerate(batch):
        out[i, : len(b)] = torch.tensor(b, dtype=torch.long)
    return out, lengths
