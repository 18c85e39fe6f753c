# @package _global_
# Pose-filter ablation: tau in {0.5, 1, 2, 3, 10} degrees, each over K in {2, 3, 5, 10, 50}.
#   python scripts/train.py -m +experiment=filter_ablation
defaults:
  - override /hydra/launcher: local

method: custom

hydra:
  sweep:
    dir: multirun/filter_ablation
  sweeper:
    params:
      pf_tau_deg: 0.5,1,2,3,10
      collision_budget: 2,3,5,10,50
      seed: range(10)
