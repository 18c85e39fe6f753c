# Slurm cluster launcher (pip install -e '.[sweep]'): add `hydra/launcher=slurm` to any
# sweep, e.g. `python scripts/train.py -m +experiment=main hydra/launcher=slurm`.
# Each run is its own Slurm job (a fresh process); adjust partition and resources here
# or on the command line (hydra.launcher.partition=gpu).
defaults:
  - submitit_slurm

timeout_min: 240
cpus_per_task: 2
mem_gb: 16
gpus_per_node: 0
tasks_per_node: 1
nodes: 1
partition: null
array_parallelism: 64
