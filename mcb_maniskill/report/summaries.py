"""The paper's summaries over seeds: final metrics, steps to a threshold, SR range over K,
replay statistics.

Means and standard deviations are over runs (population std, ``ddof=0``); the SR range over K
uses the MCB budgets K >= 2 only, as in the paper (K = 1 is the SCR baseline).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from .runs import (
    BASELINE,
    METRICS,
    OPTIONAL_REPLAY_KEYS,
    REPLAY_KEYS,
    THRESHOLDS,
    Run,
    by_method_and_env,
    curves_in,
    env_ids,
    group,
    tau_key,
)
from .stats import threshold_horizon

logger = logging.getLogger(__name__)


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
    reduction: float  # (base - method) / base on mean steps; NaN for the baseline, or without one


@dataclass(frozen=True)
class SrRange:
    tau: float | None
    env_id: str
    budgets: tuple[int, ...]
    sr_range: float  # max - min of the mean final SR over ``budgets``


@dataclass(frozen=True)
class ReplaySummary:
    """Mean replay counters of one (tau, K); ``means`` holds the optional counters
    (:data:`~.runs.OPTIONAL_REPLAY_KEYS`) only where every run has them, and
    ``repeat_share`` the mean of :func:`repeat_share_bounds` (None where undefined)."""

    tau: float | None
    budget: int
    runs: int
    means: dict[str, float]
    repeat_share: tuple[float, float] | None


def repeat_share_bounds(replay: dict[str, float], budget: int) -> tuple[float, float] | None:
    """The share of local collisions (those after which the episode goes on) that are followed
    at once by another collision, as ``(low, high)``; None for K = 1 or without the counters.

    Runs with the ``repeat_share`` counter give it exactly (low = high). For older runs it is
    bounded from the dropped bridges B = transitions - stored - pf_filtered: a local
    collision followed by a collision-free step of its episode is the only transition
    dropped as a bridge. Each episode has at most one budget-ending collision among its at
    most K, so the local collisions L of the C candidates lie in [C (K - 1) / K, C], and the
    share 1 - B / L in [1 - B / (C (K - 1) / K), 1 - B / C]. The lower end is approximate: a
    local collision on a truncated step (timeout, evaluation boundary) is neither a bridge
    nor followed by a collision.
    """
    if budget < 2:
        return None
    if replay.get("local_collisions", 0.0) > 0 and "repeat_share" in replay:
        return replay["repeat_share"], replay["repeat_share"]
    needed = ("collision_candidates", "transitions", "stored", "pf_filtered")
    candidates = replay.get("collision_candidates", 0.0)
    if candidates <= 0 or any(k not in replay for k in needed):
        return None
    bridges = replay["transitions"] - replay["stored"] - replay["pf_filtered"]
    fewest_local = candidates * (budget - 1) / budget
    return max(0.0, 1.0 - bridges / fewest_local), max(0.0, 1.0 - bridges / candidates)


def final_metrics(runs: Sequence[Run]) -> list[FinalMetrics]:
    """Final-checkpoint SR / AV / AEL / ANS per method and env (the paper's main table)."""
    rows = []
    for method, env_id, same in by_method_and_env(runs):
        curves = curves_in(same, env_id)
        final_steps = sorted({int(c.steps[-1]) for c in curves})
        if len(final_steps) > 1:
            logger.warning("%s / %s: final checkpoints differ: %s", method, env_id, final_steps)
        stats = {m: Stat.of(c.final(m) for c in curves) for m in METRICS}
        rows.append(FinalMetrics(method, env_id, stats))
    return rows


def steps_to_threshold(
    runs: Sequence[Run], thresholds: Sequence[float] = THRESHOLDS, baseline: str = BASELINE
) -> list[ThresholdSteps]:
    """Training steps to first reach each SR threshold per method and env, vs ``baseline``,
    counting crossings up to the threshold's horizon over all ``runs`` (:mod:`.stats`)."""
    horizons = {(e, t): threshold_horizon(runs, e, t) for e in env_ids(runs) for t in thresholds}
    found: dict[tuple[str, str, float], tuple[Stat, int]] = {}
    for method, env_id, same in by_method_and_env(runs):
        for threshold in thresholds:
            horizon = horizons[env_id, threshold]
            curves = curves_in(same, env_id)
            steps = [c.until(horizon).first_step_reaching(threshold) for c in curves]
            reached = [s for s in steps if s is not None]
            found[method, env_id, threshold] = (Stat.of(reached), len(steps) - len(reached))
    rows = []
    for (method, env_id, threshold), (stat, never) in found.items():
        base = found.get((baseline, env_id, threshold)) if method != baseline else None
        base_mean = base[0].mean if base else math.nan
        reduction = (base_mean - stat.mean) / base_mean if base_mean > 0 else math.nan
        rows.append(ThresholdSteps(method, env_id, threshold, stat, never, reduction))
    return rows


def final_sr_by_setting(runs: Sequence[Run]) -> dict[tuple[float | None, str], dict[int, Stat]]:
    """Final SR per (filter setting, env) and budget K, settings and K ascending."""
    out: dict[tuple[float | None, str], dict[int, Stat]] = {}
    groups = group(runs, lambda r: (r.tau, r.budget))
    for tau, budget in sorted(groups, key=lambda k: (tau_key(k[0]), k[1])):
        for env_id in env_ids(runs):
            srs = [c.final("sr") for c in curves_in(groups[tau, budget], env_id)]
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
    groups = group((r for r in runs if r.replay is not None), lambda r: (r.tau, r.budget))
    rows = []
    for tau, budget in sorted(groups, key=lambda k: (tau_key(k[0]), k[1])):
        same = groups[tau, budget]
        shared = [k for k in OPTIONAL_REPLAY_KEYS if all(k in r.replay for r in same)]
        keys = [*REPLAY_KEYS, *shared]
        means = {key: float(np.mean([r.replay[key] for r in same])) for key in keys}
        bounds = [repeat_share_bounds(r.replay, budget) for r in same]
        share = None if None in bounds else tuple(map(float, np.mean(bounds, axis=0)))
        rows.append(ReplaySummary(tau, budget, len(same), means, share))
    return rows
