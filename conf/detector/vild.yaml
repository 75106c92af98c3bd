# detector=vild: ViLD-style CLIP scoring (plugins/detectors/vild): OpenCV region proposals,
# score = region embedding · text embedding, the best region returned.
name: vild
backend: minilm           # minilm (offline default: frozen MiniLM text + trained region encoder) | open_clip
threshold: null           # null → always return the best region (the paper's ViLD); a score → NULL below it
weights: null             # minilm: null → shipped weights/region_encoder_minilm.pt, or a path
model: ViT-B-32           # open_clip: model name, or a model-config .json
pretrained: null          # open_clip: local checkpoint path, a pretrained tag (needs network), null = random
templates: null           # open_clip: prompt templates with {} (null → ViLD-style ensemble)
crop_scales: [1.0, 1.5]   # open_clip: crops per region, embeddings averaged
device: cpu
num_threads: 0            # torch threads (0 → torch's default)
proposals:                # plugins/detectors/vild/proposals.py ProposalConfig
  color_edges: [10.0, 22.0]
  depth_edges: [0.03, 0.08]
  min_area: 6
  max_area: 0.25
  nms_iou: 0.8
  max_proposals: 64
# g_L values (DESIGN.md §5): paper ViLD bins, c ≥ t → (ε_TNR 0.1, σ 1.0) else (0.3, 2.0),
# with the threshold re-fitted to this detector's cosine scores by
# `python -m lcom.stats detector=vild` (see plugins/detectors/vild/MODEL_CARD.md).
calibration:
  static: {sigma: 1.0, tpr: 0.9, tnr: 0.12}
  threshold: 0.25
  high: {sigma: 1.0, tnr: 0.1}
  low: {sigma: 2.0, tnr: 0.3}
