# Training entry config: the typed schema (mcb_maniskill.config.TrainConfig) plus a protocol.
# Override any key on the command line: `python scripts/train.py method=mcb_k2 seed=3`.
defaults:
  - train_schema
  - protocol: cpu
  - _self_

hydra:
  run:
    dir: runs/${env_id}/${contact_model}/${robot}/${method}/seed${seed}
  sweep:
    dir: multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.override_dirname}
  job:
    chdir: false
    config:
      # sweep run dirs such as `method-mcb_k2__seed-0`: no `=` or `,`, so the path can be
      # passed back unquoted (`eval.py checkpoint=DIR/checkpoint.pt`, `hydra.run.dir=DIR`)
      override_dirname:
        kv_sep: "-"
        item_sep: "__"
