"""What a detector plugin builds on: the mask-detector base class (h_L = projection ∘ segmentation), the
detector dataset format, and the shared offline sentence encoder. Imports lcom.model and lcom.run."""
