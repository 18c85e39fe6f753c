"""Few-seed statistics: 95 % bootstrap intervals over seeds and the probability of improvement.

Every interval is a percentile bootstrap from :func:`scipy.stats.bootstrap` with
:data:`N_RESAMPLES` resamples and a generator seeded with :data:`BOOTSTRAP_SEED` for each
interval, so that a report is the same on every run. The bootstrap is stratified by method:
the seeds of each method are resampled within that method (``paired=False``), never pooled.
An interval needs at least two seeds in every method it involves; with fewer it is NaN.
The percentile method (rather than BCa) stays defined when every resample gives the same value,
as it does for a method whose seeds all reach SR 1.

Runs of one condition may differ in length (``total_steps`` is not part of a condition), so
the runs compared are all read at their *common horizon* H, the last evaluation step of the
shortest of them (:func:`common_horizon`); evaluations after H are ignored, except by the
steps to a threshold, which read to a horizon of their own (below). Per run and
evaluation env, the measures (:data:`MEASURES`) are:

- steps to reach 50 / 70 / 80 % SR, counting crossings at steps <= the threshold's horizon
  H_t (:func:`threshold_horizon`): the last evaluation of the shortest run that has not reached
  the threshold by its end, or the longest run's where every run reaches it. Up to H_t every
  run's first crossing is known, so a run that ran longer than the rest can only resolve its own
  censoring, never gain a head start: with runs of one length, H_t = H. A run that has not
  reached the threshold by H_t is *censored*: it counts as its first evaluation step after H_t
  (H_t plus its ``eval_every`` where H_t is one of its evaluation steps), the earliest step it
  could still have reached it at, so a mean over censored runs is a lower bound and the
  tables and claims count them;
- the final SR, at the run's last evaluation at or before H;
- the early-window AUC: the normalised area under the SR curve over the first
  :data:`EARLY_FRACTION` of training, i.e. the mean SR over the evaluation steps in (0, W] with
  W = 40 % of H, the same W for every method;
- the late-window SR: the mean SR over the evaluation steps in [H - L, H] with L =
  :data:`LATE_FRACTION` of H (at H = 50,000 and one evaluation every 2,500 steps, the last
  three), a final SR less tied to one evaluation's noise.

A comparison of method X with a baseline B has an *effect* (> 0 favours X): the relative
reduction of mean steps ``1 - mean(X) / mean(B)`` for steps, the difference of means for SR and
AUC; and the probability of improvement P(X > B), the probability that a random seed of X does
better than a random seed of B (Mann-Whitney, ties count 1/2).

A seed number fixes a run's initial network weights and its reset sequence, so runs of two
methods with the same seed are not independent. A *paired* comparison
(:meth:`Samples.paired`) takes only the seed numbers that both methods ran and resamples them
as pairs (``paired=True``): where the pairs are positively correlated its interval is narrower
than the stratified one over the same seeds.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TypeVar

import numpy as np
import scipy.stats

from .runs import BASELINE, THRESHOLDS, Curve, Run, by_method, curves_in, env_ids

CONFIDENCE = 0.95
N_RESAMPLES = 9_999
BOOTSTRAP_SEED = 0
EARLY_FRACTION = 0.4
LATE_FRACTION = 0.1

T = TypeVar("T")
Statistic = Callable[..., np.ndarray]  # statistic(*samples, axis=-1), vectorised over resamples


@dataclass(frozen=True)
class Interval:
    """A point estimate and its 95 % bootstrap interval (NaN bounds without one)."""

    estimate: float
    low: float
    high: float

    def scaled(self, factor: float) -> Interval:
        return Interval(self.estimate * factor, self.low * factor, self.high * factor)


def bootstrap_interval(
    samples: Sequence[Sequence[float]], statistic: Statistic, paired: bool = False
) -> Interval:
    """``statistic`` of the samples with its percentile bootstrap interval: stratified (each
    sample resampled on its own), or with ``paired`` the samples' i-th elements resampled
    together (the samples must then have one length)."""
    data = tuple(np.asarray(s, dtype=float) for s in samples)
    if any(d.size == 0 for d in data):
        return Interval(math.nan, math.nan, math.nan)
    estimate = float(statistic(*data, axis=-1))
    if any(d.size < 2 for d in data):
        return Interval(estimate, math.nan, math.nan)
    result = scipy.stats.bootstrap(
        data,
        statistic,
        n_resamples=N_RESAMPLES,
        vectorized=True,
        paired=paired,
        axis=-1,
        confidence_level=CONFIDENCE,
        method="percentile",
        rng=np.random.default_rng(BOOTSTRAP_SEED),
    )
    ci = result.confidence_interval
    return Interval(estimate, float(ci.low), float(ci.high))


def mean(x: np.ndarray, axis: int = -1) -> np.ndarray:
    return np.mean(x, axis=axis)


def mean_difference(x: np.ndarray, base: np.ndarray, axis: int = -1) -> np.ndarray:
    return np.mean(x, axis=axis) - np.mean(base, axis=axis)


def relative_reduction(x: np.ndarray, base: np.ndarray, axis: int = -1) -> np.ndarray:
    return 1.0 - np.mean(x, axis=axis) / np.mean(base, axis=axis)


def prob_greater(x: np.ndarray, y: np.ndarray, axis: int = -1) -> np.ndarray:
    """P(a random element of ``x`` > one of ``y``), ties counting 1/2."""
    a = np.moveaxis(x, axis, -1)[..., :, None]
    b = np.moveaxis(y, axis, -1)[..., None, :]
    return np.mean((a > b) + 0.5 * (a == b), axis=(-2, -1))


def range_reduction(n_first: int) -> Statistic:
    """Statistic of ``n_first + m`` samples: the range (max - min) of the means of the first
    ``n_first`` minus the range of the means of the others."""

    def statistic(*samples: np.ndarray, axis: int = -1) -> np.ndarray:
        means = np.stack([np.mean(s, axis=axis) for s in samples])
        first, rest = means[:n_first], means[n_first:]
        return np.ptp(first, axis=0) - np.ptp(rest, axis=0)

    return statistic


@dataclass(frozen=True)
class Measure:
    """A per-run number in one env: steps to an SR threshold, the final SR, or the mean SR over
    a window of evaluations (the early AUC, the late-window SR)."""

    key: str
    label: str
    higher_is_better: bool
    threshold: float | None = None
    window: tuple[float, float] | None = None  # fractions of H; evaluations at steps > 0

    def value(self, run: Run, curve: Curve, horizon: int) -> tuple[float, bool]:
        """The run's value read at ``horizon`` and whether it is censored (a threshold not
        reached by then); NaN where the run has no evaluation that the measure reads."""
        seen = curve.until(horizon)
        if self.threshold is not None:
            step = seen.first_step_reaching(self.threshold)
            if step is None:  # its first evaluation after the horizon
                return float((horizon // run.eval_every + 1) * run.eval_every), True
            return float(step), False
        if self.window is None:  # final SR
            return (seen.final("sr") if seen.steps.size else math.nan), False
        low, high = (f * horizon for f in self.window)
        inside = (seen.steps > 0) & (seen.steps >= low) & (seen.steps <= high)
        return (float(seen.metrics["sr"][inside].mean()) if inside.any() else math.nan), False


STEPS_MEASURES = tuple(
    Measure(f"steps_{t * 100:.0f}", f"steps to {t:.0%} SR", False, t) for t in THRESHOLDS
)
FINAL_SR = Measure("final_sr", "final SR", True)
EARLY_AUC = Measure("early_auc", "early-window AUC", True, window=(0.0, EARLY_FRACTION))
LATE_SR = Measure("late_sr", "late-window SR", True, window=(1.0 - LATE_FRACTION, 1.0))
MEASURES = (*STEPS_MEASURES, FINAL_SR, EARLY_AUC, LATE_SR)


def common_horizon(runs: Sequence[Run], env_id: str) -> int:
    """Common horizon H of ``runs`` in ``env_id``: the last evaluation step of the shortest."""
    return min(int(c.steps[-1]) for c in curves_in(runs, env_id))


def threshold_horizon(runs: Sequence[Run], env_id: str, threshold: float) -> int:
    """Horizon H_t of the steps to ``threshold``: the last evaluation step of the shortest of
    ``runs`` that never reaches it in ``env_id``, or of the longest where every run does: a
    step up to which every run's first crossing (or its absence) is known."""
    curves = curves_in(runs, env_id)
    open_ends = [int(c.steps[-1]) for c in curves if c.first_step_reaching(threshold) is None]
    return min(open_ends) if open_ends else max(int(c.steps[-1]) for c in curves)


@dataclass(frozen=True)
class Estimate:
    """A measure's mean over one method's seeds in one env."""

    measure: Measure
    method: str
    env_id: str
    runs: int
    censored: int
    value: Interval


@dataclass(frozen=True)
class Comparison:
    """Method vs baseline on one measure in one env; ``effect`` > 0 favours the method (a
    relative reduction for steps, a difference of means otherwise)."""

    measure: Measure
    method: str
    baseline: str
    env_id: str
    effect: Interval
    improvement: Interval  # P(a seed of method does better than a seed of baseline)
    seeds: int  # the fewer seeds of the two methods
    censored: int  # censored runs of both methods


@dataclass(frozen=True)
class PairedComparison:
    """Method vs baseline on one measure in one env over the seed numbers that both ran: the
    effect with its stratified and its paired interval, and the pairs' correlation."""

    measure: Measure
    method: str
    baseline: str
    env_id: str
    pairs: int
    correlation: float  # Pearson r of the paired values; NaN where either side is constant
    unpaired: Interval
    paired: Interval


@dataclass(frozen=True)
class Samples:
    """Each measure's per-seed values for every method in one env, read at the runs' common
    ``horizon``, the steps to a threshold at its own (``threshold_horizons``, by measure key)."""

    env_id: str
    horizon: int
    threshold_horizons: dict[str, int]
    values: dict[tuple[str, str], np.ndarray]  # (method, measure key) -> values by seed
    censored: dict[tuple[str, str], int]
    seeds: dict[tuple[str, str], np.ndarray]  # the seed of each value

    @classmethod
    def of(cls, runs: Sequence[Run], env_id: str) -> Samples:
        """The samples of ``runs`` evaluated in ``env_id``, read at their :func:`common_horizon`
        (the steps to a threshold at its :func:`threshold_horizon`)."""
        evaluated = [r for r in runs if env_id in r.curves]
        common = common_horizon(evaluated, env_id)
        reach = {m.key: threshold_horizon(evaluated, env_id, m.threshold) for m in STEPS_MEASURES}
        values, censored, seeds = {}, {}, {}
        for method, same in by_method(evaluated).items():
            same = sorted(same, key=lambda r: r.seed)
            for measure in MEASURES:
                horizon = reach.get(measure.key, common)
                read = [(r.seed, *measure.value(r, r.curves[env_id], horizon)) for r in same]
                found = [(seed, v) for seed, v, _ in read if not math.isnan(v)]
                if found:
                    seeds[method, measure.key] = np.array([seed for seed, _ in found])
                    values[method, measure.key] = np.array([v for _, v in found])
                    censored[method, measure.key] = sum(c for _, _, c in read)
        return cls(env_id, common, reach, values, censored, seeds)

    def methods(self) -> list[str]:
        return list(dict.fromkeys(m for m, _ in self.values))

    def estimate(self, measure: Measure, method: str) -> Estimate | None:
        x = self.values.get((method, measure.key))
        if x is None:
            return None
        censored = self.censored[method, measure.key]
        return Estimate(
            measure, method, self.env_id, x.size, censored, bootstrap_interval([x], mean)
        )

    def comparison(self, measure: Measure, method: str, baseline: str) -> Comparison | None:
        """``method`` vs ``baseline``, or None when either has no value for ``measure``."""
        x = self.values.get((method, measure.key))
        base = self.values.get((baseline, measure.key))
        if x is None or base is None:
            return None
        sign = 1.0 if measure.higher_is_better else -1.0
        effect = _effect(measure)
        return Comparison(
            measure,
            method,
            baseline,
            self.env_id,
            bootstrap_interval([x, base], effect),
            bootstrap_interval([sign * x, sign * base], prob_greater),
            min(x.size, base.size),
            self.censored[method, measure.key] + self.censored[baseline, measure.key],
        )

    def by_seed(self, method: str, measure: Measure) -> dict[int, float]:
        """``method``'s values of ``measure`` by seed (empty where it has none)."""
        key = (method, measure.key)
        if key not in self.values:
            return {}
        return dict(zip(self.seeds[key].tolist(), self.values[key].tolist(), strict=True))

    def paired(self, measure: Measure, method: str, baseline: str) -> PairedComparison | None:
        """``method`` vs ``baseline`` over the seed numbers that both have a value for, or None
        when they share none."""
        own, base = self.by_seed(method, measure), self.by_seed(baseline, measure)
        shared = sorted(own.keys() & base.keys())
        if not shared:
            return None
        x = np.array([own[s] for s in shared])
        b = np.array([base[s] for s in shared])
        constant = np.ptp(x) == 0 or np.ptp(b) == 0
        return PairedComparison(
            measure,
            method,
            baseline,
            self.env_id,
            len(shared),
            math.nan if constant else float(np.corrcoef(x, b)[0, 1]),
            bootstrap_interval([x, b], _effect(measure)),
            bootstrap_interval([x, b], _effect(measure), paired=True),
        )


def _effect(measure: Measure) -> Statistic:
    """A comparison's effect statistic: a difference of means, or for steps (lower is better)
    the relative reduction of the mean."""
    return mean_difference if measure.higher_is_better else relative_reduction


def _samples_by_env(runs: Sequence[Run]) -> list[Samples]:
    return [Samples.of(runs, env_id) for env_id in env_ids(runs)]


def estimates(runs: Sequence[Run], measures: Sequence[Measure] = MEASURES) -> list[Estimate]:
    """Each measure's interval per method and env (methods in the paper's order)."""
    by_env = _samples_by_env(runs)
    return [
        e
        for method in by_method(runs)
        for samples in by_env
        for e in (samples.estimate(m, method) for m in measures)
        if e is not None
    ]


def _each_against_baseline(
    runs: Sequence[Run],
    measures: Sequence[Measure],
    baseline: str,
    compare: Callable[[Samples, Measure, str, str], T | None],
) -> list[T]:
    """``compare(samples, measure, method, baseline)`` for every method but ``baseline``, per
    measure and env, the Nones left out."""
    by_env = _samples_by_env(runs)
    return [
        c
        for method in by_method(runs)
        if method != baseline
        for samples in by_env
        for c in (compare(samples, m, method, baseline) for m in measures)
        if c is not None
    ]


def comparisons(
    runs: Sequence[Run], measures: Sequence[Measure] = MEASURES, baseline: str = BASELINE
) -> list[Comparison]:
    """Every method but ``baseline`` against it, per measure and env."""
    return _each_against_baseline(runs, measures, baseline, Samples.comparison)


def paired_comparisons(
    runs: Sequence[Run], measures: Sequence[Measure] = MEASURES, baseline: str = BASELINE
) -> list[PairedComparison]:
    """Every method but ``baseline`` against it over their shared seeds, per measure and env."""
    return _each_against_baseline(runs, measures, baseline, Samples.paired)
