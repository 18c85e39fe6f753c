# @package _global_
# The main comparison under the paper's Isaac Lab protocol (512 GPU envs x 16 steps per env
# per epoch, 3,000 epochs, evaluation every 150 epochs), one run at a time per GPU.
#   python scripts/train.py -m +experiment=gpu_main
defaults:
  - override /protocol: gpu

hydra:
  sweep:
    dir: multirun/gpu_main
  sweeper:
    params:
      method: scr,mcb_k2,mcb_k2_pf3
      seed: range(10)
