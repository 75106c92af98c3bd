"""Detector support: the mask-detector base, scoring and calibration, the detector dataset format,
phrasings and paraphrases, and the shared offline sentence encoder. Imports lcom.model and lcom.plugin."""
