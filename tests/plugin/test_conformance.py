"""Every registered plugin passes the conformance checker plugin authors run."""

import pytest

from lcom.plugin.host import build, get_plugin_host
from lcom.plugin.testing import (
    ConformanceError,
    check_detector,
    check_environment,
    check_planner,
    small_problem,
)

HOST = get_plugin_host()


def default_kwargs(reg, group):
    from omegaconf import OmegaConf

    from lcom.run.config import compose

    cfg = compose([f"{group}={reg.name}"])
    d = OmegaConf.to_container(cfg[group], resolve=True)
    d.pop("name")
    return d


@pytest.mark.parametrize("name", HOST.planners.names())
def test_planner(name):
    kw = default_kwargs(HOST.planners.get(name), "planner")
    if name == "pouct":
        kw["num_sims"] = 300  # keep the check fast; the contract does not depend on budget
    check_planner(build(HOST.planners.get(name), kw), small_problem())


@pytest.mark.parametrize("name", HOST.environments.names())
def test_environment(name):
    env = build(HOST.environments.get(name), default_kwargs(HOST.environments.get(name), "env"))
    try:
        check_environment(env, n=2)
    finally:
        env.close()


@pytest.fixture(scope="module")
def image_env():
    reg = HOST.environments.get("household")
    env = build(reg, default_kwargs(reg, "env"))
    yield env
    env.close()


#: Detectors whose default model comes from the Hugging Face hub: checked with a tiny random model of the same
#: class written offline (their random scores may find nothing, so a detection is not required of them).
HUB_MODELS = {"clipseg": "clipseg", "owl": "owlv2"}


@pytest.mark.parametrize("name", HOST.detectors.names())
def test_detector(name, image_env, tmp_path):
    reg = HOST.detectors.get(name)
    kw = default_kwargs(reg, "detector")
    cal = kw.pop("calibration")
    if name in HUB_MODELS:
        pytest.importorskip("transformers")
        from lcom_plugins.detectors.pretrained import random_model

        kw["model"] = str(random_model.write(HUB_MODELS[name], tmp_path / name))
    det = build(reg, kw)
    if hasattr(det, "set_calibration"):
        from lcom.model.noise import Calibration

        det.set_calibration(Calibration.from_config(cal))
    # two dozen looks: the weak shipped Hu-style segmenter (TPR 0.13) detects nothing in the first 12 of seed 0
    check_detector(det, env=image_env if det.needs_images else None, looks=24,
                   require_detection=name not in HUB_MODELS)


def test_checker_catches_a_detector_outside_v():
    from lcom.plugin.interfaces import Detection, Detector

    class Wild(Detector):
        needs_images = False

        def detect(self, frame, language, problem):
            return Detection((0, 0), 0.5)  # a wall corner: never in V

    with pytest.raises(ConformanceError, match="not in V"):
        check_detector(Wild())


def test_checker_catches_a_planner_that_never_finds():
    from lcom.model.actions import LOOK
    from lcom.plugin.interfaces import Planner

    class Lazy(Planner):
        def plan(self, belief, pose):
            return LOOK

    with pytest.raises(ConformanceError, match="did not Find"):
        check_planner(Lazy())


def test_checker_catches_a_detector_that_never_detects():
    from lcom.plugin.interfaces import Detection, Detector

    class Blind(Detector):
        needs_images = False

        def detect(self, frame, language, problem):
            return Detection(None, 0.0)

    with pytest.raises(ConformanceError, match="every look returned NULL, [1-9][0-9]* of them from poses whose view"):
        check_detector(Blind())
    assert all(d.cell is None for d in check_detector(Blind(), require_detection=False))
