# detector=vild_clip: the ViLD-style detector with real CLIP through open_clip (the `clip` extra): ViT-B-32 with
# OpenAI's weights, downloaded once into the Hugging Face cache on a machine with a network. A local
# checkpoint loads through the same code: detector.pretrained=/path/to/open_clip_pytorch_model.bin; any other
# open_clip model and tag: detector.model=ViT-L-14 detector.pretrained=laion2b_s32b_b82k.
# Its g_L values are a placeholder prior, not fitted to CLIP's looks (nothing here could download the weights;
# plugins/detectors/pretrained/MODEL_CARD.md): fit your own with
#   python -m lcom.stats detector=vild_clip data=<looks> split=val
# and put its calibration section in a preset of your own. Without evidence densities noise=auto runs the
# paper's two-bin dynamic g_L.
defaults:
  - vild
  - _self_
backend: open_clip
model: ViT-B-32
pretrained: openai
device: auto
calibration:
  static: {sigma: 0.11, tpr: 0.7, tnr: 0.2}
  threshold: 0.25
  high: {sigma: 0.06, tpr: 0.8, tnr: 0.2}
  low: {sigma: 0.25, tpr: 0.5, tnr: 0.2}
  curve: null
  evidence: null
  correlated: null
