"""Built-in plugin ``detector=vild``: the ViLD-style region-scoring detector (:mod:`.detector`).

Importing this module is cheap: torch / open_clip / MiniLM load only when a detector is built.
See MODEL_CARD.md for the shipped weights.
"""

from __future__ import annotations

from lcom.api import hookimpl

from . import detector
from .settings import VildConfig
from .settings import VildTrainConfig as TRAIN_CONFIG  # python -m lcom.train detector=vild: train.*


@hookimpl
def lcom_register_detectors(register) -> None:
    register(
        "vild",
        detector.VildDetector,
        description="ViLD-style: OpenCV region proposals scored by region·text embedding "
        "(offline MiniLM + trained region encoder, or open_clip)",
        config=VildConfig,  # a structured config (types checked at compose time); its calibration from config.yaml
        train_config=TRAIN_CONFIG,
    )
