"""PNG figures of a condition's report: learning curves, steps to a threshold, SR against K.

Figures are drawn on bare ``matplotlib.figure.Figure`` objects (Agg canvas), so importing this
module leaves pyplot's backend alone. Each plot returns False (and writes nothing) without data.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import NullLocator

from .runs import Curve, Run, by_method, curves_in, env_ids
from .summaries import Stat, ThresholdSteps, final_sr_by_setting

logger = logging.getLogger(__name__)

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
    groups = {m: curves_in(g, env_id) for m, g in by_method(runs).items()}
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
