"""The paper's claims, checked condition by condition: ``claims.csv`` and ``claims.md``.

Every claim is an *effect* oriented so that a value > 0 is the paper's side, with the size
``p >= 0`` that the paper claims for it (:data:`.paper.PAPER`; 0 where it states a direction or a
bound only). Our 95 % bootstrap interval ``[lo, hi]`` of the effect (:mod:`.stats`) decides:

- ``reproduced``: ``lo > 0`` and ``hi >= p``;
- ``not reproduced``: ``hi < p`` or ``hi <= 0``;
- ``inconclusive``: otherwise, wherever there is no interval, wherever a method compared has
  fewer than :data:`MIN_SEEDS_FOR_VERDICT` seeds (the percentile interval of so few seeds
  covers far less than 95 %), and wherever a run compared is censored (it had not reached the
  threshold by the horizon, so its steps are a bound only: if neither method reaches it,
  every seed has the same value and the interval is [0, 0] though nothing was measured).

Each claim reads the runs it compares at their common horizon H, the last evaluation step of
the shortest of them (:func:`.stats.common_horizon`), so that runs of different lengths in one
condition are compared over the same training steps; steps to a threshold read to the
threshold's horizon H_t >= H (:func:`.stats.threshold_horizon`), up to which every run's first
crossing is known. A claim whose runs a condition lacks gives no row for it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Collection, Iterator, Sequence
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from .conditions import Condition
from .paper import PAPER, PAPER_TAU
from .runs import BASELINE, env_ids, method_label
from .stats import (
    FINAL_SR,
    N_RESAMPLES,
    STEPS_MEASURES,
    Interval,
    Samples,
    bootstrap_interval,
    mean,
    range_reduction,
)
from .tables import Column, Table

REPRODUCED, NOT_REPRODUCED, INCONCLUSIVE = "reproduced", "not reproduced", "inconclusive"
MIN_SEEDS_FOR_VERDICT = 3
"""Fewest seeds per method for a verdict other than inconclusive."""


def _reductions() -> str:
    return ", ".join(f"{100 * p:.1f} % for {m}" for m, p in PAPER.min_step_reduction.items())


DECISION_RULE = f"""\
Each claim is an effect oriented so that a positive value is the paper's side (MCB needs fewer
steps, ends higher, the filter narrows the range, the ratio stays below the bound), and *p* is
the size the paper claims for it: its smallest reduction of the steps to 50 / 70 / 80 % SR
({_reductions()}), the final-SR difference of its main table, the
range reduction of its robustness table for that τ; *p* = 0 where the paper states only a
direction (small K above large K, K = 50 below SCR) or a bound (stored ratio below 1 %).
With [lo, hi] our 95 % bootstrap interval of the effect (percentile bootstrap over seeds,
stratified by method, {N_RESAMPLES:,} resamples, fixed seed):

- **reproduced**: lo > 0 and hi ≥ p: the interval excludes no effect, lies on the paper's
  side and does not exclude the paper's size;
- **not reproduced**: hi < p or hi ≤ 0: the interval excludes the paper's size, or lies at
  or beyond no effect;
- **inconclusive**: otherwise (lo ≤ 0 < hi and hi ≥ p: no effect and the paper's size both
  fit); and always where a method compared has fewer than {MIN_SEEDS_FOR_VERDICT} seeds,
  or where a run compared is censored (*censored* > 0, see below).

Few seeds: a percentile bootstrap interval can only span the means of resampled seeds, so
with 2 seeds per method it is about [min, max] and covers far less than 95 %, and with a
handful of seeds it still undercovers. A verdict therefore needs at least
{MIN_SEEDS_FOR_VERDICT} seeds per method, and verdicts from few seeds are provisional.

Common horizon: each claim reads the runs it compares at their common horizon H, the last
evaluation step of the shortest of them, so that runs of different lengths are compared over
the same training steps: the final SR is the last evaluation at or before H. Steps to a
threshold count crossings at steps ≤ H_t, the last evaluation of the shortest run compared
that never reaches the threshold (of the longest where all do): up to H_t every run's first
crossing is known, so a run continued past the others resolves its own censoring and gains
no head start, and with runs of one length H_t = H. A run that has not reached a threshold by
H_t is censored: it counts as its first evaluation step after H_t (H_t + eval_every), the
earliest step it could still reach it at, so its steps are a lower bound, and an effect
computed with it is a bound rather than an estimate (if neither method reaches the
threshold, every seed has the same value and the interval is [0, 0] although nothing was
measured). *censored* counts such runs of both methods; the stored-ratio claim uses each
run's counters over its whole training.

*ours*, *ci_low* and *ci_high* are the effect and its interval in % (relative reduction of
mean steps vs SCR) or percentage points (differences of mean final SR, of SR ranges over the
K both settings ran; where at least two of those K have {MIN_SEEDS_FOR_VERDICT} seeds on both
sides, over those K only), except for the stored-ratio claim, where they are the mean stored
collision ratio (%) itself and the effect is 1 % minus it. *seeds* is the fewest seeds of a
method compared. A claim that a condition has no runs for is left out."""


@dataclass(frozen=True)
class ClaimRow:
    """One paper claim in one condition; ``ours`` and the interval in the claim's unit."""

    claim: str
    condition: str
    paper: str
    ours: float
    ci_low: float
    ci_high: float
    seeds: int  # the fewest seeds of a method compared
    censored: int  # censored runs among those compared
    verdict: str


def verdict(effect: Interval, claimed: float = 0.0, *, seeds: int, censored: int = 0) -> str:
    """The decision rule: ``effect`` > 0 is the paper's side, ``claimed`` (>= 0) its size,
    ``seeds`` the fewest seeds of a method compared, ``censored`` the censored runs compared."""
    if seeds < MIN_SEEDS_FOR_VERDICT or censored or math.isnan(effect.low + effect.high):
        return INCONCLUSIVE
    if effect.high < claimed or effect.high <= 0:
        return NOT_REPRODUCED
    return REPRODUCED if effect.low > 0 else INCONCLUSIVE


def _row(
    claim: str,
    condition: Condition,
    paper: str,
    effect: Interval,
    claimed: float,
    seeds: int,
    censored: int = 0,
) -> ClaimRow:
    """A row whose shown value is the effect itself, in % or percentage points."""
    shown = effect.scaled(100.0)
    decided = verdict(effect, claimed, seeds=seeds, censored=censored)
    return ClaimRow(
        claim,
        condition.name,
        paper,
        shown.estimate,
        shown.low,
        shown.high,
        seeds,
        censored,
        decided,
    )


def _families(condition: Condition, methods: Collection[str]) -> Iterator[tuple[str, Samples]]:
    """Per env: its family and the samples of ``methods``' runs, read at their common horizon."""
    runs = [r for r in condition.runs if r.method in methods]
    for env_id in env_ids(runs):
        yield condition.family(env_id), Samples.of(runs, env_id)


def _unfiltered_budgets(condition: Condition) -> list[int]:
    return sorted({r.budget for r in condition.runs if r.tau is None and r.budget >= 2})


def earlier_claims(condition: Condition) -> Iterator[ClaimRow]:
    """MCB-K2 and MCB-K2-PF3 reach 50 / 70 / 80 % SR in fewer steps than SCR."""
    for method, claimed in PAPER.min_step_reduction.items():
        for family, samples in _families(condition, (method, BASELINE)):
            for measure in STEPS_MEASURES:
                c = samples.comparison(measure, method, BASELINE)
                if c is not None:
                    claim = (
                        f"{method} reaches {measure.threshold:.0%} SR in fewer steps than "
                        f"SCR, {family} family (reduction of mean steps, %)"
                    )
                    paper = f"≥ {100 * claimed:.1f}"
                    yield _row(claim, condition, paper, c.effect, claimed, c.seeds, c.censored)


def final_sr_claims(condition: Condition) -> Iterator[ClaimRow]:
    """MCB-K2 ends with a higher final SR than SCR."""
    for family, samples in _families(condition, ("MCB-K2", BASELINE)):
        c = samples.comparison(FINAL_SR, "MCB-K2", BASELINE)
        if c is not None:
            mcb, scr = PAPER.final_sr["MCB-K2", family], PAPER.final_sr[BASELINE, family]
            paper = f"{100 * (mcb - scr):+.1f} ({mcb:.2f} vs {scr:.2f})"
            claim = f"MCB-K2 ends with a higher SR than SCR, {family} family (final SR, pp)"
            yield _row(claim, condition, paper, c.effect, mcb - scr, c.seeds)


def budget_claims(condition: Condition) -> Iterator[ClaimRow]:
    """The smallest K ends above the largest K, and K = 50 ends below SCR (no filter)."""
    labels = [method_label("custom", k, None) for k in _unfiltered_budgets(condition)]
    lower = "MCB-K50 ends with a lower SR than SCR, {} family (SCR minus it, pp)"
    pairs = [(BASELINE, "MCB-K50", lower)]
    if len(labels) >= 2:
        text = f"{labels[0]} ends with a higher SR than {labels[-1]}, {{}} family (pp)"
        pairs.insert(0, (labels[0], labels[-1], text))
    for method, baseline, text in pairs:
        for family, samples in _families(condition, (method, baseline)):
            c = samples.comparison(FINAL_SR, method, baseline)
            if c is not None:
                yield _row(text.format(family), condition, "> 0", c.effect, 0.0, c.seeds)


def _range_budgets(final: dict[str, np.ndarray], unfiltered: list[int], tau: float) -> list[int]:
    """The K with final SRs both without and with the filter; where at least two K have
    :data:`MIN_SEEDS_FOR_VERDICT` seeds on both sides, only those (so that a one-seed run kept
    for its replay statistics does not decide the range)."""
    both = [
        (k, min(final[method_label("custom", k, t)].size for t in (None, tau)))
        for k in unfiltered
        if method_label("custom", k, None) in final and method_label("custom", k, tau) in final
    ]
    enough = [k for k, seeds in both if seeds >= MIN_SEEDS_FOR_VERDICT]
    return enough if len(enough) >= 2 else [k for k, _ in both]


def filter_range_claims(condition: Condition) -> Iterator[ClaimRow]:
    """The pose filter narrows the range of the final SR over K (the same K with and without)."""
    taus = sorted({r.tau for r in condition.runs if r.tau is not None})
    unfiltered = _unfiltered_budgets(condition)
    for tau in taus:
        methods = {method_label("custom", k, t) for k in unfiltered for t in (None, tau)}
        for family, samples in _families(condition, methods):
            final = {m: v for (m, key), v in samples.values.items() if key == FINAL_SR.key}
            budgets = _range_budgets(final, unfiltered, tau)
            if len(budgets) < 2:
                continue
            groups = [final[method_label("custom", k, t)] for t in (None, tau) for k in budgets]
            effect = bootstrap_interval(groups, range_reduction(len(budgets)))
            seeds = min(g.size for g in groups)
            before, after = PAPER.sr_range.get((None, family)), PAPER.sr_range.get((tau, family))
            claimed = 0.0 if after is None else before - after
            paper = (
                "> 0"
                if after is None
                else f"{100 * claimed:.1f} ({100 * before:.1f} → {100 * after:.1f})"
            )
            ks = ", ".join(map(str, budgets))
            claim = (
                f"PF{tau:g} narrows the final-SR range over K = {ks}, {family} family "
                "(range without minus with the filter, pp)"
            )
            yield _row(claim, condition, paper, effect, claimed, seeds)


def stored_ratio_claims(condition: Condition) -> Iterator[ClaimRow]:
    """MCB-K50-PF3 keeps the stored collision ratio below 1 %."""
    ratios = [
        r.replay["stored_collision_ratio"]
        for r in condition.runs
        if r.budget == 50 and r.tau == PAPER_TAU and r.replay is not None
    ]
    if not ratios:
        return
    ratio = bootstrap_interval([np.array(ratios)], mean)
    bound = PAPER.stored_ratio_bound
    effect = Interval(bound - ratio.estimate, bound - ratio.high, bound - ratio.low)
    shown = ratio.scaled(100.0)
    paper = f"{100 * PAPER.replay_pf3[50].stored_collision_ratio:.2f} (< {100 * bound:g})"
    claim = "MCB-K50-PF3 stores under 1 % collision transitions (stored collision ratio, %)"
    decided = verdict(effect, seeds=len(ratios))
    yield ClaimRow(
        claim, condition.name, paper, shown.estimate, shown.low, shown.high, len(ratios), 0, decided
    )


CLAIMS: tuple[Callable[[Condition], Iterator[ClaimRow]], ...] = (
    earlier_claims,
    final_sr_claims,
    budget_claims,
    filter_range_claims,
    stored_ratio_claims,
)
"""Each claim kind's rows for one condition, in the order of the claims table."""


def evaluate_claims(conditions: Sequence[Condition]) -> list[ClaimRow]:
    """Every claim's row in every condition that has its runs, claim by claim."""
    rows = [row for condition in conditions for kind in CLAIMS for row in kind(condition)]
    order = {claim: i for i, claim in enumerate(dict.fromkeys(r.claim for r in rows))}
    return sorted(rows, key=lambda r: order[r.claim])


def claims_table(rows: Sequence[ClaimRow]) -> Table:
    keys = tuple(f.name for f in fields(ClaimRow))
    cols = tuple(Column(k, k, 2) for k in keys)
    cells = [tuple(getattr(r, k) for k in keys) for r in rows]
    return Table("claims", "The paper's claims, condition by condition", cols, cells)


def write_claims(rows: Sequence[ClaimRow], out_dir: Path) -> Path:
    """``claims.csv`` and ``claims.md`` (the decision rule, then the table) in ``out_dir``."""
    table = claims_table(rows)
    table.write(out_dir)
    path = out_dir / "claims.md"
    path.write_text(
        f"# {table.title}\n\n## Decision rule\n\n{DECISION_RULE}\n\n"
        f"## Claims\n\n{table.to_markdown()}\n"
    )
    return path
