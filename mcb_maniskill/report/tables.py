"""Tables of a condition's report: a :class:`Table` writes itself as Markdown and CSV.

A :class:`~.summaries.Stat` cell is ``mean ± std`` in Markdown and two CSV columns
(``KEY_mean``, ``KEY_std``); an :class:`~.stats.Interval` cell is ``estimate [low, high]`` and
three (``KEY``, ``KEY_ci_low``, ``KEY_ci_high``).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from ..transitions import EARLY_STEPS as EARLY
from .runs import BASELINE, METRICS, REPLAY_KEYS, THRESHOLDS, Run, by_method, env_ids
from .stats import (
    EARLY_AUC,
    EARLY_FRACTION,
    FINAL_SR,
    LATE_FRACTION,
    LATE_SR,
    MEASURES,
    N_RESAMPLES,
    STEPS_MEASURES,
    Comparison,
    Estimate,
    Interval,
    Measure,
    common_horizon,
    comparisons,
    estimates,
    paired_comparisons,
    threshold_horizon,
)
from .summaries import FinalMetrics, ReplaySummary, SrRange, Stat, ThresholdSteps

Cell = str | int | float | Stat | Interval
NO_INTERVAL = Interval(math.nan, math.nan, math.nan)


@dataclass(frozen=True)
class Column:
    """A table column: its CSV key, Markdown label and decimal digits."""

    key: str
    label: str
    digits: int = 2


@dataclass(frozen=True)
class Table:
    """A titled table; ``notes`` (Markdown) follow it wherever it is written."""

    name: str
    title: str
    columns: tuple[Column, ...]
    rows: list[tuple[Cell, ...]]
    notes: str = ""

    def to_markdown(self) -> str:
        if not self.rows:
            return "_No data._"
        lines = [
            "| " + " | ".join(c.label for c in self.columns) + " |",
            "|" + "---|" * len(self.columns),
        ]
        for row in self.rows:
            cells = (_md_cell(v, c.digits) for v, c in zip(row, self.columns, strict=True))
            lines.append("| " + " | ".join(cells) + " |")
        return "\n".join(lines) + (f"\n\n{self.notes}" if self.notes else "")

    def write(self, out_dir: Path) -> None:
        """Write ``NAME.md`` and ``NAME.csv`` into ``out_dir``."""
        (out_dir / f"{self.name}.md").write_text(f"# {self.title}\n\n{self.to_markdown()}\n")
        first = self.rows[0] if self.rows else ("",) * len(self.columns)
        header = [
            c.key + suffix
            for v, c in zip(first, self.columns, strict=True)
            for suffix, _ in _csv_parts(v)
        ]
        with (out_dir / f"{self.name}.csv").open("w", newline="") as f:
            writer = csv.writer(f)
            writer.writerow(header)
            for row in self.rows:
                writer.writerow([x for v in row for _, x in _csv_parts(v)])


def _csv_parts(value: Cell) -> list[tuple[str, str | int | float]]:
    """(header suffix, value) of each CSV column that a cell fills."""
    if isinstance(value, Stat):
        return [("_mean", value.mean), ("_std", value.std)]
    if isinstance(value, Interval):
        return [("", value.estimate), ("_ci_low", value.low), ("_ci_high", value.high)]
    return [("", value)]


def _number(x: float, digits: int) -> str:
    return "—" if math.isnan(x) else f"{x:.{digits}f}"


def _md_cell(value: Cell, digits: int) -> str:
    if isinstance(value, Stat):
        if value.n == 0:
            return "—"
        return f"{value.mean:.{digits}f} ± {value.std:.{digits}f}"
    if isinstance(value, Interval):
        if math.isnan(value.low) or math.isnan(value.high):
            return _number(value.estimate, digits)
        low, high = _number(value.low, digits), _number(value.high, digits)
        return f"{_number(value.estimate, digits)} [{low}, {high}]"
    if isinstance(value, float):
        return _number(value, digits)
    return str(value)


METHOD_ENV = (Column("method", "Method"), Column("env_id", "Env"))
"""The first columns of a table with one row per method and env."""


def _pct(x: float) -> float:
    return 100.0 * x


def tau_cell(tau: float | None) -> str:
    """A filter setting as a table cell: ``none`` or the angle in degrees."""
    return "none" if tau is None else f"{tau:g}"


def runs_table(runs: Sequence[Run]) -> Table:
    rows: list[tuple[Cell, ...]] = [
        (
            m,
            g[0].budget,
            tau_cell(g[0].tau),
            len(g),
            ", ".join(str(s) for s in sorted(r.seed for r in g)),
        )
        for m, g in by_method(runs).items()
    ]
    cols = (
        Column("method", "Method"),
        Column("collision_budget", "K"),
        Column("pf_tau_deg", "PF τ (deg)"),
        Column("runs", "Runs"),
        Column("seeds", "Seeds"),
    )
    return Table("runs", "Runs", cols, rows)


def final_metrics_table(rows: Sequence[FinalMetrics]) -> Table:
    cols = (
        *METHOD_ENV,
        Column("runs", "Runs"),
        Column("sr", "SR ↑", 3),
        Column("av", "AV ↑", 3),
        Column("ael", "AEL ↓", 2),
        Column("ans", "ANS ↑", 3),
    )
    cells: list[tuple[Cell, ...]] = [
        (r.method, r.env_id, r.metrics["sr"].n, *(r.metrics[m] for m in METRICS)) for r in rows
    ]
    return Table("final_metrics", "Final-checkpoint navigation performance", cols, cells)


def steps_to_threshold_table(rows: Sequence[ThresholdSteps], baseline: str = BASELINE) -> Table:
    cols = (
        *METHOD_ENV,
        Column("threshold_pct", "SR threshold (%)", 0),
        Column("steps", "Steps to reach", 0),
        Column("reached", "Runs reached"),
        Column("never", "Runs never reached"),
        Column("reduction_pct", f"Reduction vs {baseline} (%)", 1),
    )
    cells: list[tuple[Cell, ...]] = [
        (r.method, r.env_id, _pct(r.threshold), r.steps, r.steps.n, r.never, _pct(r.reduction))
        for r in rows
    ]
    return Table("steps_to_threshold", "Training steps to first reach an SR threshold", cols, cells)


def sr_range_table(rows: Sequence[SrRange]) -> Table:
    cols = (
        Column("pf_tau_deg", "PF τ (deg)"),
        Column("env_id", "Env"),
        Column("budgets", "K values"),
        Column("sr_range_pct", "SR range (%) ↓", 1),
    )
    cells: list[tuple[Cell, ...]] = [
        (tau_cell(r.tau), r.env_id, ", ".join(map(str, r.budgets)), _pct(r.sr_range)) for r in rows
    ]
    return Table("sr_range", "Range of final SR across collision budgets K", cols, cells)


def replay_table(rows: Sequence[ReplaySummary]) -> Table:
    cols = (
        Column("pf_tau_deg", "PF τ (deg)"),
        Column("collision_budget", "K"),
        Column("runs", "Runs"),
        Column("collision_candidates", "Collision candidates", 0),
        Column("candidate_ratio_pct", "Candidate ratio (%)"),
        Column("pf_filtered_ratio_pct", "PF-filtered ratio (%)"),
        Column("stored_collision_ratio_pct", "Stored collision ratio (%)"),
        Column("episodes", "Training episodes", 0),
        Column("early_collisions_per_episode", f"Collisions per episode, first {EARLY:,} steps"),
        Column("repeat_share_low_pct", "Local collisions followed at once by another, low (%)", 0),
        Column("repeat_share_high_pct", "… high (%)", 0),
    )
    cells: list[tuple[Cell, ...]] = []
    for r in rows:
        share = (math.nan, math.nan) if r.repeat_share is None else r.repeat_share
        cells.append(
            (
                tau_cell(r.tau),
                r.budget,
                r.runs,
                r.means["collision_candidates"],
                *(_pct(r.means[k]) for k in REPLAY_KEYS[1:]),
                r.means.get("episodes", math.nan),
                r.means.get("early_collisions_per_episode", math.nan),
                *map(_pct, share),
            )
        )
    notes = (
        "Collisions per episode count the collision steps and the episodes ended within the "
        f"first {EARLY:,} env steps; — where a run's replay_stats.json predates these "
        "counters. The share of local collisions (those after which the episode goes on) "
        "followed at once by another collision is counted by newer runs (low = high) and "
        "bounded from the dropped bridge transitions for older ones; it is undefined for K = 1 "
        "(`mcb_maniskill.report.summaries.repeat_share_bounds`)."
    )
    title = "Replay-level collision statistics (mean over seeds)"
    return Table("replay_stats", title, cols, cells, notes)


def sr_curves_table(runs: Sequence[Run], env_id: str) -> Table:
    """SR of every run at every evaluation step in ``env_id``: one row per run."""
    with_env = sorted((r for r in runs if env_id in r.curves), key=lambda r: (r.method, r.seed))
    steps = sorted({int(s) for r in with_env for s in r.curves[env_id].steps})
    cols = (
        Column("method", "Method"),
        Column("seed", "Seed"),
        *(Column(f"sr_{step}", f"{step:,}", 2) for step in steps),
    )
    cells: list[tuple[Cell, ...]] = []
    for run in with_env:
        curve = run.curves[env_id]
        by_step = dict(zip(curve.steps.astype(int).tolist(), curve.metrics["sr"], strict=True))
        cells.append(
            (run.method, run.seed, *(float(by_step.get(step, math.nan)) for step in steps))
        )
    name = f"sr_curves_{env_id}"
    return Table(name, f"SR per run against training steps in {env_id}", cols, cells)


def _stats_notes(baseline: str) -> str:
    return (
        "Brackets: 95 % percentile bootstrap interval over seeds (scipy.stats.bootstrap, "
        f"{N_RESAMPLES:,} resamples, seeds resampled within each method, fixed generator seed); "
        "none with fewer than two seeds. P(…): probability that a random seed of the method does "
        f"better than a random seed of {baseline} (ties count 1/2)."
    )


CENSORED_NOTE = (
    "Steps to a threshold count crossings up to its horizon H_t, the last evaluation step of "
    "the shortest run in the table that never reaches it (of the longest where all do; H_t = "
    "H where the runs are of one length), listed after H where it differs. A run that has not "
    "reached a threshold by H_t counts as its next evaluation step, H_t + eval_every "
    "(censored, counted in *Censored*), so a mean with censored runs is a lower bound."
)


def _horizons(runs: Sequence[Run], env_id: str, steps: bool) -> str:
    """``env_id``'s common horizon H and, if ``steps``, each threshold's that differs from H."""
    common = common_horizon(runs, env_id)
    reach = ((t, threshold_horizon(runs, env_id, t)) for t in THRESHOLDS if steps)
    longer = "; ".join(f"{100 * t:.0f} % SR {h:,}" for t, h in reach if h != common)
    return f"{env_id} {common:,}" + (f" (H_t: {longer})" if longer else "")


def _horizon_note(runs: Sequence[Run], steps: bool = True) -> str:
    """The common horizon H in every env and, if ``steps``, the thresholds' own."""
    horizons = ", ".join(_horizons(runs, env, steps) for env in env_ids(runs))
    later = ", except by the steps to a threshold" if steps else ""
    return (
        "Every run is read at the common horizon H, the last evaluation step of the shortest run "
        f"in that env, and later evaluations are ignored{later}. H: {horizons}."
    )


def _with_comparisons(
    runs: Sequence[Run], measures: Sequence[Measure], baseline: str
) -> list[tuple[Estimate, Comparison | None]]:
    found = {(c.measure, c.method, c.env_id): c for c in comparisons(runs, measures, baseline)}
    return [(e, found.get((e.measure, e.method, e.env_id))) for e in estimates(runs, measures)]


def _versus(c: Comparison | None) -> tuple[Interval, Interval]:
    """A comparison's effect in % (or percentage points) and its P(improvement)."""
    return (NO_INTERVAL, NO_INTERVAL) if c is None else (c.effect.scaled(100.0), c.improvement)


def steps_intervals_table(runs: Sequence[Run], baseline: str = BASELINE) -> Table:
    """Mean steps to each SR threshold with intervals, and the reduction vs ``baseline``."""
    cols = (
        *METHOD_ENV,
        Column("threshold_pct", "SR threshold (%)", 0),
        Column("runs", "Runs"),
        Column("censored", "Censored"),
        Column("steps", "Mean steps [95 % CI]", 0),
        Column("reduction_pct", f"Reduction vs {baseline} (%) [95 % CI]", 1),
        Column("p_earlier", f"P(earlier than {baseline}) [95 % CI]", 2),
    )
    cells: list[tuple[Cell, ...]] = [
        (e.method, e.env_id, _pct(e.measure.threshold), e.runs, e.censored, e.value, *_versus(c))
        for e, c in _with_comparisons(runs, STEPS_MEASURES, baseline)
    ]
    title = "Steps to an SR threshold: bootstrap intervals over seeds"
    notes = f"{_stats_notes(baseline)} {_horizon_note(runs)} {CENSORED_NOTE}"
    return Table("steps_intervals", title, cols, cells, notes)


def sr_intervals_table(runs: Sequence[Run], baseline: str = BASELINE) -> Table:
    """Final SR, early-window AUC and late-window SR with intervals, and the difference vs
    ``baseline``."""
    cols = (
        *METHOD_ENV,
        Column("measure", "Measure"),
        Column("runs", "Runs"),
        Column("value", "Mean [95 % CI]", 3),
        Column("difference_pp", f"Difference vs {baseline} (pp) [95 % CI]", 1),
        Column("p_higher", f"P(higher than {baseline}) [95 % CI]", 2),
    )
    cells: list[tuple[Cell, ...]] = [
        (e.method, e.env_id, e.measure.label, e.runs, e.value, *_versus(c))
        for e, c in _with_comparisons(runs, (FINAL_SR, EARLY_AUC, LATE_SR), baseline)
    ]
    measures_note = (
        "Final SR: the last evaluation at or before H. Early-window AUC: mean SR over the "
        f"evaluations in (0, {EARLY_FRACTION:g} H]. Late-window SR: mean SR over the "
        f"evaluations in [{1 - LATE_FRACTION:g} H, H]."
    )
    title = "Final SR, early-window AUC and late-window SR: bootstrap intervals over seeds"
    notes = f"{_stats_notes(baseline)} {_horizon_note(runs, steps=False)} {measures_note}"
    return Table("sr_intervals", title, cols, cells, notes)


def paired_table(runs: Sequence[Run], baseline: str = BASELINE) -> Table:
    """Each method against ``baseline`` over the seed numbers both ran: stratified and paired
    intervals."""
    cols = (
        *METHOD_ENV,
        Column("measure", "Measure"),
        Column("unit", "Effect in"),
        Column("pairs", "Pairs"),
        Column("correlation", "r", 2),
        Column("unpaired", "Effect, seeds resampled per method [95 % CI]", 1),
        Column("paired", "Effect, seed pairs resampled [95 % CI]", 1),
    )
    cells: list[tuple[Cell, ...]] = [
        (
            c.method,
            c.env_id,
            c.measure.label,
            "pp" if c.measure.higher_is_better else "% fewer steps",
            c.pairs,
            c.correlation,
            c.unpaired.scaled(100.0),
            c.paired.scaled(100.0),
        )
        for c in paired_comparisons(runs, MEASURES, baseline)
    ]
    notes = (
        "A seed number fixes a run's initial network weights and its reset sequence, so runs "
        "of two methods with the same seed are not independent. Each row takes only the seeds "
        f"that the method and {baseline} both ran (*Pairs*); r is the Pearson correlation of their "
        "values over those seeds (— where one side is constant). The two intervals are over "
        "the same seeds: seeds resampled within each method, as in the tables above, or seed "
        "pairs resampled together (scipy.stats.bootstrap, paired=True). A positive r makes "
        f"the paired interval the narrower. {_horizon_note(runs)} {CENSORED_NOTE}"
    )
    title = f"Paired by seed: each method against {baseline} over the seeds both ran"
    return Table("paired", title, cols, cells, notes)
