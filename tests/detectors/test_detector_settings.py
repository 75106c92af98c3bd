"""The detectors' structured configs (SimulatedConfig, PerfectConfig, HuConfig, VildConfig): the composed
defaults are the documented ones written out below, the fitted calibration still comes from the YAML
beside each plugin (and only from there), a wrong type fails at compose time naming the key, and a bad value
fails when the dataclass is built, naming the key."""

from pathlib import Path

import pytest
from hydra.errors import HydraException
from omegaconf import OmegaConf
from omegaconf.errors import OmegaConfBaseException

import lcom_plugins.detectors as detectors_pkg
from lcom.plugin.host import load_config
from lcom.run.config import check_sections, compose
from lcom_plugins.detectors.hu.settings import HuConfig
from lcom_plugins.detectors.simulated import PerfectConfig, SimulatedConfig, SimulatedDetector
from lcom_plugins.detectors.vild.proposals import ProposalConfig
from lcom_plugins.detectors.vild.settings import ProposalOptions, VildConfig

DETECTORS = Path(detectors_pkg.__file__).resolve().parent
YAML = {"simulated": DETECTORS / "simulated.yaml", "perfect": DETECTORS / "perfect.yaml",
        "hu": DETECTORS / "hu" / "config.yaml", "vild": DETECTORS / "vild" / "config.yaml"}
SCHEMA = {"simulated": SimulatedConfig, "perfect": PerfectConfig, "hu": HuConfig, "vild": VildConfig}

# the documented options (everything but calibration), written out: the composed defaults must be these
PINNED_OPTIONS = {
    "simulated": {"name": "simulated", "p_high": 0.5, "profile": None, "high_range": [1.0, 2.0],
                  "low_range": [0.0, 1.0]},
    "perfect": {"name": "perfect"},
    "hu": {"name": "hu", "checkpoint": None, "threshold": None, "min_pixels": None, "min_confidence": None,
           "component": "total", "confidence": "head", "min_hit_probability": None, "num_threads": None,
           "device": "cpu"},
    "vild": {"name": "vild", "backend": "minilm", "threshold": None, "weights": None, "model": "ViT-B-32",
             "pretrained": None, "templates": None, "crop_scales": [1.0, 1.5], "device": "cpu", "num_threads": 1,
             "proposals": {"color_edges": [10.0, 22.0], "depth_edges": [0.03, 0.08], "min_area": 6, "max_area": 0.25,
                           "nms_iou": 0.8, "max_proposals": 64}},
}
PINNED_STATIC = {"simulated": {"sigma": 0.827, "tpr": 0.6, "tnr": 0.918}, "perfect": {"sigma": 0.05, "tpr": 1.0, "tnr": 1.0},
              "hu": {"sigma": 0.05, "tpr": 0.604, "tnr": 0.941}, "vild": {"sigma": 0.055, "tpr": 0.757, "tnr": 0.18}}


@pytest.mark.parametrize("name", sorted(SCHEMA))
def test_the_composed_defaults_are_the_pinned_values(name):
    cfg = compose([f"detector={name}"])
    assert OmegaConf.get_type(cfg.detector) is SCHEMA[name]
    section = OmegaConf.to_container(cfg.detector, resolve=True)
    calibration = section.pop("calibration")
    assert section == PINNED_OPTIONS[name]
    # the fitted data is defined once: in the YAML beside the plugin, which holds nothing else
    assert set(load_config(YAML[name])) == {"calibration"}
    assert calibration == load_config(YAML[name])["calibration"] and calibration["static"] == PINNED_STATIC[name]


def test_vild_proposal_defaults_are_proposal_configs():
    assert ProposalConfig.from_dict(OmegaConf.to_container(compose(["detector=vild"]).detector.proposals)) == \
        ProposalConfig()
    assert set(ProposalOptions.__dataclass_fields__) < set(ProposalConfig.__dataclass_fields__)


def test_each_instance_gets_its_own_copy_of_the_calibration():
    a, b = SimulatedConfig(), SimulatedConfig()
    a.calibration["static"]["sigma"] = 9.0
    assert b.calibration["static"]["sigma"] == 0.827 and SimulatedConfig().calibration["static"]["sigma"] == 0.827


@pytest.mark.parametrize("detector,override,key", [
    ("simulated", "detector.p_high=abc", "detector.p_high"),
    ("simulated", "detector.high_range=1", "detector.high_range"),
    ("simulated", "detector.nokey=1", "nokey"),
    ("perfect", "detector.p_high=0.5", "p_high"),
    ("hu", "detector.min_pixels=few", "detector.min_pixels"),
    ("hu", "detector.threshold=high", "detector.threshold"),
    ("vild", "detector.num_threads=all", "detector.num_threads"),
    ("vild", "detector.crop_scales=big", "detector.crop_scales"),
    ("vild", "detector.proposals.min_area=tiny", "detector.proposals.min_area"),
    ("vild", "detector.proposals.bogus=1", "bogus"),
])
def test_a_wrong_type_fails_at_compose_time_naming_the_key(detector, override, key):
    with pytest.raises((HydraException, OmegaConfBaseException)) as e:
        compose([f"detector={detector}", override])
    assert key in str(e.value) + str(e.value.__cause__)


@pytest.mark.parametrize("detector,override,message", [
    ("simulated", "detector.p_high=1.5", "detector.p_high must be a probability in [0, 1], got 1.5"),
    ("simulated", "detector.high_range=[2.0,1.0]", "detector.high_range must be [low, high] with low <= high"),
    ("simulated", "detector.low_range=[0.0]", "detector.low_range must be a list of 2 numbers"),
    ("hu", "detector.component=biggest", "detector.component must be 'total', 'peak' or 'all'"),
    ("hu", "detector.confidence=bogus", "detector.confidence must be 'head' or 'raw'"),
    ("hu", "detector.min_hit_probability=2", "detector.min_hit_probability must be a probability"),
    ("hu", "detector.min_pixels=-1", "detector.min_pixels must be an integer >= 0"),
    ("vild", "detector.backend=clip4", "unknown ViLD embedding backend detector.backend='clip4'"),
    ("vild", "detector.crop_scales=[]", "detector.crop_scales needs at least one crop scale"),
    ("vild", "detector.templates=[nobraces]", "detector.templates must be a list of prompt templates with {}"),
    ("vild", "detector.threshold=nan", "detector.threshold must be a number or null"),
    ("vild", "detector.proposals.min_area=0", "detector.proposals.min_area must be an integer >= 1"),
    ("vild", "detector.proposals.color_edges=[10.0]", "detector.proposals.color_edges and depth_edges need one"),
])
def test_a_bad_value_fails_when_the_config_is_checked_naming_the_key(detector, override, message):
    cfg = compose([f"detector={detector}", override])
    with pytest.raises(ValueError) as e:
        check_sections(cfg)
    assert message in str(e.value)
    kw = OmegaConf.to_container(cfg.detector, resolve=True)
    kw.pop("name")
    with pytest.raises(ValueError) as built:  # the same check however the dataclass is built
        SCHEMA[detector](**kw)
    assert message in str(built.value)


def test_the_simulated_sensor_built_in_python_has_the_pinned_defaults_and_checks():
    det = SimulatedDetector()
    assert (det.p_high, det.high_range, det.low_range, det.profile) == (0.5, (1.0, 2.0), (0.0, 1.0), None)
    with pytest.raises(ValueError, match="detector.p_high must be a probability"):
        SimulatedDetector(p_high=2)
    with pytest.raises(TypeError, match="bogus"):
        SimulatedDetector(bogus=1)


def test_vild_thresholds_that_mean_always_return_a_region():
    for value in (None, "-inf", "none", float("-inf")):
        assert VildConfig(threshold=value, calibration=None).threshold is None
    assert VildConfig(threshold=0.3, calibration=None).threshold == 0.3


# the documented training options of the structured configs (HuTrainConfig, VildTrainConfig), written
# out: python -m lcom.train must compose exactly these by default (hu's "init"
# defaults to None: train from scratch)
PINNED_TRAIN = {
    "hu": {"data": "data/household", "out": None, "negatives": True, "seed": 0, "epochs": 6, "max_minutes": 0,
           "batch_size": 12, "lr": 0.002, "weight_decay": 0.0001, "pixel_loss": "balanced", "fg_weight": 1.0,
           "image_loss_weight": 1.0, "topk": 8, "margin_px": 4, "other_objects": 3, "cross_negatives": 2,
           "min_object_pixels": 4, "swap_captions": 2, "swap_from_step": 0, "aux_weight": 1.0, "flip": True,
           "num_threads": 2, "device": "auto",  # the GPU when torch sees one
           "resume": True, "init": None, "checkpoint_every": 100, "limit_train": None, "limit_val": 256,
           "val_split": "val", "progress_interval": 5, "export": None,
           "phrasing": "canonical", "variants_per_caption": 6, "variant_share": 0.5,
           "model": {"widths": [16, 40, 80, 128], "dim": 64, "hidden": 64, "text_hidden": 256}},
    "vild": {"data": "data/household", "synthetic": 0, "out": None, "limit": None, "epochs": 8, "batch": 256,
             "lr": 0.003, "width": 32, "crop": 32, "max_bg": 6, "threads": 2, "seed": 0, "max_minutes": 0,
             "extra_text": [], "phrasing": "canonical", "variant_share": 0.5, "init": None, "resume": True,
             "cache": True, "checkpoint_minutes": 5.0},
}


@pytest.mark.parametrize("name", sorted(PINNED_TRAIN))
def test_the_composed_training_defaults_are_the_pinned_values(name):
    cfg = compose([f"detector={name}"], config_name="train")
    assert OmegaConf.to_container(cfg.train, resolve=True) == PINNED_TRAIN[name]


@pytest.mark.parametrize("detector, override, key", [
    ("hu", "train.epochs=many", "train.epochs"),
    ("hu", "train.model.dim=wide", "train.model.dim"),
    ("vild", "train.batch=big", "train.batch"),
])
def test_a_wrong_training_type_fails_at_compose_time_naming_the_key(detector, override, key):
    with pytest.raises((HydraException, OmegaConfBaseException), match=key.replace(".", r"\.")):
        compose([f"detector={detector}", override], config_name="train")


@pytest.mark.parametrize("detector, override, message", [
    ("hu", "train.epochs=0", "train.epochs must be an integer >= 1"),
    ("hu", "train.pixel_loss=l2", "unknown train.pixel_loss 'l2'"),
    ("hu", "train.model.widths=[8,16]", "train.model.widths must be 4"),
    ("hu", "train.lr=0", "train.lr must be a learning rate > 0"),
    ("vild", "train.crop=2", "train.crop must be an integer >= 4"),
    ("vild", "train.limit=0", "train.limit must be an integer >= 1"),
])
def test_a_bad_training_value_fails_when_the_config_is_checked_naming_the_key(detector, override, message):
    cfg = compose([f"detector={detector}", override], config_name="train")
    with pytest.raises(ValueError, match=message):
        check_sections(cfg)


@pytest.mark.parametrize("cls, kw, key", [
    ("vild", {"phrasing": "poetic"}, "train.phrasing"),
    ("vild", {"variant_share": 1.5}, "train.variant_share"),
    ("hu", {"phrasing": "poetic"}, "train.phrasing"),
    ("hu", {"variant_share": -0.1}, "train.variant_share"),
    ("hu", {"variants_per_caption": 0}, "train.variants_per_caption"),
])
def test_a_wrong_phrasing_option_names_the_key(cls, kw, key):
    from lcom_plugins.detectors.hu.settings import HuTrainConfig
    from lcom_plugins.detectors.vild.settings import VildTrainConfig

    with pytest.raises(ValueError, match=key.replace(".", r"\.")):
        {"vild": VildTrainConfig, "hu": HuTrainConfig}[cls](**kw)
