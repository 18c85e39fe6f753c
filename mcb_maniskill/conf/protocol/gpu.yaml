# @package _global_
# The paper's Isaac Lab protocol: 512 GPU envs x 16 steps per env per epoch, 3,000 epochs,
# evaluation every 150 epochs (1,228,800 env steps). updates_per_epoch is free to tune.
num_envs: 512
sim_backend: physx_cuda
device: cuda
total_steps: 24576000
eval_every: 1228800
steps_per_epoch: 16
updates_per_epoch: 64
learning_starts: 8192
buffer_size: 2000000
log_every: 81920
sac:
  batch_size: 1024
