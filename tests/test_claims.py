"""Tests for mcb_maniskill.report.claims: the decision rule and the claims of a condition."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest
from test_report import make_run

from mcb_maniskill import report
from mcb_maniskill.report.claims import (
    INCONCLUSIVE,
    MIN_SEEDS_FOR_VERDICT,
    NOT_REPRODUCED,
    REPRODUCED,
    verdict,
)
from mcb_maniskill.report.stats import Interval


def ramp(start: int, final: float) -> tuple[float, ...]:
    """SR over 10 evaluations (steps 1000 .. 10000): 0 until ``start``, then +0.2 each, capped."""
    return tuple(float(np.clip(0.2 * (k - start), 0.0, final)) for k in range(1, 11))


def rows_of(runs: list[report.Run]) -> dict[str, report.ClaimRow]:
    return {r.claim: r for r in report.evaluate_claims(report.group_conditions(runs))}


K2_50 = (
    "MCB-K2 reaches 50% SR in fewer steps than SCR, training family (reduction of mean steps, %)"
)
K2_80 = K2_50.replace("50%", "80%")
K2_FINAL = "MCB-K2 ends with a higher SR than SCR, training family (final SR, pp)"


def scr(seeds: int = 6) -> list[report.Run]:
    return [make_run("scr", s, ramp(3 + s % 2, 0.8)) for s in range(seeds)]


@pytest.mark.parametrize(
    "effect, claimed, expected",
    [
        (Interval(0.5, 0.4, 0.6), 0.367, REPRODUCED),
        (Interval(0.3, 0.1, 0.4), 0.367, REPRODUCED),  # on the paper's side, holds its size
        (Interval(0.15, 0.05, 0.3), 0.367, NOT_REPRODUCED),  # smaller than the paper's size
        (Interval(-0.2, -0.3, -0.1), 0.0, NOT_REPRODUCED),  # the other side
        (Interval(0.0, 0.0, 0.0), 0.0, NOT_REPRODUCED),  # no effect at all
        (Interval(0.1, -0.1, 0.5), 0.367, INCONCLUSIVE),
        (Interval(0.1, 0.0, 0.5), 0.0, INCONCLUSIVE),  # the interval touches no effect
        (Interval(0.4, math.nan, math.nan), 0.367, INCONCLUSIVE),  # one seed: no interval
    ],
)
def test_decision_rule(effect, claimed, expected):
    assert verdict(effect, claimed, seeds=10) == expected


@pytest.mark.parametrize(
    "effect, claimed",
    [(Interval(0.5, 0.4, 0.6), 0.367), (Interval(0.0, 0.0, 0.0), 0.0)],
)
def test_few_seeds_or_a_censored_run_give_no_verdict(effect, claimed):
    decided = verdict(effect, claimed, seeds=MIN_SEEDS_FOR_VERDICT)
    assert decided in (REPRODUCED, NOT_REPRODUCED)
    assert verdict(effect, claimed, seeds=MIN_SEEDS_FOR_VERDICT - 1) == INCONCLUSIVE
    assert verdict(effect, claimed, seeds=10, censored=1) == INCONCLUSIVE


def test_clearly_reproduced_claims():
    runs = scr()
    for s in range(6):
        runs.append(make_run("mcb_k2", s, ramp(s % 2, 1.0), budget=2))
        runs.append(make_run("mcb_k2_pf3", s, ramp(s % 2, 1.0), budget=2, tau=3.0))
        runs.append(make_run("custom", s, ramp(4, 0.5 + 0.01 * s), budget=50))
        runs.append(make_run("custom", s, ramp(1, 0.94), budget=50, tau=3.0, stored_ratio=0.005))
    rows = rows_of(runs)
    assert rows[K2_50].verdict == REPRODUCED
    assert rows[K2_50].ours == pytest.approx(100 * (1 - 3500 / 6500))
    assert rows[K2_50].ci_low <= rows[K2_50].ours <= rows[K2_50].ci_high
    assert rows[K2_50].paper == "≥ 36.7"
    assert rows[K2_FINAL].verdict == REPRODUCED and rows[K2_FINAL].ours == pytest.approx(20.0)
    expected = {
        "MCB-K2-PF3 reaches 80% SR in fewer steps than SCR, training family "
        "(reduction of mean steps, %)",
        "MCB-K2 ends with a higher SR than MCB-K50, training family (pp)",
        "MCB-K50 ends with a lower SR than SCR, training family (SCR minus it, pp)",
        "PF3 narrows the final-SR range over K = 2, 50, training family "
        "(range without minus with the filter, pp)",
        "MCB-K50-PF3 stores under 1 % collision transitions (stored collision ratio, %)",
    }
    assert expected <= set(rows)
    assert {rows[c].verdict for c in expected} == {REPRODUCED}
    stored = rows["MCB-K50-PF3 stores under 1 % collision transitions (stored collision ratio, %)"]
    assert (stored.ours, stored.ci_low, stored.ci_high) == (0.5, 0.5, 0.5)
    assert {r.condition for r in rows.values()} == {"MCBNav-v0_slide"}


def test_clearly_not_reproduced_claims():
    runs = scr() + [make_run("mcb_k2", s, ramp(3 + s % 2, 0.8), budget=2) for s in range(6)]
    for seed, ratio in enumerate((0.03, 0.02, 0.025)):
        runs.append(make_run("custom", seed, ramp(1, 0.9), budget=50, tau=3.0, stored_ratio=ratio))
    rows = rows_of(runs)
    assert (rows[K2_50].ours, rows[K2_50].censored, rows[K2_50].verdict) == (0.0, 0, NOT_REPRODUCED)
    assert (rows[K2_FINAL].ours, rows[K2_FINAL].verdict) == (0.0, NOT_REPRODUCED)
    stored = rows["MCB-K50-PF3 stores under 1 % collision transitions (stored collision ratio, %)"]
    assert stored.ours == pytest.approx(2.5) and stored.verdict == NOT_REPRODUCED
    assert stored.seeds == 3


def test_inconclusive_claim():
    runs = scr(4) + [make_run("mcb_k2", s, ramp(6 * (s % 2), 0.8), budget=2) for s in range(4)]
    row = rows_of(runs)[K2_50]
    assert row.ci_low <= 0 < 36.7 <= row.ci_high
    assert row.verdict == INCONCLUSIVE


def test_claims_without_their_runs_are_left_out():
    runs = scr(3) + [make_run("mcb_k2", s, ramp(s % 2, 1.0), budget=2) for s in range(3)]
    rows = rows_of(runs)
    assert len(rows) == 3 + 1  # three thresholds and the final SR, in the training family only
    assert all(r.claim.startswith("MCB-K2 ") for r in rows.values())
    assert rows_of(scr(3)) == {}


def test_claims_with_censored_runs_are_inconclusive(tmp_path):
    """Neither method reaches 80 % (every seed censored at the same step: interval [0, 0]), or
    SCR only never does (the reduction is a lower bound): no verdict either way."""
    runs = scr() + [make_run("mcb_k2", s, ramp(3 + s % 2, 0.8), budget=2) for s in range(6)]
    row = rows_of(runs)[K2_50]
    assert (row.censored, row.verdict) == (0, NOT_REPRODUCED)  # measured: no effect
    capped = [make_run("scr", s, ramp(3 + s % 2, 0.6)) for s in range(6)]
    both = capped + [make_run("mcb_k2", s, ramp(3 + s % 2, 0.6), budget=2) for s in range(6)]
    row = rows_of(both)[K2_80]
    assert (row.ours, row.ci_low, row.ci_high) == (0.0, 0.0, 0.0)
    assert (row.censored, row.verdict) == (12, INCONCLUSIVE)
    one_side = capped + [make_run("mcb_k2", s, ramp(s % 2, 1.0), budget=2) for s in range(6)]
    row = rows_of(one_side)[K2_80]
    assert row.ci_low > 0 and (row.censored, row.verdict) == (6, INCONCLUSIVE)
    report.write_claims(report.evaluate_claims(report.group_conditions(one_side)), tmp_path)
    with (tmp_path / "claims.csv").open(newline="") as f:
        censored = {r["claim"]: r["censored"] for r in csv.DictReader(f)}
    assert censored[K2_80] == "6" and censored[K2_50] == "0"
    assert "| censored |" in (tmp_path / "claims.md").read_text()


def test_fewer_than_three_seeds_per_method_give_no_verdict(tmp_path):
    def runs(seeds: int) -> list[report.Run]:
        mcb = [make_run("mcb_k2", s, ramp(s % 2, 1.0), budget=2) for s in range(seeds)]
        return scr(seeds) + mcb

    assert rows_of(runs(MIN_SEEDS_FOR_VERDICT))[K2_FINAL].verdict == REPRODUCED
    two = rows_of(runs(2))
    assert two[K2_FINAL].ci_low > 0  # a clear interval, but of two seeds
    assert {r.verdict for r in two.values()} == {INCONCLUSIVE}
    assert {r.seeds for r in two.values()} == {2}
    report.write_claims(list(two.values()), tmp_path)
    text = (tmp_path / "claims.md").read_text()
    assert f"fewer than {MIN_SEEDS_FOR_VERDICT} seeds" in text and "undercovers" in text


def test_claims_read_the_runs_compared_at_their_common_horizon():
    """SCR runs 10 evaluations, MCB-K2 6 (H = 6000), MCB-K50 3: each claim reads its own runs
    at the shortest of them, so the short K = 50 runs leave the MCB-K2 claims alone. Steps to a
    threshold read past H where every run's crossing is known."""
    scr_runs = [make_run("scr", s, ramp(2 + s, 1.0)) for s in range(3)]  # 80 % at 6000, 7000, 8000
    mcb = [make_run("mcb_k2", s, ramp(0, 1.0)[:6], budget=2) for s in range(3)]
    k50 = [make_run("custom", s, ramp(0, 0.4)[:3], budget=50) for s in range(3)]
    rows = rows_of(scr_runs + mcb + k50)
    final = rows[K2_FINAL]  # SCR's SR at step 6000: 0.8, 0.6, 0.4, not its final 1.0
    assert final.ours == pytest.approx(100 * (1.0 - 0.6))
    steps = rows[K2_80]  # every run reaches 80 %: SCR's crossings at 7000 and 8000 count
    assert steps.ours == pytest.approx(100 * (1 - 4000 / np.mean([6000, 7000, 8000])))
    assert steps.censored == 0
    cut = [make_run("scr", s, ramp(2 + s, 1.0)[:6]) for s in range(3)]  # SCR ends at 6000 too
    steps = rows_of(cut + mcb)[K2_80]  # SCR's crossings at 7000 and 8000: censored at 6000
    assert steps.ours == pytest.approx(100 * (1 - 4000 / np.mean([6000, 7000, 7000])))
    assert (steps.censored, steps.verdict) == (2, INCONCLUSIVE)
    k50_row = rows["MCB-K50 ends with a lower SR than SCR, training family (SCR minus it, pp)"]
    assert k50_row.ours == pytest.approx(100 * (0.2 / 3 - 0.4))  # SCR at H = 3000: 0.2, 0, 0


def test_the_filter_range_leaves_out_a_budget_with_too_few_seeds():
    """A one-seed MCB-K10-PF3 run (kept for its replay statistics) does not enter the range
    over K while K = 2 and 50 have enough seeds on both sides; where fewer than two K have
    enough, every K enters and the claim has no verdict."""
    runs = scr()
    for s in range(3):
        for k, final in ((2, 0.9), (50, 0.5)):
            runs.append(make_run("custom", s, ramp(1, final), budget=k))
            runs.append(make_run("custom", s, ramp(1, 0.9), budget=k, tau=3.0))
    runs += [make_run("custom", s, ramp(1, 0.6), budget=10) for s in range(3)]
    runs.append(make_run("custom", 0, ramp(1, 0.1), budget=10, tau=3.0))
    claim = (
        "PF3 narrows the final-SR range over K = {}, training family "
        "(range without minus with the filter, pp)"
    )
    rows = rows_of(runs)
    assert rows[claim.format("2, 50")].verdict == REPRODUCED
    assert rows[claim.format("2, 50")].ours == pytest.approx(40.0)
    assert not any(c.startswith("PF3 narrows") and "10" in c for c in rows)
    one_seed = [r for r in runs if r.seed == 0]
    row = rows_of(one_seed)[claim.format("2, 10, 50")]
    assert row.seeds == 1 and row.verdict == INCONCLUSIVE
    only_k2 = [r for r in runs if r.seed == 0 or r.budget == 2]  # one K with enough seeds
    assert rows_of(only_k2)[claim.format("2, 10, 50")].seeds == 1
