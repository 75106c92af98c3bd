# python -m lcom.train detector=<name> [train.<key>=...]
# Trains a detector's model; each trainable detector registers its training options (train_config).
defaults:
  - detector: hu
  - train: ${detector}
  - _self_

hydra:
  run:
    dir: outputs/train/${detector.name}/${now:%Y-%m-%d_%H-%M-%S}
  job:
    chdir: false
