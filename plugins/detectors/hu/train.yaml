# Training of detector=hu (plugins/detectors/hu/train.py).
data: data/household      # dataset folder (train-*/val-* shards), relative to where you run
out: null                 # null → the Hydra run directory; a folder here makes runs resumable
negatives: true           # false: the paper's ablation, trained without negative examples
seed: 0
epochs: 6
max_minutes: 0            # > 0: stop (and save) after this much training time
batch_size: 12            # images per step; each is scored against several captions (train.py)
lr: 0.002
weight_decay: 0.0001
pixel_loss: balanced      # balanced (target mean vs background mean) | weighted (pos_weight)
fg_weight: 1.0            # weight of the target pixels (balanced: vs the background mean; weighted: pos_weight)
image_loss_weight: 1.0    # weight of the top-k hard-negative / target terms
topk: 8                   # pixels in the top-k terms
margin_px: 4              # band around the target the hard-negative term ignores
other_objects: 3          # captions of other visible objects per image (their masks as targets)
cross_negatives: 2        # captions borrowed from other images whose category no visible object has
min_object_pixels: 4      # other objects smaller than this give no caption
swap_captions: 2          # attribute swaps per image: a visible category in another colour (hard negatives)
swap_from_step: 0         # ... from this global step on (a curriculum: categories first)
aux_weight: 1.0           # weight of the auxiliary dense heads (category / colour / size per pixel); 0: none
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
  widths: [16, 40, 80, 128]   # encoder channels at stride 2, 4, 8, 16
  dim: 64                     # pixel features at stride 4
  hidden: 64                  # FiLM head width
  text_hidden: 256
