"""The paper's numbers, and our filter ablation beside its robustness and replay tables.

:data:`PAPER` holds what the claims (:mod:`.claims`) are checked against. The two tables put
our numbers next to the paper's for every condition that has runs for them:

- :func:`robustness_table`: the final SR at each K and its range over K, per filter setting
  (the paper's robustness table);
- :func:`pf3_replay_table`: the replay statistics of MCB-KK-PF3 per K (its replay table).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from .conditions import Condition
from .runs import REPLAY_KEYS
from .summaries import final_sr_by_setting, replay_summary, sr_range_over_k
from .tables import Cell, Column, Table, replay_table, tau_cell


@dataclass(frozen=True)
class ReplayRow:
    """One row of the paper's replay table (MCB-KK-PF3) over its whole training, named as our
    counters are (:data:`~.runs.REPLAY_KEYS`)."""

    collision_candidates: int
    candidate_ratio: float
    pf_filtered_ratio: float
    stored_collision_ratio: float


@dataclass(frozen=True)
class PaperNumbers:
    """The paper's numbers that our results are checked against (Stage, 10 seeds per method).

    Families: ``training`` is its Env_1 (our training family of the pair), ``unseen`` its Env_2.
    """

    min_step_reduction: dict[str, float]  # method -> smallest reduction vs SCR of the steps to
    # 50 / 70 / 80 % SR over both families ("at least 36.7 % earlier")
    final_sr: dict[tuple[str, str], float]  # (method, family) -> final SR (main table)
    sr_range: dict[tuple[float | None, str], float]  # (tau, family) -> final-SR range over
    # RANGE_BUDGETS (robustness table; tau None: without the filter)
    stored_ratio_bound: float  # "stored collision ratio below 1 % even when K = 50" (PF3)
    replay_pf3: dict[int, ReplayRow]  # K -> its replay table's row (tau = 3 deg)


RANGE_BUDGETS = (2, 3, 5, 10, 50)
"""The K over which the paper takes the final-SR range."""

PAPER = PaperNumbers(
    min_step_reduction={"MCB-K2": 0.367, "MCB-K2-PF3": 0.278},
    final_sr={
        ("SCR", "training"): 0.93,
        ("MCB-K2", "training"): 0.96,
        ("MCB-K2-PF3", "training"): 0.96,
        ("SCR", "unseen"): 0.74,
        ("MCB-K2", "unseen"): 0.80,
        ("MCB-K2-PF3", "unseen"): 0.81,
    },
    sr_range={
        (None, "training"): 0.072,
        (None, "unseen"): 0.094,
        (0.5, "training"): 0.018,
        (0.5, "unseen"): 0.020,
        (1.0, "training"): 0.030,
        (1.0, "unseen"): 0.030,
        (2.0, "training"): 0.016,
        (2.0, "unseen"): 0.018,
        (3.0, "training"): 0.030,
        (3.0, "unseen"): 0.046,
        (10.0, "training"): 0.024,
        (10.0, "unseen"): 0.036,
    },
    stored_ratio_bound=0.01,
    replay_pf3={
        2: ReplayRow(231, 0.0044, 0.3702, 0.0028),
        3: ReplayRow(346, 0.0066, 0.5148, 0.0032),
        5: ReplayRow(602, 0.0115, 0.6595, 0.0039),
        10: ReplayRow(1143, 0.0216, 0.7921, 0.0046),
        50: ReplayRow(5587, 0.0981, 0.9384, 0.0067),
    },
)

PAPER_TAU = 3.0
"""The filter setting of the paper's replay table."""


def _range(means: Sequence[float]) -> float:
    return 100.0 * (max(means) - min(means)) if len(means) >= 2 else math.nan


def robustness_table(conditions: Sequence[Condition]) -> Table:
    """Per condition, family and filter setting with at least two K >= 2: the mean final SR at
    each K (with its seeds), its range over those K (:func:`~.summaries.sr_range_over_k`),
    over the K that every setting shown for that family has, and the paper's range."""
    found = []
    for condition in conditions:
        by_setting = final_sr_by_setting(condition.runs)
        ranges = sr_range_over_k(condition.runs)
        for r in ranges:
            same_env = [set(o.budgets) for o in ranges if o.env_id == r.env_id]
            common = sorted(set.intersection(*same_env))
            by_k = {k: by_setting[r.tau, r.env_id][k] for k in r.budgets}
            found.append((condition, r, by_k, common))
    budgets = sorted({k for _, r, _, _ in found for k in r.budgets})
    cols = (
        Column("condition", "Condition"),
        Column("family", "Family"),
        Column("pf_tau_deg", "PF τ (deg)"),
        *(Column(f"final_sr_k{k}", f"K = {k}: final SR (seeds)") for k in budgets),
        Column("sr_range_pct", "SR range over these K (%)", 1),
        Column("common_budgets", "K every τ shown has"),
        Column("common_range_pct", "SR range over those K (%)", 1),
        Column("paper_range_pct", "Paper: SR range (%)", 1),
    )
    rows: list[tuple[Cell, ...]] = []
    for condition, r, by_k, common in found:
        family = condition.family(r.env_id)
        rows.append(
            (
                condition.name,
                f"{family} ({r.env_id})",
                tau_cell(r.tau),
                *(f"{by_k[k].mean:.3f} ({by_k[k].n})" if k in by_k else "—" for k in budgets),
                100.0 * r.sr_range,
                ", ".join(map(str, common)) or "—",
                _range([by_k[k].mean for k in common]),
                100.0 * PAPER.sr_range.get((r.tau, family), math.nan),
            )
        )
    notes = (
        "Mean over seeds of each run's last evaluation. The paper's range is over K = "
        f"{', '.join(map(str, RANGE_BUDGETS))} with 10 seeds per setting; — where it has no "
        "such setting. Ranges from one or two seeds per K are mostly seed noise; the claims "
        "table's range leaves such K out where it can (see its decision rule)."
    )
    return Table("robustness", "Final-SR range over K per filter setting", cols, rows, notes)


def pf3_replay_table(conditions: Sequence[Condition]) -> Table:
    """Per condition and K, the replay statistics of MCB-KK-PF3 beside the paper's row."""
    counters = [c for c in replay_table([]).columns if c.key.removesuffix("_pct") in REPLAY_KEYS]
    cols = (
        Column("condition", "Condition"),
        Column("collision_budget", "K"),
        Column("runs", "Runs"),
        *(c for o in counters for c in (o, Column(f"paper_{o.key}", "Paper", o.digits))),
    )
    rows: list[tuple[Cell, ...]] = []
    for condition in conditions:
        for r in replay_summary(condition.runs):
            if r.tau != PAPER_TAU:
                continue
            paper = PAPER.replay_pf3.get(r.budget)
            cells: list[Cell] = [condition.name, r.budget, r.runs]
            for key in REPLAY_KEYS:
                scale = 1.0 if key == "collision_candidates" else 100.0
                theirs = math.nan if paper is None else scale * getattr(paper, key)
                cells += [scale * r.means[key], theirs]
            rows.append(tuple(cells))
    notes = (
        f"Means over seeds with PF τ = {PAPER_TAU:g} deg, counted over each run's whole "
        "training. Candidate ratio: "
        "collision candidates per transition; PF-filtered ratio: the share of candidates the "
        "filter drops; stored collision ratio: stored collision transitions per stored "
        "transition."
    )
    title = "Replay statistics of MCB-KK-PF3 beside the paper's"
    return Table("replay_pf3", title, cols, rows, notes)
