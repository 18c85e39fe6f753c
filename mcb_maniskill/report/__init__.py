"""Paper-style reports from training runs: tables, figures, intervals and the claims table.

Modules, in the order data flows through them:

- :mod:`.runs`: read a run directory (``config.yaml``, ``eval.csv``, ``replay_stats.json``);
- :mod:`.conditions`: group runs into conditions (K = 1 runs shared across contact models);
- :mod:`.summaries`: the paper's summaries over seeds (mean ± std);
- :mod:`.stats`: bootstrap intervals, early- and late-window SR and the probability of
  improvement;
- :mod:`.tables` and :mod:`.figures`: a condition's tables (Markdown + CSV) and PNG figures;
- :mod:`.paper`: the paper's numbers, and the filter ablation beside its tables;
- :mod:`.claims`: the paper's claims, their verdicts and the decision rule;
- :mod:`.writer`: the report of each condition, ``claims.md`` / ``.csv`` and ``index.md``;
- :mod:`.page`: tables over every condition, refreshed in place in a results page;
- :mod:`.relabel`: copies of run summaries with config fields changed, for comparisons across
  conditions or seed batches.
"""

from .claims import ClaimRow, evaluate_claims, verdict, write_claims
from .conditions import Condition, group_conditions, load_conditions, load_runs, single_condition
from .paper import PAPER
from .runs import BASELINE, ReportError, Run, env_ids, load_run, method_label, read_runs
from .stats import Interval, Samples, bootstrap_interval, comparisons, estimates, prob_greater
from .summaries import final_metrics, replay_summary, sr_range_over_k, steps_to_threshold
from .tables import sr_curves_table
from .writer import report_sweep, write_condition_report, write_report

__all__ = [
    "BASELINE",
    "PAPER",
    "ClaimRow",
    "Condition",
    "Interval",
    "ReportError",
    "Run",
    "Samples",
    "bootstrap_interval",
    "comparisons",
    "env_ids",
    "estimates",
    "evaluate_claims",
    "final_metrics",
    "group_conditions",
    "load_conditions",
    "load_run",
    "load_runs",
    "method_label",
    "prob_greater",
    "read_runs",
    "replay_summary",
    "report_sweep",
    "single_condition",
    "sr_curves_table",
    "sr_range_over_k",
    "steps_to_threshold",
    "verdict",
    "write_claims",
    "write_condition_report",
    "write_report",
]
