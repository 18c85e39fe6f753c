"""Tests for mcb_maniskill.report.paper: the filter ablation beside the paper's tables."""

from __future__ import annotations

import dataclasses
import math

import pytest
from test_report import TRAIN, make_run

from mcb_maniskill import report
from mcb_maniskill.report.paper import PAPER, pf3_replay_table, robustness_table


def final(sr: float) -> tuple[float, ...]:
    return (0.1, 0.3, sr)


def rows_by(table, *keys):
    index = [c.key for c in table.columns]
    return {
        tuple(row[index.index(k)] for k in keys): dict(zip(index, row, strict=True))
        for row in table.rows
    }


def test_the_robustness_table_shows_each_k_the_common_k_and_the_paper():
    runs = [make_run("scr", s, final(0.5)) for s in range(2)]
    for s in range(2):
        runs += [make_run("custom", s, final(sr), budget=k) for k, sr in ((2, 0.9), (5, 0.5))]
        runs.append(make_run("custom", s, final(0.6 + 0.1 * s), budget=50))
        runs += [make_run("custom", s, final(0.8), budget=k, tau=3.0) for k in (2, 50)]
    runs.append(make_run("custom", 0, final(0.7), budget=2, tau=7.0))  # one K only: no range
    table = robustness_table(report.group_conditions(runs))
    rows = rows_by(table, "pf_tau_deg")
    assert set(rows) == {("none",), ("3",)}
    none, pf3 = rows["none",], rows["3",]
    assert [c.key for c in table.columns if c.key.startswith("final_sr_k")] == [
        "final_sr_k2",
        "final_sr_k5",
        "final_sr_k50",
    ]
    assert (none["final_sr_k2"], none["final_sr_k50"]) == ("0.900 (2)", "0.650 (2)")
    assert none["sr_range_pct"] == pytest.approx(40.0)  # 0.9 at K = 2 to 0.5 at K = 5
    assert none["common_budgets"] == "2, 50" and none["common_range_pct"] == pytest.approx(25.0)
    assert pf3["final_sr_k5"] == "—" and pf3["sr_range_pct"] == pytest.approx(0.0)
    assert none["paper_range_pct"] == pytest.approx(100 * PAPER.sr_range[None, "training"])
    assert pf3["paper_range_pct"] == pytest.approx(100 * PAPER.sr_range[3.0, "training"])
    assert none["family"] == f"training ({TRAIN})"


def test_settings_without_a_common_k_have_no_common_range():
    runs = [make_run("custom", 0, final(0.5 + 0.1 * i), budget=k) for i, k in enumerate((2, 5))]
    runs += [make_run("custom", 0, final(0.8), budget=k, tau=3.0) for k in (10, 50)]
    for row in rows_by(robustness_table(report.group_conditions(runs)), "pf_tau_deg").values():
        assert row["common_budgets"] == "—" and math.isnan(row["common_range_pct"])


def test_the_pf3_replay_table_pairs_ours_with_the_paper_per_k():
    counters = {"collision_candidates": 300.0, "candidate_ratio": 0.006}
    counters |= {"pf_filtered_ratio": 0.4, "stored_collision_ratio": 0.003}
    runs = []
    for k in (2, 7):
        for s in range(2):
            run = make_run("custom", s, final(0.8), budget=k, tau=3.0)
            replay = counters | {"collision_candidates": 300.0 + 100 * s}
            runs.append(dataclasses.replace(run, replay=replay))
    unfiltered = make_run("custom", 0, final(0.8), budget=2)
    runs.append(dataclasses.replace(unfiltered, replay=counters))  # no filter: not in the table
    rows = rows_by(pf3_replay_table(report.group_conditions(runs)), "collision_budget")
    assert set(rows) == {(2,), (7,)}
    k2, k7 = rows[2,], rows[7,]
    assert k2["runs"] == 2 and k2["collision_candidates"] == pytest.approx(350.0)
    assert k2["pf_filtered_ratio_pct"] == pytest.approx(40.0)
    assert k2["candidate_ratio_pct"] == pytest.approx(0.6)
    assert k2["stored_collision_ratio_pct"] == pytest.approx(0.3)
    assert k2["paper_candidate_ratio_pct"] == pytest.approx(0.44)
    assert k2["paper_pf_filtered_ratio_pct"] == pytest.approx(37.02)
    assert k2["paper_collision_candidates"] == PAPER.replay_pf3[2].collision_candidates
    assert k2["paper_stored_collision_ratio_pct"] == pytest.approx(0.28)
    assert math.isnan(k7["paper_candidate_ratio_pct"])  # the paper has no K = 7
