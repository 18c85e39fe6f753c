"""Tests for mcb_maniskill.report.page: cross-condition tables and refreshing a page."""

from __future__ import annotations

from pathlib import Path

import pytest
from test_report import ROOT, TRAIN, UNSEEN, write_run

from mcb_maniskill import report
from mcb_maniskill.report.page import (
    ablation_table,
    mechanism_table,
    overview_table,
    refresh_page,
    robots_table,
)
from mcb_maniskill.report.relabel import relabel_runs

ROBOT_LINE = "robot: go2\n"


@pytest.fixture()
def sweep(tmp_path: Path) -> Path:
    """SCR and MCB-K2 (2 seeds each) for the default robot, SCR (1 seed) for go2."""
    root = tmp_path / "runs"
    for seed in (0, 1):
        write_run(root / f"scr{seed}", "scr", seed, 1, None, (0.1, 0.3, 0.5, 0.7, 0.9))
        write_run(root / f"k2{seed}", "mcb_k2", seed, 2, None, (0.2, 0.5, 0.7, 0.8, 0.9))
    write_run(root / "go2_scr0", "scr", 0, 1, None, (0.1, 0.2, 0.3, 0.4, 0.6))
    with (root / "go2_scr0" / "config.yaml").open("a") as f:
        f.write(ROBOT_LINE)
    return root


def test_overview_rows_per_condition_method_and_family(sweep):
    conditions = report.load_conditions(sweep)
    assert [c.name for c in conditions] == [f"{TRAIN}_slide", f"{TRAIN}_slide_robot=go2"]
    table = overview_table(conditions)
    keys = [(row[0], row[1], row[2]) for row in table.rows]
    assert keys == [
        (f"{TRAIN}_slide", "SCR", f"training ({TRAIN})"),
        (f"{TRAIN}_slide", "SCR", f"unseen ({UNSEEN})"),
        (f"{TRAIN}_slide", "MCB-K2", f"training ({TRAIN})"),
        (f"{TRAIN}_slide", "MCB-K2", f"unseen ({UNSEEN})"),
        (f"{TRAIN}_slide_robot=go2", "SCR", f"training ({TRAIN})"),
        (f"{TRAIN}_slide_robot=go2", "SCR", f"unseen ({UNSEEN})"),
    ]
    go2 = table.rows[4]
    assert go2[3] == 1  # runs
    steps_50, steps_70, steps_80 = go2[5:8]
    assert steps_50.estimate == 5000  # reached at the last evaluation, H = 5000
    assert steps_70.estimate == steps_80.estimate == 6000  # never: censored at H + interval
    assert go2[8] == "0 / 1 / 1"
    assert go2[9].estimate == pytest.approx(0.6)  # final SR


def test_robots_table_keeps_settings_run_with_several_robots(sweep, tmp_path):
    conditions = report.load_conditions(sweep)
    table = robots_table(conditions)
    assert {(row[0], row[1]) for row in table.rows} == {
        (f"{TRAIN}_slide", "turtlebot2"),
        (f"{TRAIN}_slide_robot=go2", "go2"),
    }
    assert table.columns[1].key == "robot"
    hard = tmp_path / "hard"
    write_run(hard, "scr", 0, 1, None, (0.1, 0.3, 0.5, 0.7, 0.9), env_id="MCBNavHard-v0")
    with_hard = report.load_conditions(sweep.parent)  # the hard pair has one robot only
    assert len(with_hard) == 3
    assert {row[0] for row in robots_table(with_hard).rows} == {c.name for c in conditions}


def test_mechanism_table_names_the_condition_of_each_row(sweep):
    rows = mechanism_table(report.load_conditions(sweep)).rows
    assert [(r[0], r[2]) for r in rows] == [
        (f"{TRAIN}_slide", 1),
        (f"{TRAIN}_slide", 2),
        (f"{TRAIN}_slide_robot=go2", 1),
    ]


def test_ablation_table_ranks_conditions_by_early_auc_gain(sweep):
    for seed in (0, 1):  # under stall, MCB-K2 starts faster than the shared SCR runs
        sr = (0.4, 0.8, 0.8, 0.8, 0.9)
        write_run(sweep / f"stall_k2{seed}", "mcb_k2", seed, 2, None, sr, contact_model="stall")
    short = sweep / "stall_k5"  # a shorter ablation run: 3,000 steps
    write_run(short, "custom", 0, 5, None, (0.0,) * 5, contact_model="stall", total_steps=3000)
    lines = (short / "eval.csv").read_text().splitlines()
    (short / "eval.csv").write_text("\n".join(lines[:7]) + "\n")
    rows = ablation_table(report.load_conditions(sweep)).rows
    assert [r[0] for r in rows] == [f"{TRAIN}_stall", f"{TRAIN}_slide"]  # go2 has no MCB-K2
    stall, slide = rows
    assert slide[1] == 2 and slide[2] == 5000
    assert slide[3].estimate == pytest.approx(15.0)  # (0.35 - 0.20) over evaluations <= 2000
    assert stall[3].estimate == pytest.approx(40.0)  # H = 5000: the short K = 5 run takes no part
    assert stall[4].estimate == 1.0  # P(higher): every stall seed is above every SCR seed


def test_refresh_page_replaces_only_the_marked_blocks(tmp_path):
    page = tmp_path / "page.md"
    page.write_text(
        "intro\n<!-- report:claims -->\nold table\n<!-- /report:claims -->\nprose stays\n"
    )
    assert refresh_page(page, {"claims": "| new |", "overview": "unused"}) == ["claims"]
    assert page.read_text() == (
        "intro\n<!-- report:claims -->\n| new |\n<!-- /report:claims -->\nprose stays\n"
    )
    page.write_text("<!-- report:no_such -->\n<!-- /report:no_such -->\n")
    with pytest.raises(report.ReportError, match="unknown generated blocks .'no_such'."):
        refresh_page(page, {"claims": ""})
    # a mistyped closing marker must not swallow the prose up to the next block's end
    broken = (
        "<!-- report:claims -->\nold\n<!-- /report:claim -->\nprose\n"
        "<!-- report:overview -->\nold\n<!-- /report:overview -->\n"
    )
    page.write_text(broken)
    with pytest.raises(report.ReportError, match="2 report markers are not a matched"):
        refresh_page(page, {"claims": "new", "overview": "new"})
    assert page.read_text() == broken
    with pytest.raises(report.ReportError, match="does not exist"):
        refresh_page(tmp_path / "missing.md", {})


def test_report_sweep_refreshes_a_page_with_links_relative_to_it(sweep, tmp_path):
    docs = tmp_path / "docs"
    docs.mkdir()
    page = docs / "results.md"
    blocks = ("claims", "conditions", "overview", "robots", "mechanism")
    page.write_text("".join(f"<!-- report:{b} -->\n<!-- /report:{b} -->\n" for b in blocks))
    report.report_sweep(sweep, docs / "report", page)
    text = page.read_text()
    assert f"[{TRAIN}_slide](report/{TRAIN}_slide/report.md)" in text
    assert "| go2 |" in text
    assert "Every condition" not in text  # tables only, without their titles
    assert text.count("| Condition |") == 4  # conditions, overview, robots, mechanism


def test_committed_results_page_is_what_the_committed_summaries_give(tmp_path):
    """docs/results.md's generated blocks are up to date with docs/results/runs."""
    committed = (ROOT / "docs" / "results.md").read_text()
    page = tmp_path / "docs" / "results.md"
    page.parent.mkdir()
    page.write_text(committed)
    runs = ROOT / "docs" / "results" / "runs"
    report.report_sweep(runs, tmp_path / "docs" / "results" / "report", page)
    assert page.read_text() == committed, (
        "stale: python scripts/report.py docs/results/runs --out docs/results/report "
        "--page docs/results.md"
    )


def _tables(root: Path) -> list[Path]:
    return sorted(p.relative_to(root) for p in root.rglob("*") if p.suffix in {".md", ".csv"})


def _assert_same_tables(committed: Path, fresh: Path, how: str) -> None:
    """Every .md and .csv of a committed report equals the one just regenerated."""
    assert _tables(committed) == _tables(fresh)
    for name in _tables(committed):
        assert (fresh / name).read_text() == (committed / name).read_text(), f"stale {name}: {how}"


def test_committed_long_runs_report_is_what_its_summaries_give(tmp_path, monkeypatch):
    """docs/results/long_runs/report's tables are up to date with the summaries beside it."""
    monkeypatch.chdir(ROOT)  # the report names its runs' directory as given
    long_runs = Path("docs", "results", "long_runs")
    report.report_sweep(long_runs / "hard_v3_80k", tmp_path)
    _assert_same_tables(
        ROOT / long_runs / "report",
        tmp_path,
        "python scripts/report.py docs/results/long_runs/hard_v3_80k "
        "--out docs/results/long_runs/report",
    )


def test_committed_v5_long_report_is_what_its_summaries_give(tmp_path, monkeypatch):
    """docs/results/long_runs/hard_v5_report's tables are up to date with the v5 summaries,
    each run at its longest (the relabel_runs.py --longest copy the page's commands make)."""
    results = ROOT / "docs" / "results"
    sources = [
        *sorted((results / "runs" / "hard_v5").iterdir()),
        *sorted((results / "long_runs" / "hard_v5_60k").iterdir()),
        *sorted((results / "long_runs" / "hard_v5_100k").iterdir()),
    ]
    monkeypatch.chdir(tmp_path)  # the report names its runs' directory as given
    copies = Path("runs", "side", "long")
    relabel_runs(sources, copies, longest=True)
    report.report_sweep(copies, tmp_path / "out")
    _assert_same_tables(
        results / "long_runs" / "hard_v5_report",
        tmp_path / "out",
        "see the v5 side commands at the end of docs/results.md",
    )
