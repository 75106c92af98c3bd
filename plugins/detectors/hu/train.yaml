# Training of detector=hu (plugins/detectors/hu/train.py).
data: data/household      # dataset folder (train-*/val-* shards), relative to where you run
out: null                 # null → the Hydra run directory; a folder here makes runs resumable
negatives: true           # false: the paper's ablation, trained without negative examples
seed: 0
epochs: 6
max_minutes: 0            # > 0: stop (and save) after this much training time
batch_size: 16
lr: 0.002
weight_decay: 0.0001
pixel_loss: balanced      # balanced (target mean vs background mean) | weighted (pos_weight)
fg_weight: 1.0            # weight of the target pixels (balanced: vs the background mean; weighted: pos_weight)
image_loss_weight: 1.0    # weight of the top-k hard-negative / target terms
topk: 8                   # pixels in the top-k terms
margin_px: 4              # band around the target the hard-negative term ignores
flip: true                # mirror images (and swap left/right in the expression)
num_threads: 2
resume: true              # continue from <out>/last.pt when it exists
checkpoint_every: 100
limit_train: null
limit_val: 256
val_split: val
progress_interval: 5
export: null              # also copy the final model.pt to this path
model:
  embed_dim: 32
  text_dim: 64
  widths: [16, 32, 64, 96]
  visual_dim: 48
  fuse_dim: 64
  fusion: concat_mul
