# Strict evaluation of one checkpoint: `python scripts/eval.py checkpoint=PATH env_id=MCBNavUnseen-v0`
# (env_id null: the checkpoint's training env id, run dir eval_runs/training_env/<time>).
defaults:
  - eval_schema
  - _self_

hydra:
  run:
    dir: eval_runs/${mcb.or_else:${env_id},training_env}/${now:%Y-%m-%d_%H-%M-%S}
  job:
    chdir: false
