"""Built-in plugin ``detector=hu``: the Hu-style referring-expression segmenter.

Importing this module is cheap: torch is imported when a detector is built.
See MODEL_CARD.md for the shipped weights.
"""

from pathlib import Path

from lcom.api import hookimpl

from .detector import HuDetector
from .settings import HuConfig
from .settings import HuTrainConfig as TRAIN_CONFIG  # python -m lcom.train detector=hu: train.*

HERE = Path(__file__).resolve().parent

__all__ = ["HuDetector"]


@hookimpl
def lcom_register_detectors(register):
    register(
        "hu",
        HuDetector,
        description="Hu-style referring-expression segmenter (CNN encoder-decoder, MiniLM-conditioned FiLM head)",
        config=HuConfig,  # a structured config (types checked at compose time); its calibration from config.yaml
        train_config=TRAIN_CONFIG,
    )
