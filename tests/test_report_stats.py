"""Tests for mcb_maniskill.report.stats: intervals, censoring, early AUC, P(improvement)."""

from __future__ import annotations

import numpy as np
import pytest
from test_report import TRAIN, make_run

from mcb_maniskill.report import stats
from mcb_maniskill.report.tables import paired_table, steps_intervals_table

SCR_SR = (0.1, 0.2, 0.3, 0.5, 0.6, 0.7, 0.8, 0.8, 0.9, 0.9)  # 50 % at 4000, 80 % at 7000
K2_SR = (0.3, 0.5, 0.7, 0.8, 0.9, 0.9, 0.9, 1.0, 1.0, 1.0)  # 50 % at 2000, 80 % at 4000


def test_interval_brackets_the_estimate_and_shrinks_with_more_seeds():
    three = np.array([0.6, 0.8, 0.9])
    twelve = np.tile(three, 4)  # the same spread, four times the seeds
    base = np.array([0.5, 0.55, 0.7])
    for statistic, extra in ((stats.mean, []), (stats.relative_reduction, [base])):
        small = stats.bootstrap_interval([three, *extra], statistic)
        large = stats.bootstrap_interval([twelve, *extra], statistic)
        for ci in (small, large):
            assert ci.low <= ci.estimate <= ci.high
            assert ci.low < ci.high
        assert small.estimate == pytest.approx(large.estimate)
        assert large.high - large.low < 0.8 * (small.high - small.low)


def test_interval_needs_two_seeds_per_method():
    ci = stats.bootstrap_interval([np.array([0.7])], stats.mean)
    assert ci.estimate == pytest.approx(0.7) and np.isnan(ci.low) and np.isnan(ci.high)
    assert np.isnan(stats.bootstrap_interval([np.array([])], stats.mean).estimate)


def test_intervals_are_deterministic():
    x, base = np.array([3000.0, 4000, 7000]), np.array([5000.0, 6000, 9000])
    first = stats.bootstrap_interval([x, base], stats.relative_reduction)
    assert stats.bootstrap_interval([x, base], stats.relative_reduction) == first
    runs = [make_run("scr", s, SCR_SR) for s in range(3)]
    runs += [make_run("mcb_k2", s, K2_SR[s:] + (1.0,) * s, budget=2) for s in range(3)]
    assert steps_intervals_table(runs).to_markdown() == steps_intervals_table(runs).to_markdown()


def test_probability_of_improvement():
    assert stats.prob_greater(np.array([5.0, 6.0]), np.array([1.0, 2.0, 3.0])) == 1.0
    same = np.array([1.0, 2.0, 3.0])
    assert stats.prob_greater(same, same) == 0.5
    assert stats.prob_greater(np.array([1.0, 3.0]), np.array([2.0])) == 0.5
    assert stats.prob_greater(np.array([2.0]), np.array([1.0, 2.0])) == 0.75  # a tie counts 1/2
    batched = stats.prob_greater(np.array([[5.0, 6.0], [0.0, 1.0]]), np.array([[1.0], [1.0]]))
    assert batched.tolist() == [1.0, 0.25]


def test_comparison_when_every_mcb_seed_beats_every_scr_seed():
    runs = [make_run("scr", s, SCR_SR) for s in range(3)]
    runs += [make_run("mcb_k2", s, K2_SR, budget=2) for s in range(3)]
    samples = stats.Samples.of(runs, TRAIN)
    for measure in stats.MEASURES:
        c = samples.comparison(measure, "MCB-K2", "SCR")
        assert (c.improvement.estimate, c.improvement.low, c.improvement.high) == (1.0, 1.0, 1.0)
        assert c.effect.estimate > 0
    steps50 = samples.comparison(stats.STEPS_MEASURES[0], "MCB-K2", "SCR")
    assert steps50.effect.estimate == pytest.approx(1 - 2000 / 4000)
    same = samples.comparison(stats.FINAL_SR, "SCR", "SCR")
    assert same.improvement.estimate == 0.5 and same.effect.estimate == 0


def test_never_reaching_a_threshold_is_censored_at_length_plus_interval():
    runs = [make_run("scr", 0, SCR_SR), make_run("scr", 1, (0.1,) * 10)]
    samples = stats.Samples.of(runs, TRAIN)
    est = samples.estimate(stats.STEPS_MEASURES[2], "SCR")  # 80 %
    assert samples.values["SCR", "steps_80"].tolist() == [7000.0, 11000.0]
    assert (est.runs, est.censored, est.value.estimate) == (2, 1, 9000.0)


def test_early_auc_is_the_mean_sr_over_the_first_40_percent_of_the_shortest_run():
    long = make_run("scr", 0, SCR_SR)  # 10 evaluations: 1000 .. 10000
    short = make_run("scr", 1, SCR_SR[:5])  # 5 evaluations: 1000 .. 5000
    assert stats.Samples.of([long], TRAIN).horizon == 10000  # early window: (0, 4000]
    assert stats.Samples.of([long], TRAIN).values["SCR", "early_auc"] == pytest.approx(
        [np.mean(SCR_SR[:4])]
    )
    both = stats.Samples.of([long, short], TRAIN)
    assert both.horizon == 5000  # early window (0, 2000]: 40 % of the shortest, for every run
    assert both.values["SCR", "early_auc"] == pytest.approx([0.15, 0.15])


def test_runs_are_read_at_the_common_horizon_of_the_shortest():
    long = make_run("scr", 0, (0.0, 0.2, 0.4, 0.6, 0.6, 0.9, 0.9, 0.9))  # 80 % at 6000
    short = make_run("scr", 1, (0.0, 0.2, 0.9, 0.5))  # 80 % at 3000, ends at 4000
    alone = stats.Samples.of([long], TRAIN)
    assert alone.horizon == 8000 and alone.values["SCR", "steps_80"].tolist() == [6000.0]
    both = stats.Samples.of([long, short], TRAIN)
    assert both.horizon == 4000
    assert both.values["SCR", "final_sr"].tolist() == [0.6, 0.5]  # SR at step 4000
    # both runs' first crossing of 80 % is known, so the threshold reads past H
    assert both.threshold_horizons["steps_80"] == 8000
    assert both.values["SCR", "steps_80"].tolist() == [6000.0, 3000.0]
    assert both.censored["SCR", "steps_80"] == 0


def test_a_short_run_that_never_reaches_a_threshold_caps_its_horizon():
    long = make_run("scr", 0, (0.0, 0.2, 0.4, 0.6, 0.6, 0.9, 0.9, 0.9))  # 80 % at 6000
    short = make_run("scr", 1, (0.0, 0.2, 0.3, 0.5))  # never 80 %, ends at 4000
    both = stats.Samples.of([long, short], TRAIN)
    assert stats.threshold_horizon([long, short], TRAIN, 0.8) == 4000
    assert both.values["SCR", "steps_80"].tolist() == [5000.0, 5000.0]  # both censored at 4000
    assert both.censored["SCR", "steps_80"] == 2
    assert both.values["SCR", "steps_50"].tolist() == [4000.0, 4000.0]  # 50 %: both reach it
    assert both.threshold_horizons["steps_50"] == 8000


def test_a_continued_run_resolves_its_own_censoring_only():
    """Runs censored at 4000 continued to 8000: one arrives, one does not; the run that
    reached 80 % by 4000 and stopped there is read as before."""
    arrives = make_run("scr", 0, (0.0, 0.2, 0.4, 0.6, 0.7, 0.9, 0.9, 0.9))  # 80 % at 6000
    never = make_run("scr", 1, (0.0, 0.2, 0.4, 0.6, 0.7, 0.7, 0.7, 0.7))
    early = make_run("scr", 2, (0.0, 0.2, 0.9, 0.9))  # 80 % at 3000, ends at 4000
    samples = stats.Samples.of([arrives, never, early], TRAIN)
    assert samples.horizon == 4000 and samples.threshold_horizons["steps_80"] == 8000
    assert samples.values["SCR", "steps_80"].tolist() == [6000.0, 9000.0, 3000.0]
    assert samples.censored["SCR", "steps_80"] == 1
    assert samples.values["SCR", "final_sr"].tolist() == [0.6, 0.6, 0.9]  # still at H
    note = steps_intervals_table([arrives, never, early]).notes
    assert f"H: {TRAIN} 4,000 (H_t: 50 % SR 8,000; 70 % SR 8,000; 80 % SR 8,000)." in note


def test_late_window_sr_is_the_mean_over_the_last_tenth_of_the_common_horizon():
    sr = (0.1, 0.2, 0.3, 0.5, 0.6, 0.7, 0.8, 0.2, 0.9, 0.7)  # 1000 .. 10000
    samples = stats.Samples.of([make_run("scr", 0, sr)], TRAIN)
    assert samples.values["SCR", "late_sr"] == pytest.approx([0.8])  # steps 9000 and 10000
    short = stats.Samples.of([make_run("scr", 0, sr), make_run("scr", 1, sr[:8])], TRAIN)
    assert short.horizon == 8000  # window [7200, 8000]: the evaluation at 8000 alone
    assert short.values["SCR", "late_sr"] == pytest.approx([0.2, 0.2])
    assert short.values["SCR", "final_sr"] == pytest.approx([0.2, 0.2])


def test_paired_comparison_takes_the_shared_seeds_and_resamples_them_as_pairs():
    finals = (0.3, 0.8, 0.4, 0.7, 0.5, 0.6)  # SCR's final SR by seed: a wide spread
    runs = [make_run("scr", s, (0.1,) * 9 + (f,)) for s, f in enumerate(finals)]
    # MCB-K2 ends 5 pp above SCR on every seed it shares with it; seed 9 has no SCR run
    runs += [make_run("mcb_k2", s, (0.1,) * 9 + (finals[s] + 0.05,), budget=2) for s in range(5)]
    runs.append(make_run("mcb_k2", 9, (0.1,) * 9 + (0.0,), budget=2))
    samples = stats.Samples.of(runs, TRAIN)
    assert samples.by_seed("MCB-K2", stats.FINAL_SR)[9] == 0.0
    c = samples.paired(stats.FINAL_SR, "MCB-K2", "SCR")
    assert (c.pairs, c.correlation) == (5, pytest.approx(1.0))
    assert c.paired.estimate == pytest.approx(0.05) == c.unpaired.estimate
    assert c.paired.low == pytest.approx(0.05) and c.paired.high == pytest.approx(0.05)
    assert c.unpaired.low < 0 < c.unpaired.high  # the seed spread hides it without pairing
    unshared = stats.Samples.of([runs[0], runs[-1]], TRAIN)
    assert unshared.paired(stats.FINAL_SR, "MCB-K2", "SCR") is None
    table = paired_table(runs)
    row = next(r for r in table.rows if r[2] == stats.FINAL_SR.label)
    assert row[:5] == ("MCB-K2", TRAIN, "final SR", "pp", 5)
    assert row[7].estimate == pytest.approx(5.0)


def test_a_censored_run_counts_as_its_next_evaluation_after_the_horizon():
    """H_t = 3000 from a run evaluated every 1000; a run evaluated every 2000 that has not
    reached 80 % by then could still reach it at 4000, its next evaluation."""
    short = make_run("scr", 0, (0.1, 0.2, 0.3))  # never 80 %, ends at 3000
    coarse = make_run("scr", 1, (0.2, 0.9, 0.9), every=2000)  # 80 % at 4000
    samples = stats.Samples.of([short, coarse], TRAIN)
    assert samples.threshold_horizons["steps_80"] == 3000
    assert samples.values["SCR", "steps_80"].tolist() == [4000.0, 4000.0]
    assert samples.censored["SCR", "steps_80"] == 2
