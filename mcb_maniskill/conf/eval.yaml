# Strict evaluation of one checkpoint: `python scripts/eval.py checkpoint=PATH env_id=MCBNavUnseen-v0`.
defaults:
  - eval_schema
  - _self_

hydra:
  run:
    dir: eval_runs/${env_id}/${now:%Y-%m-%d_%H-%M-%S}
  job:
    chdir: false
