"""Built-in plugin: pretrained open-vocabulary models as detectors, for a user's GPU and network.

* ``detector=clipseg`` (:mod:`.clipseg`): CLIPSeg, a referring-expression segmenter, Hu-style;
* ``detector=owl`` (:mod:`.owl`): OWL-ViT / OWLv2 open-vocabulary boxes, cut to the depth of the object they frame.

``detector.model`` names a local folder or a Hugging Face hub id (:mod:`.hub`). Importing this module is
cheap: transformers and torch load only when a detector is built. See MODEL_CARD.md.
"""

from __future__ import annotations

from lcom.api import hookimpl

from .clipseg import ClipSegDetector
from .owl import OwlDetector
from .settings import ClipSegConfig, OwlConfig

__all__ = ["ClipSegDetector", "OwlDetector"]


@hookimpl
def lcom_register_detectors(register) -> None:
    register("clipseg", ClipSegDetector, config=ClipSegConfig,
             description="CLIPSeg referring-expression segmenter (pretrained; detector.model = folder or hub id)")
    register("owl", OwlDetector, config=OwlConfig,
             description="OWL-ViT / OWLv2 open-vocabulary boxes → the object's depth (pretrained; detector.model)")
