"""``python -m lcom.train detector=<name>``: train a detector's model.

A thin Hydra app. The detector is found by name in the plugin registry; a
trainable detector's factory has a ``train_from_config(train_cfg, out_dir)``
static method that returns the path of the model it wrote. Its training
options are the plugin's ``train_config`` (a dataclass such as
``HuTrainConfig``, or a dict; chosen automatically from the ``detector``
choice) and are overridden as ``train.<key>=value`` (a wrong type or value:
one line, exit 2)::

    python -m lcom.train detector=hu train.negatives=false train.out=runs/hu_noneg
"""

from __future__ import annotations

import logging
import os

from omegaconf import DictConfig, OmegaConf

from lcom.plugin.host import get_plugin_host
from lcom.run.cli import hydra_main

log = logging.getLogger(__name__)



class NotTrainableError(ValueError):
    """The chosen detector has no training function."""


def trainer_for(name: str):
    """The ``train_from_config`` function of detector ``name``."""
    reg = get_plugin_host().detectors.get(name)
    fn = getattr(reg.factory, "train_from_config", None)  # Detector.train_from_config: an optional extension
    if fn is None:
        raise NotTrainableError(
            f"detector {name!r} ({reg.source}) has no training command; trainable detectors define "
            "a static method train_from_config(train_cfg, out_dir)"
        )
    return fn


def _absolute(path: str) -> str:
    try:
        from hydra.utils import to_absolute_path

        return to_absolute_path(path)
    except Exception:  # outside a Hydra run
        return os.path.abspath(path)


def run(cfg: DictConfig, out_dir: str | None = None) -> str:
    """Train the detector ``cfg.detector.name`` with options ``cfg.train``; return the model path."""
    name = cfg.detector.name
    fn = trainer_for(name)
    train_cfg = OmegaConf.to_container(cfg.train, resolve=True)
    if train_cfg.get("data"):
        train_cfg["data"] = _absolute(str(train_cfg["data"]))
    if train_cfg.get("export"):
        train_cfg["export"] = _absolute(str(train_cfg["export"]))
    if train_cfg.get("out"):
        out_dir = _absolute(str(train_cfg["out"]))
    if out_dir is None:
        from hydra.core.hydra_config import HydraConfig

        out_dir = HydraConfig.get().runtime.output_dir
    log.info("training detector %r into %s", name, out_dir)
    path = fn(train_cfg, out_dir)
    print(f"trained {name}: {path}")
    return path


def main(argv: list[str] | None = None) -> int:
    return hydra_main(run, "train", argv, prog="python -m lcom.train")


if __name__ == "__main__":
    import sys

    sys.exit(main())
