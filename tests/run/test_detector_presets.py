"""Detector presets (conf/detector/<name>.yaml): a shipped detector with other shipped weights and the
calibration fitted to those weights, chosen with one switch (``detector=vild_mixed``)."""

from pathlib import Path

import pytest
from omegaconf import OmegaConf

from lcom.model.noise import Calibration
from lcom.run.config import compose, config_dir, detector_calibration

PRESETS = sorted(p.stem for p in (Path(config_dir()) / "detector").glob("*.yaml"))
#: presets of models trained elsewhere: no weights ship, the weights come from a tag or a folder
PRETRAINED = {"vild_clip"}


def test_there_are_presets():
    assert {"hu_mixed", "vild_mixed"} <= set(PRESETS)


@pytest.mark.parametrize("name", sorted(set(PRESETS) - PRETRAINED))
def test_a_preset_is_its_base_detector_with_shipped_weights_and_their_own_calibration(name):
    cfg = compose([f"detector={name}"])
    base = name.split("_")[0]
    assert cfg.detector.name == base
    base_cfg = compose([f"detector={base}"])
    if base == "hu":
        from lcom_plugins.detectors.hu import checkpoint as ck

        path = ck.resolve(cfg.detector.checkpoint)
        assert path.parent == ck.SHIPPED_DIR and path != ck.resolve(None)
    else:
        from lcom_plugins.detectors.vild import backends

        path = backends.WEIGHTS_DIR / f"{cfg.detector.weights}.pt"
        assert path.is_file() and path != backends.DEFAULT_WEIGHTS
    assert path.stat().st_size < 5e6  # small, as shipped weights must be
    cal = OmegaConf.to_container(cfg.detector.calibration)
    # every section is the preset's own (none inherited from the base's weights)
    own = OmegaConf.to_container(OmegaConf.load(Path(config_dir()) / "detector" / f"{name}.yaml"))["calibration"]
    assert set(own) == set(cal) >= {"static", "threshold", "high", "low", "curve", "evidence"}
    assert cal != OmegaConf.to_container(base_cfg.detector.calibration)
    c = Calibration.from_config(cal, name)
    assert c.evidence is not None and 0 <= cal["static"]["tpr"] <= 1
    assert detector_calibration(name) == cal  # what detector.profile=<name> borrows


def test_a_preset_is_what_the_search_builds(tmp_path):
    pytest.importorskip("torch")
    from lcom.run.factory import build_search

    cfg = compose(["detector=vild_mixed", "env=grid", "tasks=1"])
    search = build_search(cfg)
    assert str(search.detector.backend.weights).endswith("region_encoder_mixed.pt")


@pytest.mark.parametrize("name", sorted(PRETRAINED))
def test_a_pretrained_preset_names_its_weights_and_inherits_no_fitted_calibration(name):
    cfg = compose([f"detector={name}"])
    assert cfg.detector.name == name.split("_")[0] and cfg.detector.backend == "open_clip"
    assert cfg.detector.pretrained and cfg.detector.device == "auto"
    cal = Calibration.from_config(OmegaConf.to_container(cfg.detector.calibration))
    # nothing fitted to another model's looks: no curve, no evidence, no correlated object's densities
    assert cal.curve is None and cal.evidence is None and cal.correlated_evidence is None
