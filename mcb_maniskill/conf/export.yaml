# Export a policy: `python scripts/export.py checkpoint=PATH format=onnx|pt2 out=FILE`.
# Writes FILE and FILE.json only: no Hydra run directory.
defaults:
  - export_schema
  - override hydra/job_logging: stdout
  - _self_

hydra:
  output_subdir: null
  run:
    dir: .
  job:
    chdir: false
  job_logging:
    loggers:  # the ONNX optimizer reports each of its passes at INFO
      onnxscript:
        level: WARNING
      onnx_ir:
        level: WARNING
