"""Tests for mcb_maniskill.report.claims: the decision rule and the claims of a condition."""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_report import make_run

from mcb_maniskill import report
from mcb_maniskill.report.claims import INCONCLUSIVE, NOT_REPRODUCED, REPRODUCED, verdict
from mcb_maniskill.report.stats import Interval


def ramp(start: int, final: float) -> tuple[float, ...]:
    """SR over 10 evaluations (steps 1000 .. 10000): 0 until ``start``, then +0.2 each, capped."""
    return tuple(float(np.clip(0.2 * (k - start), 0.0, final)) for k in range(1, 11))


def rows_of(runs: list[report.Run]) -> dict[str, report.ClaimRow]:
    return {r.claim: r for r in report.evaluate_claims(report.group_conditions(runs))}


K2_50 = (
    "MCB-K2 reaches 50% SR in fewer steps than SCR, training family (reduction of mean steps, %)"
)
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
    assert verdict(effect, claimed) == expected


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
    runs.append(make_run("custom", 0, ramp(1, 0.9), budget=50, tau=3.0, stored_ratio=0.03))
    runs.append(make_run("custom", 1, ramp(1, 0.9), budget=50, tau=3.0, stored_ratio=0.02))
    rows = rows_of(runs)
    assert (rows[K2_50].ours, rows[K2_50].verdict) == (0.0, NOT_REPRODUCED)
    assert (rows[K2_FINAL].ours, rows[K2_FINAL].verdict) == (0.0, NOT_REPRODUCED)
    stored = rows["MCB-K50-PF3 stores under 1 % collision transitions (stored collision ratio, %)"]
    assert stored.ours == pytest.approx(2.5) and stored.verdict == NOT_REPRODUCED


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
