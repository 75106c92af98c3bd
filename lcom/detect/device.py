"""A detector's torch device from its ``device`` setting: ``auto``, ``cpu``, ``cuda`` or any torch device string."""

from __future__ import annotations


def resolve_device(device: str, setting: str = "detector.device") -> str:
    """``auto`` → ``cuda`` when torch sees a GPU, else ``cpu``; ``cuda…`` without a GPU is refused, naming the fix.

    torch is imported here, when a detector is built.
    """
    if not isinstance(device, str) or not device.strip():
        raise ValueError(f"{setting} must be auto, cpu, cuda or a torch device such as cuda:1, got {device!r}")
    import torch

    if device == "auto":
        return "cuda" if torch.cuda.is_available() else "cpu"
    if device.startswith("cuda") and not torch.cuda.is_available():
        raise ValueError(f"{setting}={device} but torch sees no CUDA device here; use {setting}=auto or cpu")
    return device
