"""A model folder for a pretrained preset with random weights: tiny for tests, full size for the latency benchmark.

``python -m lcom_plugins.detectors.pretrained.random_model clipseg --out DIR [--size tiny|full] [--seed S]``
writes what ``save_pretrained`` writes for the preset's model class (config, weights, processor, tokenizer),
so ``detector.model=DIR`` goes through the same loading code as a real checkpoint, offline. Kinds:
``clipseg``, ``owlv2``, ``owlvit``. The tokenizer is byte-level BPE with no merges (each character one token,
the word's last one marked ``</w>``): a vocabulary the tests write without downloading CLIP's. Its full size
pads the vocabulary to CLIP's 49,408 entries, so the embedding tables have the real models' shapes; the
computation per frame is the real models' (``CIDAS/clipseg-rd64-refined``, ``google/owlv2-base-patch16``,
``google/owlvit-base-patch32``) up to the text's length in tokens.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from lcom.api import hide_triton

KINDS = ("clipseg", "owlv2", "owlvit")
SIZES = ("tiny", "full")
CLIP_VOCAB = 49408


def tokenizer(size: str, max_length: int):
    """A CLIP tokenizer over single-character tokens (module docstring)."""
    from transformers import CLIPTokenizer
    from transformers.convert_slow_tokenizer import bytes_to_unicode

    chars = list(bytes_to_unicode().values())
    vocab = {c: i for i, c in enumerate(chars)}
    vocab.update({c + "</w>": len(chars) + i for i, c in enumerate(chars)})
    if size == "full":
        vocab.update({f"<unused{i}>": i for i in range(len(vocab), CLIP_VOCAB - 2)})
    vocab["<|startoftext|>"] = len(vocab)
    vocab["<|endoftext|>"] = len(vocab)
    return CLIPTokenizer(vocab=vocab, merges=[], model_max_length=max_length)


def _text_config(tok, size: str, max_length: int) -> dict:
    ids = dict(vocab_size=len(tok), bos_token_id=tok.bos_token_id, eos_token_id=tok.eos_token_id,
               pad_token_id=tok.pad_token_id, max_position_embeddings=max_length)
    if size == "tiny":
        ids.update(hidden_size=32, intermediate_size=37, num_hidden_layers=2, num_attention_heads=2)
    return ids


def _vision_tiny(image: int) -> dict:
    return dict(hidden_size=32, intermediate_size=37, num_hidden_layers=2, num_attention_heads=2, image_size=image,
                patch_size=16)


def build(kind: str, size: str = "tiny", seed: int = 0):
    """(model, processor) of ``kind`` with random weights drawn from ``seed``."""
    with hide_triton():  # on CPU; lcom.api.hide_triton says why
        return _build(kind, size, seed)


def _build(kind: str, size: str, seed: int):
    import torch
    import transformers as tf

    if kind not in KINDS:
        raise ValueError(f"unknown kind {kind!r}; choose one of {', '.join(KINDS)}")
    if size not in SIZES:
        raise ValueError(f"unknown size {size!r}; choose tiny or full")
    torch.manual_seed(seed)
    max_length = 77 if kind == "clipseg" else 16
    tok = tokenizer(size, max_length)
    text = _text_config(tok, size, max_length)
    if kind == "clipseg":
        image = 64 if size == "tiny" else 352
        vision = _vision_tiny(image) if size == "tiny" else dict(patch_size=16, image_size=224)
        extra = (dict(projection_dim=32, reduce_dim=16, extract_layers=[1]) if size == "tiny"
                 else dict(reduce_dim=64, use_complex_transposed_convolution=True))
        model = tf.CLIPSegForImageSegmentation(tf.CLIPSegConfig(text_config=text, vision_config=vision, **extra))
        images = tf.ViTImageProcessor(size={"height": image, "width": image}, image_mean=[0.485, 0.456, 0.406],
                                      image_std=[0.229, 0.224, 0.225], resample=2)
        processor = tf.CLIPSegProcessor(image_processor=images, tokenizer=tok)
    else:
        image = 64 if size == "tiny" else (960 if kind == "owlv2" else 768)
        patch = 16 if kind == "owlv2" else 32
        vision = _vision_tiny(image) if size == "tiny" else dict(patch_size=patch, image_size=image)
        extra = dict(projection_dim=32) if size == "tiny" else {}
        if kind == "owlv2":
            model = tf.Owlv2ForObjectDetection(tf.Owlv2Config(text_config=text, vision_config=vision, **extra))
            images = tf.Owlv2ImageProcessor(size={"height": image, "width": image})
            processor = tf.Owlv2Processor(image_processor=images, tokenizer=tok)
        else:
            model = tf.OwlViTForObjectDetection(tf.OwlViTConfig(text_config=text, vision_config=vision, **extra))
            images = tf.OwlViTImageProcessor(size={"height": image, "width": image},
                                             crop_size={"height": image, "width": image})
            processor = tf.OwlViTProcessor(image_processor=images, tokenizer=tok)
    return model.eval(), processor


def write(kind: str, out, size: str = "tiny", seed: int = 0) -> Path:
    """Build ``kind`` (:func:`build`) and ``save_pretrained`` it with its processor into the folder ``out``."""
    model, processor = build(kind, size, seed)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    model.save_pretrained(out)
    processor.save_pretrained(out)
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(prog="python -m lcom_plugins.detectors.pretrained.random_model",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("kind", choices=KINDS)
    ap.add_argument("--out", required=True, help="the folder to write (detector.model=<it>)")
    ap.add_argument("--size", choices=SIZES, default="tiny")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    print(write(args.kind, args.out, args.size, args.seed))


if __name__ == "__main__":
    main()
