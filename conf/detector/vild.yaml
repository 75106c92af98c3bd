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
num_threads: 1            # torch threads (1: fastest on a shared 2-core box, measured; 0 → torch default)
proposals:                # plugins/detectors/vild/proposals.py ProposalConfig
  color_edges: [10.0, 22.0]
  depth_edges: [0.03, 0.08]
  min_area: 6
  max_area: 0.25
  nms_iou: 0.8
  max_proposals: 64
# g_L values (docs/design.md §5). The paper's ViLD bins are c ≥ 0.25 → (ε_TNR 0.1, σ 1.0) else
# (0.3, 2.0) with ε_TPR fixed; re-fitted on the household *val* split by
# `python -m lcom.stats detector=vild split=val` (plugins/detectors/vild/MODEL_CARD.md):
# on our cosine scale the split is at 0.318, and what the score predicts is TPR and σ
# (ε_TNR is ~0 in both bins: with threshold null a region is always returned).
# tnr is floored at 0.02 so that a NULL look never has zero likelihood.
calibration:
  static: {sigma: 0.077, tpr: 0.792, tnr: 0.02}
  threshold: 0.318
  high: {sigma: 0.05, tpr: 0.893, tnr: 0.02}
  low: {sigma: 0.194, tpr: 0.544, tnr: 0.023}
  curve:   # noise=calibrated (val split, 5 quantile bins)
    confidence: [0.1149, 0.2144, 0.2846, 0.3636, 0.4496]
    sigma: [0.3297, 0.1291, 0.0968, 0.05, 0.0659]
    tpr: [0.4744, 0.5064, 0.7613, 0.8151, 0.9372]
    tnr: [0.02, 0.02, 0.02, 0.02, 0.02]
