# Local parallel sweeps: Hydra's joblib launcher with one job per core. Each job resets
# every global (seeds, threads) at its start, so reused worker processes give the same
# results as fresh ones (checked by
# tests/test_train.py::test_consecutive_sweep_runs_in_one_process_match_a_run_alone).
defaults:
  - joblib

n_jobs: -1
