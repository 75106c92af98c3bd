"""Built-in plugin ``detector=hu``: the Hu-style referring-expression segmenter.

Importing this module is cheap: torch is imported when a detector is built.
See MODEL_CARD.md for the shipped weights.
"""

from lcom import hookimpl

from .detector import HuDetector

__all__ = ["HuDetector"]


@hookimpl
def lcom_register_detectors(register):
    register(
        "hu",
        HuDetector,
        description="Hu-style referring-expression segmenter (CNN + LSTM, trained with negatives)",
    )
