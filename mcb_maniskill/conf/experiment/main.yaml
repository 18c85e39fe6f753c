# @package _global_
# Main comparison (paper Table "Navigation performance"): SCR, MCB-K2, MCB-K2-PF3 x 10 seeds.
#   python scripts/train.py -m +experiment=main
# Runs in parallel on the local cores with Hydra's joblib launcher (pip install -e '.[sweep]').
defaults:
  - override /hydra/launcher: local

hydra:
  sweep:
    dir: multirun/main
  sweeper:
    params:
      method: scr,mcb_k2,mcb_k2_pf3
      seed: range(10)
