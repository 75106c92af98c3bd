"""docs/plugin_guide.md's code is a working plugin: written out as a package, it imports only lcom.api,
registers through the hook, passes the conformance checks on rendered rooms, and its trainable variant
registers its training options."""

from __future__ import annotations

import importlib
import re
import sys
from pathlib import Path

import numpy as np
import pytest

from lcom.api import check_detector
from lcom.plugin.host import PluginHost, build, get_plugin_host
from lcom.run.config import compose

GUIDE = Path(__file__).resolve().parents[2] / "docs" / "plugin_guide.md"


def blocks(lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", GUIDE.read_text(), flags=re.S)


def block_starting(lang: str, first_line: str) -> str:
    found = [b for b in blocks(lang) if b.startswith(first_line)]
    assert len(found) == 1, f"the guide has one {lang} block starting {first_line!r}"
    return found[0]


@pytest.fixture
def guide_package(tmp_path, monkeypatch):
    """The guide's my_package (lcom_plugin.py and colour.yaml), importable."""
    pkg = tmp_path / "my_package"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "lcom_plugin.py").write_text(block_starting("python", "# my_package/lcom_plugin.py"))
    (pkg / "colour.yaml").write_text(block_starting("yaml", "# my_package/colour.yaml"))
    monkeypatch.syspath_prepend(str(tmp_path))
    yield pkg
    for name in [m for m in sys.modules if m == "my_package" or m.startswith("my_package.")]:
        del sys.modules[name]


def test_the_guides_detector_registers_and_passes_the_conformance_checks(guide_package):
    module = importlib.import_module("my_package.lcom_plugin")
    host = PluginHost(autoload=False, extra=[("guide", module)])
    reg = host.detectors.get("colour")
    assert reg.source == "guide (registered in code)" and reg.config is module.ColourConfig
    assert module.ColourConfig().calibration["static"]["tpr"] == 0.7  # read from colour.yaml
    with pytest.raises(ValueError, match="detector.threshold"):
        build(reg, {"threshold": 2.0})
    det = build(reg, {"threshold": 0.65})
    env_reg = get_plugin_host().environments.get("household")
    env = build(env_reg, {k: v for k, v in compose(["env=household"]).env.items() if k != "name"})
    try:
        detections = check_detector(det, env=env, looks=12, seed=1)  # seed 1: "find the red plant"
    finally:
        env.close()
    assert any(d.cell is not None for d in detections)


def test_the_guides_segment_finds_the_colour_it_is_told(guide_package):
    module = importlib.import_module("my_package.lcom_plugin")
    rgb = np.full((40, 60, 3), 128, np.uint8)
    rgb[10:20, 30:45] = (200, 35, 35)
    mask, c = module.ColourDetector().segment(rgb, np.ones((40, 60), np.float32), "the red mug")
    # chromaticity (200, 35, 35) / 270 against (1, 0, 0): similarity 1 - (70 + 35 + 35) / 270 / 2 = 200 / 270
    assert mask.sum() == 150 and mask[10:20, 30:45].all() and c == pytest.approx(200 / 270, abs=1e-6)
    mask, c = module.ColourDetector().segment(rgb, np.ones((40, 60), np.float32), "the mug")
    assert not mask.any() and c == 0.0


def test_the_guides_trainable_detector_registers_its_training_options(guide_package):
    training = block_starting("python", "from dataclasses import dataclass\n\nfrom lcom.api import MaskDetector")
    source = (guide_package / "lcom_plugin.py").read_text() + "\n" + training
    (guide_package / "trainable.py").write_text(source)
    module = importlib.import_module("my_package.trainable")
    reg = PluginHost(autoload=False, extra=[("guide", module)]).detectors.get("colour")
    assert reg.factory is module.TrainableColour and reg.train_config is module.ColourTrainConfig
    assert callable(reg.factory.train_from_config)


def test_the_guides_box_detector_asks_its_model_once_and_projects_the_box(tmp_path, monkeypatch):
    from lcom.api import ModelUnavailable, box_mask

    (tmp_path / "guide_boxes.py").write_text(block_starting("python", "# my_package/boxes.py"))
    monkeypatch.syspath_prepend(str(tmp_path))
    module = importlib.import_module("guide_boxes")
    try:
        calls = []

        def net(rgb, expressions):
            calls.append(expressions)
            boxes = np.array([[4.0, 4.0, 16.0, 16.0], [0.0, 0.0, 20.0, 20.0]])
            return boxes, np.array([[0.9, 0.1], [0.2, 0.2]])[:, : len(expressions)]

        module.load_my_model = lambda model, device: net
        reg = PluginHost(autoload=False, extra=[("guide", module)]).detectors.get("my_boxes")
        det = build(reg, {"model": "here", "device": "cpu"})
        depth = np.full((20, 20), 3.0, np.float32)
        depth[6:16, 6:14] = 1.0
        rgb = np.zeros((20, 20, 3), np.uint8)
        (mug, c), (none, c2) = det.segment_many(rgb, depth, ["the mug", "the cat"])
        assert calls == [["the mug", "the cat"]] and c == 0.9 and c2 == 0.2
        assert np.array_equal(mug, box_mask((4.0, 4.0, 16.0, 16.0), depth)) and mug.sum() == 80
        assert not none.any()  # 0.2 < threshold 0.3
        module.load_my_model = lambda model, device: None
        with pytest.raises(ModelUnavailable, match="detector.model=gone is not here"):
            build(reg, {"model": "gone", "device": "cpu"})
    finally:
        del sys.modules["guide_boxes"]
