# python -m lcom.train detector=<name> [train.<key>=...]
# Trains a detector's model; each detector ships its own the plugin's train.yaml.
defaults:
  - detector: hu
  - train: ${detector}
  - _self_

hydra:
  run:
    dir: outputs/train/${detector.name}/${now:%Y-%m-%d_%H-%M-%S}
  job:
    chdir: false
