# @package _global_
# Budget ablation: K in {2, 3, 5, 10, 50} without the pose filter, plus SCR (K = 1).
#   python scripts/train.py -m +experiment=budget_ablation
defaults:
  - override /hydra/launcher: local

method: custom

hydra:
  sweep:
    dir: multirun/budget_ablation
  sweeper:
    params:
      collision_budget: 1,2,3,5,10,50
      seed: range(10)
