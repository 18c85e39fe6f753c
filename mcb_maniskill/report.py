"""Paper-style tables and figures from a sweep of training runs.

A run is any directory below the sweep that holds an ``eval.csv``
(``step,env_id,sr,av,ael,ans``, one row per evaluation checkpoint and env), a resolved
``config.yaml`` (or Hydra's ``.hydra/config.yaml``) with ``method``, ``seed``,
``collision_budget`` and ``pf_tau_deg``, and optionally ``replay_stats.json`` (the
counters of :class:`mcb_maniskill.transitions.ReplayStats`, ratios as fractions).

Conventions: SR is a fraction in [0, 1]; a threshold is reached at the first checkpoint
with ``sr >= threshold``; means and standard deviations are over runs (population std,
``ddof=0``); the SR range over K uses the MCB budgets K >= 2 only, as in the paper
(K = 1 is the SCR baseline). Figures are drawn on bare ``matplotlib.figure.Figure``
objects (Agg canvas), so importing this module leaves pyplot's backend alone.
"""

from __future__ import annotations

import csv
import json
import logging
import math
from collections.abc import Callable, Hashable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml
from matplotlib.figure import Figure
from matplotlib.ticker import NullLocator
from omegaconf import DictConfig, OmegaConf

from .config import LENGTH_AND_LOGGING_FIELDS, TrainConfig, flat_fields

logger = logging.getLogger(__name__)

METRICS = ("sr", "av", "ael", "ans")
EVAL_COLUMNS = ("step", "env_id", *METRICS)
ENV_ORDER = ("MCBNav-v0", "MCBNavUnseen-v0")
THRESHOLDS = (0.5, 0.7, 0.8)
BASELINE = "SCR"
REPLAY_KEYS = (
    "collision_candidates",
    "candidate_ratio",
    "pf_filtered_ratio",
    "stored_collision_ratio",
)
_SR_EPS = 1e-9  # SR values are ratios of small integers; absorb float round-off
METHOD_FIELDS = frozenset({"method", "collision_budget", "pf_tau_deg", "seed"})
"""Config fields that tell the runs of one report apart; the others (but for run length and
logging) are the common training setting that the report's methods are compared under."""


class ReportError(Exception):
    """A sweep or run directory that cannot be reported on."""


@dataclass(frozen=True)
class Stat:
    """Mean and population std of ``n`` values (NaN when ``n == 0``)."""

    mean: float
    std: float
    n: int

    @classmethod
    def of(cls, values: Iterable[float]) -> Stat:
        a = np.asarray(list(values), dtype=float)
        if a.size == 0:
            return cls(math.nan, math.nan, 0)
        return cls(float(a.mean()), float(a.std()), int(a.size))


@dataclass(frozen=True)
class Curve:
    """Evaluation metrics of one run in one env, sorted by training step."""

    steps: np.ndarray
    metrics: dict[str, np.ndarray]

    def final(self, metric: str) -> float:
        return float(self.metrics[metric][-1])

    def first_step_reaching(self, threshold: float) -> int | None:
        """First training step with SR >= ``threshold``, or None if never reached."""
        hits = np.flatnonzero(self.metrics["sr"] >= threshold - _SR_EPS)
        return int(self.steps[hits[0]]) if hits.size else None


@dataclass(frozen=True)
class Run:
    """One training run: its settings, evaluation curves per env and replay counters."""

    path: Path
    method: str
    seed: int
    budget: int
    tau: float | None
    curves: dict[str, Curve]
    replay: dict[str, float] | None
    setting: tuple[tuple[str, str], ...]  # the config fields outside METHOD_FIELDS (JSON)


@dataclass(frozen=True)
class FinalMetrics:
    method: str
    env_id: str
    metrics: dict[str, Stat]


@dataclass(frozen=True)
class ThresholdSteps:
    """Steps to first reach ``threshold`` over the runs that reach it."""

    method: str
    env_id: str
    threshold: float
    steps: Stat
    never: int
    reduction: float  # (SCR - method) / SCR on the mean steps; NaN without an SCR value


@dataclass(frozen=True)
class SrRange:
    tau: float | None
    env_id: str
    budgets: tuple[int, ...]
    sr_range: float  # max - min of the mean final SR over ``budgets``


@dataclass(frozen=True)
class ReplaySummary:
    tau: float | None
    budget: int
    runs: int
    means: dict[str, float]


def method_label(method: str, budget: int, tau: float | None) -> str:
    """Paper name of a method: the preset's name, else one derived from K and tau.

    ``scr`` -> ``SCR``, ``mcb_k2_pf3`` -> ``MCB-K2-PF3``; a ``custom`` run with K = 5 and
    tau = 2 -> ``MCB-K5-PF2``, K = 1 without filter -> ``SCR``.
    """
    derived = ("SCR" if budget == 1 else f"MCB-K{budget}") + ("" if tau is None else f"-PF{tau:g}")
    if method == "custom":
        return derived
    label = method.upper().replace("_", "-")
    if label != derived:
        logger.warning("preset %s ran with K=%d, tau=%s (%s)", method, budget, tau, derived)
    return label


def _read_config(run_dir: Path) -> DictConfig:
    for path in (run_dir / "config.yaml", run_dir / ".hydra" / "config.yaml"):
        if path.is_file():
            return OmegaConf.load(path)
    raise ReportError("no config.yaml or .hydra/config.yaml")


def _read_curves(path: Path) -> dict[str, Curve]:
    by_env: dict[str, dict[int, list[float]]] = {}
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        missing = set(EVAL_COLUMNS) - set(reader.fieldnames or ())
        if missing:
            raise ReportError(f"eval.csv lacks columns {sorted(missing)}")
        for row in reader:  # a re-evaluated step (resumed run) keeps its last row
            step = int(float(row["step"]))
            by_env.setdefault(row["env_id"], {})[step] = [float(row[m]) for m in METRICS]
    if not by_env:
        raise ReportError("eval.csv has no rows")
    curves = {}
    for env_id, rows in by_env.items():
        steps = sorted(rows)
        values = np.array([rows[s] for s in steps], dtype=float)
        curves[env_id] = Curve(np.array(steps), dict(zip(METRICS, values.T, strict=True)))
    return curves


def load_run(run_dir: Path) -> Run:
    """Read one run directory; raises :class:`ReportError` when it is incomplete (missing
    files or keys) or unfinished (no evaluation at its last checkpoint step yet, e.g. a sweep still
    running), so that partial curves never enter the tables."""
    cfg = _read_config(run_dir)
    for key in ("method", "seed", "collision_budget"):
        if cfg.get(key) is None:
            raise ReportError(f"config has no {key!r}")
    tau = cfg.get("pf_tau_deg")
    tau = None if tau is None else float(tau)
    budget = int(cfg.collision_budget)
    replay_path = run_dir / "replay_stats.json"
    replay = None
    if replay_path.is_file():
        stats = json.loads(replay_path.read_text())
        missing = set(REPLAY_KEYS) - set(stats)
        if missing:
            raise ReportError(f"replay_stats.json lacks {sorted(missing)}")
        replay = {k: float(stats[k]) for k in REPLAY_KEYS}
    else:
        logger.warning("%s: no replay_stats.json", run_dir)
    curves = _read_curves(run_dir / "eval.csv")
    last = min(int(c.steps[-1]) for c in curves.values())
    if cfg.get("total_steps") is not None:
        every = int(cfg.get("eval_every") or 1)
        final = int(cfg.total_steps) // every * every  # the trainer's last evaluation step
        if last < final:
            raise ReportError(f"unfinished: last evaluation at step {last} of {final}")
    ignored = METHOD_FIELDS | LENGTH_AND_LOGGING_FIELDS
    with_defaults = OmegaConf.merge(OmegaConf.structured(TrainConfig), cfg)  # older files
    setting = tuple(
        (key, json.dumps(value))
        for key, value in sorted(flat_fields(with_defaults).items())
        if key not in ignored
    )
    return Run(
        path=run_dir,
        method=method_label(str(cfg.method), budget, tau),
        seed=int(cfg.seed),
        budget=budget,
        tau=tau,
        curves=curves,
        replay=replay,
        setting=setting,
    )


def load_runs(sweep_dir: Path) -> list[Run]:
    """All runs at any depth below ``sweep_dir``; unreadable runs are skipped with a warning.

    Raises :class:`ReportError` unless the runs are comparable: the same training setting
    (config fields outside :data:`METHOD_FIELDS`, run length and logging) and each method and
    seed once, so that no mean mixes training envs or counts a run twice."""
    if not sweep_dir.is_dir():
        what = "is not a directory" if sweep_dir.exists() else "does not exist"
        raise ReportError(f"sweep directory {sweep_dir} {what}")
    run_dirs = sorted(p.parent for p in sweep_dir.rglob("eval.csv"))
    if not run_dirs:
        raise ReportError(f"no run found under {sweep_dir} (no eval.csv)")
    runs = []
    for run_dir in run_dirs:
        try:
            runs.append(load_run(run_dir))
        except (ReportError, OSError, KeyError, ValueError, TypeError, yaml.YAMLError) as err:
            logger.warning("skipping %s: %s", run_dir, err)
    if not runs:
        raise ReportError(f"no readable run under {sweep_dir}")
    _check_comparable(runs)
    logger.info("loaded %d runs from %s", len(runs), sweep_dir)
    return runs


def _check_comparable(runs: Sequence[Run]) -> None:
    settings = [dict(s) for s in _group(runs, lambda r: r.setting)]
    if len(settings) > 1:
        differ = sorted(
            {k for s in settings for k in s if any(t.get(k) != s.get(k) for t in settings)}
        )
        values = "; ".join(
            f"{k}: {', '.join(sorted({s.get(k, 'unset') for s in settings}))}" for k in differ
        )
        raise ReportError(
            f"the runs were trained with different settings ({values}); report the runs of "
            "each setting from a directory of their own"
        )
    for (method, seed), group in _group(runs, lambda r: (r.method, r.seed)).items():
        if len(group) > 1:
            paths = ", ".join(str(r.path) for r in group)
            raise ReportError(f"{method} seed {seed} is more than one run ({paths})")


def _tau_key(tau: float | None) -> float:
    return -math.inf if tau is None else tau


def _group(runs: Iterable[Run], key: Callable[[Run], Hashable]) -> dict[Hashable, list[Run]]:
    groups: dict[Hashable, list[Run]] = {}
    for run in runs:
        groups.setdefault(key(run), []).append(run)
    return groups


def _by_method(runs: Sequence[Run]) -> dict[str, list[Run]]:
    """Runs grouped by method label, ordered by (K, tau) as in the paper's tables."""
    groups = _group(runs, lambda r: r.method)
    order = sorted(groups, key=lambda m: (groups[m][0].budget, _tau_key(groups[m][0].tau), m))
    return {m: groups[m] for m in order}


def env_ids(runs: Sequence[Run]) -> list[str]:
    """Env ids found in the runs, training env first."""
    found = {env for run in runs for env in run.curves}
    rank = {env: i for i, env in enumerate(ENV_ORDER)}
    return sorted(found, key=lambda e: (rank.get(e, len(rank)), e))


def final_metrics(runs: Sequence[Run]) -> list[FinalMetrics]:
    """Final-checkpoint SR / AV / AEL / ANS per method and env (the paper's main table)."""
    rows = []
    for method, group in _by_method(runs).items():
        for env_id in env_ids(runs):
            curves = [r.curves[env_id] for r in group if env_id in r.curves]
            if not curves:
                continue
            final_steps = sorted({int(c.steps[-1]) for c in curves})
            if len(final_steps) > 1:
                logger.warning("%s / %s: final checkpoints differ: %s", method, env_id, final_steps)
            stats = {m: Stat.of(c.final(m) for c in curves) for m in METRICS}
            rows.append(FinalMetrics(method, env_id, stats))
    return rows


def steps_to_threshold(
    runs: Sequence[Run], thresholds: Sequence[float] = THRESHOLDS
) -> list[ThresholdSteps]:
    """Training steps to first reach each SR threshold per method and env, vs SCR."""
    found: dict[tuple[str, str, float], tuple[Stat, int]] = {}
    for method, group in _by_method(runs).items():
        for env_id in env_ids(runs):
            curves = [r.curves[env_id] for r in group if env_id in r.curves]
            if not curves:
                continue
            for threshold in thresholds:
                steps = [c.first_step_reaching(threshold) for c in curves]
                reached = [s for s in steps if s is not None]
                found[method, env_id, threshold] = (Stat.of(reached), len(steps) - len(reached))
    rows = []
    for (method, env_id, threshold), (stat, never) in found.items():
        base = found.get((BASELINE, env_id, threshold))
        scr = base[0].mean if base else math.nan
        reduction = (scr - stat.mean) / scr if scr > 0 else math.nan
        rows.append(ThresholdSteps(method, env_id, threshold, stat, never, reduction))
    return rows


def final_sr_by_setting(runs: Sequence[Run]) -> dict[tuple[float | None, str], dict[int, Stat]]:
    """Final SR per (filter setting, env) and budget K, settings and K ascending."""
    out: dict[tuple[float | None, str], dict[int, Stat]] = {}
    groups = _group(runs, lambda r: (r.tau, r.budget))
    for tau, budget in sorted(groups, key=lambda k: (_tau_key(k[0]), k[1])):
        for env_id in env_ids(runs):
            srs = [r.curves[env_id].final("sr") for r in groups[tau, budget] if env_id in r.curves]
            if srs:
                out.setdefault((tau, env_id), {})[budget] = Stat.of(srs)
    return out


def sr_range_over_k(runs: Sequence[Run], min_budget: int = 2) -> list[SrRange]:
    """Max minus min of the mean final SR over K >= ``min_budget``, per filter setting and env.

    Settings with fewer than two such budgets have no range and are left out.
    """
    rows = []
    for (tau, env_id), by_budget in final_sr_by_setting(runs).items():
        budgets = tuple(k for k in by_budget if k >= min_budget)
        if len(budgets) < 2:
            continue
        means = [by_budget[k].mean for k in budgets]
        rows.append(SrRange(tau, env_id, budgets, max(means) - min(means)))
    return rows


def replay_summary(runs: Sequence[Run]) -> list[ReplaySummary]:
    """Mean replay statistics over seeds per filter setting and budget K."""
    groups = _group((r for r in runs if r.replay is not None), lambda r: (r.tau, r.budget))
    rows = []
    for tau, budget in sorted(groups, key=lambda k: (_tau_key(k[0]), k[1])):
        group = groups[tau, budget]
        means = {key: float(np.mean([r.replay[key] for r in group])) for key in REPLAY_KEYS}
        rows.append(ReplaySummary(tau, budget, len(group), means))
    return rows


# --- tables ---------------------------------------------------------------------------

Cell = str | int | float | Stat


@dataclass(frozen=True)
class Column:
    """A table column: CSV header (a :class:`Stat` gives ``key_mean``, ``key_std``)."""

    key: str
    label: str
    digits: int = 2


@dataclass(frozen=True)
class Table:
    name: str
    title: str
    columns: tuple[Column, ...]
    rows: list[tuple[Cell, ...]]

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
        return "\n".join(lines)

    def write(self, out_dir: Path) -> None:
        """Write ``NAME.md`` and ``NAME.csv`` into ``out_dir``."""
        (out_dir / f"{self.name}.md").write_text(f"# {self.title}\n\n{self.to_markdown()}\n")
        stat_cols = {i for row in self.rows for i, v in enumerate(row) if isinstance(v, Stat)}
        header = []
        for i, c in enumerate(self.columns):
            header += [f"{c.key}_mean", f"{c.key}_std"] if i in stat_cols else [c.key]
        with (out_dir / f"{self.name}.csv").open("w", newline="") as f:
            writer = csv.writer(f)
            writer.writerow(header)
            for row in self.rows:
                writer.writerow([x for v in row for x in _csv_cells(v)])


def _csv_cells(value: Cell) -> list[str | int | float]:
    if isinstance(value, Stat):
        return [value.mean, value.std]
    return [value]


def _md_cell(value: Cell, digits: int) -> str:
    if isinstance(value, Stat):
        if value.n == 0:
            return "—"
        return f"{value.mean:.{digits}f} ± {value.std:.{digits}f}"
    if isinstance(value, float):
        return "—" if math.isnan(value) else f"{value:.{digits}f}"
    return str(value)


def _pct(x: float) -> float:
    return 100.0 * x


def _tau_cell(tau: float | None) -> str:
    return "none" if tau is None else f"{tau:g}"


def runs_table(runs: Sequence[Run]) -> Table:
    rows: list[tuple[Cell, ...]] = [
        (
            m,
            g[0].budget,
            _tau_cell(g[0].tau),
            len(g),
            ", ".join(str(s) for s in sorted(r.seed for r in g)),
        )
        for m, g in _by_method(runs).items()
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
        Column("method", "Method"),
        Column("env_id", "Env"),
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


def steps_to_threshold_table(rows: Sequence[ThresholdSteps]) -> Table:
    cols = (
        Column("method", "Method"),
        Column("env_id", "Env"),
        Column("threshold_pct", "SR threshold (%)", 0),
        Column("steps", "Steps to reach", 0),
        Column("reached", "Runs reached"),
        Column("never", "Runs never reached"),
        Column("reduction_pct", "Reduction vs SCR (%)", 1),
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
        (_tau_cell(r.tau), r.env_id, ", ".join(map(str, r.budgets)), _pct(r.sr_range)) for r in rows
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
    )
    cells: list[tuple[Cell, ...]] = [
        (
            _tau_cell(r.tau),
            r.budget,
            r.runs,
            r.means["collision_candidates"],
            *(_pct(r.means[k]) for k in REPLAY_KEYS[1:]),
        )
        for r in rows
    ]
    return Table("replay_stats", "Replay-level collision statistics (mean over seeds)", cols, cells)


# --- figures --------------------------------------------------------------------------

CURVE_METRICS = (("sr", "SR"), ("av", "AV (m/s)"), ("ael", "AEL (steps)"))


def _mean_curve(curves: Sequence[Curve], metric: str) -> tuple[np.ndarray, ...]:
    """Mean and std over runs at each step any run evaluated (runs may miss steps)."""
    steps = np.unique(np.concatenate([c.steps for c in curves]))
    grid = np.full((len(curves), steps.size), np.nan)
    for i, c in enumerate(curves):
        grid[i, np.searchsorted(steps, c.steps)] = c.metrics[metric]
    return steps, np.nanmean(grid, axis=0), np.nanstd(grid, axis=0)


def plot_learning_curves(runs: Sequence[Run], env_id: str, path: Path) -> bool:
    """SR / AV / AEL against training step, one line (mean +- std band) per method."""
    groups = {
        m: [r.curves[env_id] for r in g if env_id in r.curves] for m, g in _by_method(runs).items()
    }
    groups = {m: c for m, c in groups.items() if c}
    if not groups:
        logger.info("no curves for %s: skipping %s", env_id, path.name)
        return False
    fig = Figure(figsize=(5 * len(CURVE_METRICS), 4), layout="constrained")
    axes = fig.subplots(1, len(CURVE_METRICS))
    for ax, (metric, label) in zip(axes, CURVE_METRICS, strict=True):
        for method, curves in groups.items():
            steps, mean, std = _mean_curve(curves, metric)
            (line,) = ax.plot(steps, mean, label=method)
            ax.fill_between(steps, mean - std, mean + std, color=line.get_color(), alpha=0.2)
        ax.set(xlabel="training step", ylabel=label, title=f"{env_id}: {label}")
        ax.grid(alpha=0.3)
    fig.legend(*axes[0].get_legend_handles_labels(), loc="outside right upper")
    fig.savefig(path, dpi=120)
    return True


def plot_steps_to_threshold(rows: Sequence[ThresholdSteps], path: Path) -> bool:
    """Grouped bars (mean, std error bars) per threshold and method, one panel per env."""
    if not any(r.steps.n for r in rows):
        logger.info("no run reached any SR threshold: skipping %s", path.name)
        return False
    envs = list(dict.fromkeys(r.env_id for r in rows))
    methods = list(dict.fromkeys(r.method for r in rows))
    thresholds = sorted({r.threshold for r in rows})
    by_key = {(r.method, r.env_id, r.threshold): r.steps for r in rows}
    width = 0.8 / len(methods)
    fig = Figure(figsize=(6 * len(envs), 4), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, len(envs)))
    x = np.arange(len(thresholds))
    for ax, env_id in zip(axes, envs, strict=True):
        for i, method in enumerate(methods):
            stats = [by_key.get((method, env_id, t), Stat.of([])) for t in thresholds]
            ax.bar(
                x + (i - (len(methods) - 1) / 2) * width,
                [s.mean for s in stats],
                width,
                yerr=[s.std for s in stats],
                capsize=3,
                label=method,
            )
        ax.set_xticks(x, [f"{t:.0%}" for t in thresholds])
        ax.set(xlabel="SR threshold", ylabel="training steps", title=env_id)
        ax.grid(axis="y", alpha=0.3)
    fig.legend(*axes[0].get_legend_handles_labels(), loc="outside right upper")
    fig.savefig(path, dpi=120)
    return True


def _pf_name(tau: float | None) -> str:
    return "w/o PF" if tau is None else f"PF τ={tau:g}°"


def plot_k_ablation(runs: Sequence[Run], path: Path) -> bool:
    """Final SR against K, one line per filter setting with two or more K, one panel per env.

    Unlike the SR range, the lines include K = 1 (SCR on the unfiltered line).
    """
    settings = {k: v for k, v in final_sr_by_setting(runs).items() if len(v) >= 2}
    if not settings:
        logger.info("no filter setting has two or more K values: skipping %s", path.name)
        return False
    envs = [e for e in env_ids(runs) if any(env == e for _, env in settings)]
    fig = Figure(figsize=(6 * len(envs), 4), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, len(envs)))
    for ax, env_id in zip(axes, envs, strict=True):
        budgets: set[int] = set()
        for (tau, env), by_budget in settings.items():
            if env != env_id:
                continue
            ks = list(by_budget)
            budgets.update(ks)
            ax.errorbar(
                ks,
                [by_budget[k].mean for k in ks],
                yerr=[by_budget[k].std for k in ks],
                marker="o",
                capsize=3,
                label=_pf_name(tau),
            )
        ax.set_xscale("log")
        ax.set_xticks(sorted(budgets), [str(k) for k in sorted(budgets)])
        ax.xaxis.set_minor_locator(NullLocator())
        ax.set(xlabel="collision budget K", ylabel="final SR", title=env_id)
        ax.grid(alpha=0.3)
        ax.legend()
    fig.savefig(path, dpi=120)
    return True


# --- report ---------------------------------------------------------------------------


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


def write_report(runs: Sequence[Run], out_dir: Path, source: Path | None = None) -> Path:
    """Write every table (``.md`` + ``.csv``), the PNG figures and ``report.md``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    thresholds = steps_to_threshold(runs)
    tables = [
        runs_table(runs),
        final_metrics_table(final_metrics(runs)),
        steps_to_threshold_table(thresholds),
        sr_range_table(sr_range_over_k(runs)),
        replay_table(replay_summary(runs)),
        *(sr_curves_table(runs, env_id) for env_id in env_ids(runs)),
    ]
    figures: list[tuple[str, str, Callable[[Path], bool]]] = [
        (
            f"curves_{env_id}.png",
            f"Learning curves in {env_id} (mean ± std over seeds)",
            lambda p, e=env_id: plot_learning_curves(runs, e, p),
        )
        for env_id in env_ids(runs)
    ]
    figures += [
        (
            "steps_to_threshold.png",
            "Training steps to first reach an SR threshold",
            lambda p: plot_steps_to_threshold(thresholds, p),
        ),
        (
            "k_ablation.png",
            "Final SR against collision budget K",
            lambda p: plot_k_ablation(runs, p),
        ),
    ]
    intro = f"{len(runs)} runs" + (f" from `{source}`" if source is not None else "")
    parts = [f"# MCB sweep report\n\n{intro}.\n"]
    for table in tables:
        table.write(out_dir)
        csv_link = f"CSV: [{table.name}.csv]({table.name}.csv)"
        parts.append(f"## {table.title}\n\n{table.to_markdown()}\n\n{csv_link}\n")
    parts.append("## Figures\n")
    for name, title, plot in figures:
        if plot(out_dir / name):
            parts.append(f"### {title}\n\n![{title}]({name})\n")
        else:
            parts.append(f"### {title}\n\n_Not produced: no data._\n")
    report = out_dir / "report.md"
    report.write_text("\n".join(parts))
    logger.info("wrote report to %s", report)
    return report


def report_sweep(sweep_dir: Path, out_dir: Path | None = None) -> Path:
    """Load every run under ``sweep_dir`` and write the report (default ``sweep_dir/report``)."""
    runs = load_runs(sweep_dir)
    return write_report(runs, out_dir if out_dir is not None else sweep_dir / "report", sweep_dir)
