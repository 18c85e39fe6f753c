# @package _global_
# The paper's Stage-scale protocol: one CPU env, 50,000 steps, evaluation every 2,500 steps.
num_envs: 1
sim_backend: physx_cpu
device: cpu
total_steps: 50000
eval_every: 2500
steps_per_epoch: 1
updates_per_epoch: 1
