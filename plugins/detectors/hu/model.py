"""The Hu-style referring-expression segmenter (Hu et al. 2016), scaled for CPU.

    image (3×H×W) ─► encoder (stride 2 … 16) ─► top-down pyramid ─► pixel features e  (D × H/4 × W/4)
    expression    ─► frozen all-MiniLM-L6-v2 sentence embedding u (384, unit) ─► MLP ─► FiLM (γ₁, β₁, γ₂, β₂)

    h₁(p) = ReLU(γ₁ ⊙ W₁ ê(p) + β₁)          ê = [e ; xy]  (Hu's 8 coordinate channels)
    h₂(p) = ReLU(γ₂ ⊙ W₂ h₁(p) + β₂)
    s(p)  = w₃ · h₂(p) + b₃                  raw per-pixel score (a logit); bilinear ×4 to H×W

Hu et al. concatenate the visual map, the tiled LSTM state and the
coordinates and apply 1×1 convolutions: the tiled text is a per-image bias
(β here) and nothing else. FiLM (Perez et al. 2018) also scales every
channel by the text (γ), so "red AND mug" is a product the head can form,
at two depths. The text side is the frozen MiniLM sentence encoder that
``detector=vild`` uses: words the training captions never used ("crimson",
"teacup") still land near their synonyms, and no vocabulary is shipped.

Every 1×1 layer of the head is per pixel, and W₁ ê does not depend on the
text: a training image is encoded once and scored against many captions
(its target, every other visible object's expression, absent ones), which
is where most of the supervision comes from (``train.py``).

Auxiliary dense heads on e (training only, ``aux_*``): per-pixel category,
colour and size of the object a pixel belongs to. They teach the encoder
what the expressions talk about faster than the referring loss alone.

Stride: the pixel features are at stride 4. At 320×240 with a 90° field of
view, f = 160 px, so a 10 cm mug at 4 m spans 4 px: one feature cell at
stride 4, nothing at stride 8 (docs/design.md §6); the stride-8 and -16
maps give context (furniture, "on the shelf") through the pyramid.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import torch
import torch.nn.functional as F
from torch import nn

# ImageNet statistics are a fine normaliser for rendered RGB too.
_MEAN = (0.485, 0.456, 0.406)
_STD = (0.229, 0.224, 0.225)
TEXT_DIM = 384  # all-MiniLM-L6-v2


@dataclass
class HuConfig:
    """Architecture hyper-parameters: plain values, saved in every checkpoint."""

    widths: tuple = (24, 48, 96, 128)  # stride 2, 4, 8, 16
    dim: int = 64  # pixel feature channels at stride 4
    hidden: int = 64  # FiLM head width
    text_hidden: int = 256
    aux_classes: dict = field(default_factory=dict)  # {"category": n, "colour": n, "size": n} (training heads)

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


def _sep(c: int) -> nn.Sequential:
    """Depthwise-separable 3×3 (refines the merged pyramid level cheaply)."""
    return nn.Sequential(
        nn.Conv2d(c, c, 3, 1, 1, groups=c, bias=False),
        nn.Conv2d(c, c, 1, bias=False),
        nn.BatchNorm2d(c),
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
    """Image + sentence embedding → per-pixel raw scores (logits) at image size."""

    stride = 4

    def __init__(self, cfg: HuConfig):
        super().__init__()
        self.cfg = cfg
        w2, w4, w8, w16 = cfg.widths
        d, hd = cfg.dim, cfg.hidden
        self.register_buffer("mean", torch.tensor(_MEAN).view(1, 3, 1, 1), persistent=False)
        self.register_buffer("std", torch.tensor(_STD).view(1, 3, 1, 1), persistent=False)
        self.stem = _conv(3, w2, 2)
        self.s4 = nn.Sequential(_conv(w2, w4, 2), _conv(w4, w4))
        self.s8 = nn.Sequential(_conv(w4, w8, 2), _conv(w8, w8))
        self.s16 = nn.Sequential(_conv(w8, w16, 2), _conv(w16, w16, dilation=2))
        self.lat4, self.lat8, self.lat16 = nn.Conv2d(w4, d, 1), nn.Conv2d(w8, d, 1), nn.Conv2d(w16, d, 1)
        self.ref8, self.ref4 = _sep(d), _sep(d)
        self.w1 = nn.Conv2d(d + 8, hd, 1)
        self.w2 = nn.Conv2d(hd, hd, 1)
        self.w3 = nn.Conv2d(hd, 1, 1)
        self.film = nn.Sequential(nn.Linear(TEXT_DIM, cfg.text_hidden), nn.ReLU(inplace=True),
                                  nn.Linear(cfg.text_hidden, 4 * hd))
        # start as an unconditioned head: γ = 1 + Δγ, β = 0 + Δβ with small Δ
        nn.init.normal_(self.film[-1].weight, std=1e-3)
        nn.init.zeros_(self.film[-1].bias)
        self.aux = nn.ModuleDict({k: nn.Conv2d(d, int(n), 1) for k, n in cfg.aux_classes.items()})

    def features(self, rgb: torch.Tensor) -> torch.Tensor:
        """[B, 3, H, W] floats in [0, 1] → pixel features e [B, dim, ⌈H/4⌉, ⌈W/4⌉]."""
        x = (rgb - self.mean) / self.std
        f4 = self.s4(self.stem(x))
        f8 = self.s8(f4)
        f16 = self.s16(f8)
        p8 = self.ref8(self.lat8(f8) + F.interpolate(self.lat16(f16), size=f8.shape[-2:], mode="nearest"))
        return self.ref4(self.lat4(f4) + F.interpolate(p8, size=f4.shape[-2:], mode="nearest"))

    def pre_head(self, e: torch.Tensor) -> torch.Tensor:
        """W₁ ê: the head's text-independent first layer [B, hidden, h, w]."""
        b, _, fh, fw = e.shape
        xy = coordinate_channels(fh, fw, e.device).expand(b, -1, -1, -1)
        return self.w1(torch.cat([e, xy], 1))

    def head(self, a: torch.Tensor, text: torch.Tensor) -> torch.Tensor:
        """FiLM head: ``a`` = W₁ê of each pair [N, hidden, h, w], ``text`` [N, 384] → logits [N, h, w]."""
        g1, b1, g2, b2 = self.film(text).chunk(4, dim=1)
        h = F.relu((1 + g1)[:, :, None, None] * a + b1[:, :, None, None])
        h = F.relu((1 + g2)[:, :, None, None] * self.w2(h) + b2[:, :, None, None])
        return self.w3(h)[:, 0]

    def forward(self, rgb: torch.Tensor, text: torch.Tensor) -> torch.Tensor:
        """Raw per-pixel scores [B, H, W] (logits; > 0 means "the expression's object")."""
        h, w = rgb.shape[-2:]
        s = self.head(self.pre_head(self.features(rgb)), text)
        return upsample(s, (h, w))


def upsample(s: torch.Tensor, size) -> torch.Tensor:
    """Stride-4 logits [N, h, w] → [N, H, W] (bilinear)."""
    return F.interpolate(s[:, None], size=tuple(size), mode="bilinear", align_corners=False)[:, 0]


def images_to_tensor(rgb) -> torch.Tensor:
    """uint8 [B, H, W, 3] (numpy or tensor) → float [B, 3, H, W] in [0, 1]."""
    t = torch.as_tensor(rgb)
    return t.permute(0, 3, 1, 2).float().div_(255.0)
