"""Experiment configs: the paper's sweep composes every variant it names, and names every variant there is."""

from pathlib import Path

import pytest

from lcom.run.config import compose, config_dir

VARIANTS = Path(config_dir()) / "paper_variant"


def _sweep_variants(experiment):
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir

    from lcom.run.config import register_schema

    register_schema()
    with initialize_config_dir(config_dir=config_dir(), version_base="1.3"):
        cfg = hydra_compose("config", overrides=[f"+experiment={experiment}"], return_hydra_config=True)
    return [v.strip() for v in cfg.hydra.sweeper.params["+paper_variant"].split(",")], cfg


@pytest.mark.parametrize("experiment,suite,repeats", [("paper", "paper", 3), ("paper_large", "large", 1)])
def test_the_paper_sweep_names_every_variant_once(experiment, suite, repeats):
    names, cfg = _sweep_variants(experiment)
    assert sorted(names) == sorted(p.stem for p in VARIANTS.glob("*.yaml")) and len(set(names)) == len(names)
    assert (cfg.env.suite, cfg.repeats, cfg.tasks) == (suite, repeats, None)


@pytest.mark.parametrize("variant", sorted(p.stem for p in VARIANTS.glob("*.yaml")))
def test_each_variant_sets_the_detector_and_noise_its_name_says(variant):
    cfg = compose(["+experiment=paper", f"+paper_variant={variant}"])
    head, _, mode = variant.partition("_")
    planner = "pouct"  # the paper's planner, unless the name says otherwise
    if mode.endswith("_viewpoint"):  # the same row under the default planner
        mode, planner = mode[: -len("_viewpoint")], "viewpoint"
    assert cfg.planner.name == planner
    # a sweep's jobs list the swept +paper_variant first: the variant's planner must hold in that order too
    assert compose([f"+paper_variant={variant}", "+experiment=paper"]).planner.name == planner
    if mode.endswith("_assets"):  # the same row with held-out mesh objects in dressed rooms
        mode = mode[: -len("_assets")]
        assert (cfg.env.objects, cfg.env.split, cfg.env.world) == ("assets", "heldout_asset", "assets")
    else:
        assert cfg.env.objects == "primitives" and cfg.env.world == "procedural"
    if head == "simulated":  # the upper bound: the sensor that behaves as the named detector's evidence model
        assert (cfg.detector.name, cfg.detector.profile, cfg.noise.mode) == ("simulated", mode, "evidence")
    else:
        assert (cfg.detector.name, cfg.noise.mode) == (head, mode)


def test_the_paper_variants_are_the_papers_ablation_for_each_detector():
    names, _ = _sweep_variants("paper")
    # dynamic ε is ε_TPR for the Hu segmenter and ε_TNR for ViLD, as in the paper
    for det, eps in (("hu", "dynamic_tpr"), ("vild", "dynamic_tnr")):
        assert {f"{det}_{m}" for m in ("static", "dynamic_sigma", eps, "dynamic_both", "calibrated", "evidence")} \
            <= set(names)
    assert {"simulated_hu", "simulated_vild"} <= set(names)
