# python -m lcom: a small default batch of searches on the embedded default:
# MuJoCo household rooms, the shipped ViLD-style detector with its confidence as evidence, PO-UCT over viewpoints
# (planner=viewpoint: docs/planners/viewpoint.md; planner=pouct, the paper's planner, stays selectable and is the paper presets').
# The default detector is the one that searches best by measurement (docs/results.md: vild finds
# 0.92 of the large suite's targets with noise=evidence, the shipped Hu-style segmenter 0.61).
# seed, tasks, repeats and every other top-level default live in lcom/run/config.py's LcomConfig.
defaults:
  - lcom_schema
  - env: household
  - detector: vild
  - planner: viewpoint
  - noise: auto
  - _self_

hydra:
  help:
    app_name: lcom
    template: |-
      lcom: visual object search with Language-Conditioned Observation Models.

      Usage: python -m lcom [-m] [group=option ...] [key=value ...]

      Examples:
        python -m lcom                                    the embedded default: household rooms, vild, noise=auto (evidence), planner=viewpoint
        python -m lcom detector=hu noise=static           any combination of the groups below
        python -m lcom env=grid detector=simulated planner=greedy seed=3    no renderer: seconds
        python -m lcom env=grid detector=simulated detector.profile=vild noise=evidence
        python -m lcom -m +experiment=evidence_grid hydra.sweep.dir=runs/eg   a multirun (note the + before experiment)
        python -m lcom.report runs/eg                     one table over the runs, paired differences against static
        python -m lcom plugins                            installed detectors, planners and environments
        python -m lcom.pictures runs/a                    an episode's belief step by step: PNG strip and GIF
        python -m lcom hydra.run.dir=runs/a               rerun in the same dir: finished episodes are skipped
                                                          (a different config there is refused; resume=false moves the
                                                          old files aside and starts afresh; resume=wait waits for
                                                          another run writing the same dir)
        python -m lcom.stats detector=vild split=val      detector statistics, g_L calibration and evidence densities

      == Configuration groups ==
      $APP_CONFIG_GROUPS

      == Config (override any key with key=value) ==
      $CONFIG
