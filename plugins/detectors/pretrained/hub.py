"""Loading a pretrained transformers model for a preset: ``detector.model`` (a folder or a hub id) and
``detector.device``.

A folder is read as it is (``save_pretrained``'s layout: config, weights, the processor's files). A hub id is
read from the Hugging Face cache, and downloaded into it the first time on a machine with a network
(huggingface_hub shows the progress bar). Offline with nothing cached, the run stops with one line that names
the setting to change and the command that pre-fetches the model where a network is
(:class:`lcom.api.ModelUnavailable`, which the command line prints as ``error: ...`` with exit code 2).

transformers and torch are imported here, when a detector is built, never when the plugin is listed.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from lcom.api import FrameError, ModelUnavailable, PluginError, hide_triton, resolve_device


def is_local(model: str) -> bool:
    """True for a path (it exists, or it is written as one: absolute, ./, ../, ~); False for a hub id."""
    p = Path(model).expanduser()
    return p.exists() or model.startswith(("/", "./", "../", "~", ".\\")) or os.path.isabs(model)


def offline() -> bool:
    """True when the Hugging Face libraries are told not to use the network (HF_HUB_OFFLINE, TRANSFORMERS_OFFLINE)."""
    return any(os.environ.get(k, "").lower() in ("1", "true", "yes", "on")
               for k in ("HF_HUB_OFFLINE", "TRANSFORMERS_OFFLINE"))


def load(model: str, model_class: str, processor_class: str, model_type: str, setting: str = "detector.model",
         hint: str = "", device: str = "cpu"):
    """(model in eval mode, processor) of ``transformers.<model_class>`` from a folder or a hub id.

    ``model_type`` is the config's ``model_type`` the preset expects; a folder holding another kind of model is
    refused with ``hint`` (the setting that picks the other kind). On CPU, triton stays unimported
    (:func:`lcom.api.hide_triton`: it crashes a process that has rendered with EGL).
    """
    with hide_triton(device):
        return _load(model, model_class, processor_class, model_type, setting, hint)


def _load(model, model_class, processor_class, model_type, setting, hint):
    try:
        import transformers
    except ImportError as e:
        raise PluginError(f"this detector needs transformers ({e}); install it with pip install 'lcom[pretrained]'") from e
    if is_local(model):
        folder = Path(model).expanduser()
        if not folder.is_dir():
            raise ModelUnavailable(f"{setting}={model} is not a folder; give a folder written by save_pretrained "
                                   f"(config.json, the weights and the processor's files) or a Hugging Face hub id")
        if not (folder / "config.json").is_file():
            raise ModelUnavailable(f"{setting}={model} has no config.json; it is not a save_pretrained folder")
        source = str(folder)
    else:
        source = model
    try:
        config = transformers.AutoConfig.from_pretrained(source)
    except OSError as e:
        raise _unavailable(model, setting, e) from e
    if getattr(config, "model_type", None) != model_type:
        raise ValueError(f"{setting}={model} holds a model of type {getattr(config, 'model_type', '?')}, not "
                         f"{model_type}{hint}")
    try:
        net = getattr(transformers, model_class).from_pretrained(source)
        processor = getattr(transformers, processor_class).from_pretrained(source)
    except OSError as e:
        raise _unavailable(model, setting, e) from e
    net.eval()
    return net, processor


def _unavailable(model: str, setting: str, error: BaseException) -> ModelUnavailable:
    if is_local(model):
        return ModelUnavailable(f"could not read the model in {setting}={model}: {error}")
    why = "this machine is offline (HF_HUB_OFFLINE)" if offline() else "it could not be downloaded"
    return ModelUnavailable(
        f"{setting}={model} is not in the Hugging Face cache and {why}; set {setting} to a local folder, or "
        f"pre-fetch it on a machine with a network (`hf download {model}`) and copy the cache "
        f"(~/.cache/huggingface, or HF_HOME) here")


def settings(config_class, options: dict):
    """(the checked options as ``config_class``, the torch device): a preset's keyword options (``name`` dropped,
    ``calibration`` the core's), torch's CPU threads set, ``device`` resolved."""
    options = {k: v for k, v in options.items() if k != "name"}
    options.setdefault("calibration", None)
    cfg = config_class(**options)
    if cfg.num_threads:
        import torch

        torch.set_num_threads(int(cfg.num_threads))
    return cfg, resolve_device(cfg.device)


def inputs(processor, rgb, expressions, device: str):
    """(pixel values, input ids, attention mask) on ``device`` for one image and its expressions, checked:
    the processor's own resizing and normalisation, and the tokenizer padded across the expressions."""
    rgb = np.asarray(rgb)
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
        raise FrameError(f"rgb must be uint8 HxWx3, got {rgb.dtype} {rgb.shape}")
    if not expressions or any(not isinstance(e, str) or not e.strip() for e in expressions):
        raise ValueError("the language expression is empty; say what to find, e.g. 'the red mug'")
    pixels = processor.image_processor(images=[rgb], return_tensors="pt")["pixel_values"]
    text = processor.tokenizer(list(expressions), padding=True, truncation=True, return_tensors="pt")
    return pixels.to(device), text["input_ids"].to(device), text["attention_mask"].to(device)
