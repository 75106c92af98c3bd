"""lcom.detect.device: a detector's device setting as a torch device."""

import pytest

from lcom.detect.device import resolve_device


def test_auto_follows_what_torch_sees(monkeypatch):
    import torch

    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    assert resolve_device("auto") == "cpu" and resolve_device("cpu") == "cpu"
    with pytest.raises(ValueError, match=r"detector.device=cuda:1 but torch sees no CUDA device.*auto or cpu"):
        resolve_device("cuda:1")
    monkeypatch.setattr(torch.cuda, "is_available", lambda: True)
    assert resolve_device("auto") == "cuda" and resolve_device("cuda:1") == "cuda:1"


@pytest.mark.parametrize("bad", ["", None, 3])
def test_a_device_that_is_not_a_name_is_refused(bad):
    with pytest.raises(ValueError, match="detector.device must be auto, cpu, cuda"):
        resolve_device(bad)
