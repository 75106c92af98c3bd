# python -m lcom.stats detector=<name> [data=DIR split=test ...]
# A mask detector's TPR / TNR / σ / confidence distributions on a dataset split,
# and the calibration (g_L) values they suggest.
defaults:
  - detector: hu
  - _self_

data: data/household     # dataset folder (lcom.detect.detection_data format)
split: test              # held-out scenes
limit: null              # evaluate only the first N samples
resolution: null         # grid cell size (m); null → the dataset manifest's, else 0.25
hit_radius: 1.5          # a detection within this many cells of the target is a true positive
null_policy: reported    # how suggested bins treat nulls: reported | low_bin (as noise.null_policy)
curve_bins: 5            # knots of the fitted calibration.curve (noise=calibrated)
evidence_knots: 96       # knots of the fitted confidence densities p(c | e) (noise=evidence)
paraphrases: null        # a paraphrase file, or a shipped one: shipped (lcom/data/paraphrases.yaml), other_words (lcom/data/other_words.yaml): also score the looks with its phrasings
progress: true
out: null                # null → the Hydra run directory

hydra:
  run:
    dir: outputs/stats/${detector.name}/${now:%Y-%m-%d_%H-%M-%S}
  job:
    chdir: false
