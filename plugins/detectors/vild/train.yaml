# Training of detector=vild's offline region encoder (plugins/detectors/vild/train.py):
# python -m lcom.train detector=vild [train.epochs=...]
data: data/household      # dataset folder (train-* shards with segmentation + objects)
synthetic: 0              # > 0: train on N synthetic frames instead of data
out: null                 # null → <Hydra run dir>/region_encoder_minilm.pt; a .pt path here
limit: null               # at most this many training frames
epochs: 8
batch: 256
lr: 0.003
width: 32                 # CNN width (channels of the first block)
crop: 32                  # crop side in pixels
max_bg: 6                 # background proposals per frame
threads: 2
seed: 0
max_minutes: 0            # > 0: stop training after this many minutes
extra_text: []            # expressions whose embeddings are cached in the weights
