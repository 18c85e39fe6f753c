"""Tests for mcb_maniskill.report.conditions and the per-condition report layout."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest
from omegaconf import OmegaConf
from test_report import ROOT, STEPS, TRAIN, write_run

from mcb_maniskill import report
from mcb_maniskill.config import TrainConfig
from mcb_maniskill.report.claims import MIN_SEEDS_FOR_VERDICT

CURVE = (0.1, 0.3, 0.5, 0.7, 0.9)
HARD = "MCBNavHard-v0"


def names(conditions: list[report.Condition]) -> dict[str, report.Condition]:
    return {c.name: c for c in conditions}


def members(condition: report.Condition) -> set[tuple[str, int, str]]:
    return {(r.method, r.seed, r.path.parent.name) for r in condition.runs}


@pytest.fixture()
def tree(tmp_path: Path) -> Path:
    """SCR once per pair (older configs: no contact_model), MCB-K2 under both models."""
    for seed in (0, 1):
        write_run(tmp_path / "scr" / f"s{seed}", "scr", seed, 1, None, CURVE)
        for model in ("slide", "stall"):
            run_dir = tmp_path / model / f"s{seed}"
            write_run(run_dir, "mcb_k2", seed, 2, None, CURVE, contact_model=model)
    write_run(tmp_path / "hard_scr" / "s0", "scr", 0, 1, None, CURVE, env_id=HARD)
    write_run(
        tmp_path / "hard_stall" / "s0",
        "mcb_k2",
        0,
        2,
        None,
        CURVE,
        env_id=HARD,
        contact_model="stall",
    )
    return tmp_path


def test_conditions_by_task_pair_and_contact_model_share_scr(tree):
    found = names(report.load_conditions(tree))
    assert list(found) == [f"{TRAIN}_slide", f"{TRAIN}_stall", f"{HARD}_slide", f"{HARD}_stall"]
    slide, stall = found[f"{TRAIN}_slide"], found[f"{TRAIN}_stall"]
    assert members(slide) == {
        ("SCR", 0, "scr"),
        ("SCR", 1, "scr"),
        ("MCB-K2", 0, "slide"),
        ("MCB-K2", 1, "slide"),
    }
    assert slide.setting["contact_model"] == "slide" and not slide.shared  # the default
    assert members(stall) == {
        ("SCR", 0, "scr"),
        ("SCR", 1, "scr"),
        ("MCB-K2", 0, "stall"),
        ("MCB-K2", 1, "stall"),
    }
    assert {r.seed for r in stall.shared} == {0, 1}
    assert members(found[f"{HARD}_stall"]) == {("SCR", 0, "hard_scr"), ("MCB-K2", 0, "hard_stall")}
    assert found[f"{HARD}_stall"].train_env == HARD
    assert members(found[f"{HARD}_slide"]) == {("SCR", 0, "hard_scr")}  # no pair mixes


def test_a_condition_prefers_its_own_scr_run_of_a_seed(tree):
    write_run(tree / "scr_stall" / "s1", "scr", 1, 1, None, CURVE, contact_model="stall")
    found = names(report.load_conditions(tree))
    stall = found[f"{TRAIN}_stall"]
    scr = {(r.seed, r.path.parent.name) for r in stall.runs if r.method == "SCR"}
    assert scr == {(0, "scr"), (1, "scr_stall")}
    assert [r.seed for r in stall.shared] == [0]
    slide_scr = {
        (r.seed, r.path.parent.name) for r in found[f"{TRAIN}_slide"].runs if r.budget == 1
    }
    assert slide_scr == {(0, "scr"), (1, "scr")}


def test_same_method_and_seed_twice_in_a_condition_is_refused(tree):
    write_run(tree / "again" / "s0", "custom", 0, 2, None, CURVE, contact_model="stall")
    with pytest.raises(
        report.ReportError, match=f"MCB-K2 seed 0 is more than one run in {TRAIN}_stall"
    ):
        report.load_conditions(tree)


def test_scr_twice_under_one_contact_model_is_refused(tree):
    write_run(tree / "scr_again" / "s0", "scr", 0, 1, None, CURVE, contact_model="slide")
    with pytest.raises(
        report.ReportError, match=f"SCR seed 0 is more than one run in {TRAIN}_slide"
    ):
        report.load_conditions(tree)


def test_other_differing_settings_name_the_condition(tmp_path):
    write_run(tmp_path / "a", "scr", 0, 1, None, CURVE)
    write_run(tmp_path / "b", "scr", 0, 1, None, CURVE)
    with (tmp_path / "b" / "config.yaml").open("a") as f:
        f.write("num_beams: 72\n")
    assert [c.name for c in report.load_conditions(tmp_path)] == [
        f"{TRAIN}_slide",  # the default num_beams stays unnamed
        f"{TRAIN}_slide_num_beams=72",
    ]
    with pytest.raises(report.ReportError, match="different settings .num_beams: 36, 72"):
        report.load_runs(tmp_path)


def test_committed_run_summary_loads_from_its_three_files(tmp_path):
    run_dir = tmp_path / "runs" / "pilot" / "mcb_k2_stall_s3"
    write_run(run_dir, "mcb_k2", 3, 2, None, CURVE)
    cfg = TrainConfig(
        method="mcb_k2",
        collision_budget=2,
        seed=3,
        contact_model="stall",
        total_steps=STEPS[-1],
        eval_every=STEPS[0],
        eval_env_ids=[TRAIN],
    )
    (run_dir / "config.yaml").write_text(OmegaConf.to_yaml(OmegaConf.structured(cfg)))
    assert sorted(p.name for p in run_dir.iterdir()) == [
        "config.yaml",
        "eval.csv",
        "replay_stats.json",
    ]
    (condition,) = report.load_conditions(tmp_path / "runs")
    (run,) = condition.runs
    assert (run.method, run.seed, run.eval_every, run.replay["stored_collision_ratio"]) == (
        "MCB-K2",
        3,
        STEPS[0],
        pytest.approx(0.008),
    )
    assert condition.name == f"{TRAIN}_stall"
    assert condition.setting["eval_env_ids"] == [TRAIN]


def test_report_of_several_conditions(tmp_path):
    sweep, out = tmp_path / "runs", tmp_path / "out"
    for seed in (0, 1, 2):  # SCR once (slide); MCB-K2 under stall with the same curve
        write_run(sweep / "scr" / f"s{seed}", "scr", seed, 1, None, CURVE, unseen=False)
        write_run(
            sweep / "stall" / f"s{seed}",
            "mcb_k2",
            seed,
            2,
            None,
            CURVE,
            contact_model="stall",
            unseen=False,
        )
    index = report.report_sweep(sweep, out)
    assert index == out / "index.md"
    text = index.read_text()
    for name in (f"{TRAIN}_slide", f"{TRAIN}_stall"):
        assert f"[{name}]({name}/report.md)" in text
        assert (out / name / "report.md").is_file()
        assert (out / name / "steps_intervals.csv").is_file()
    stall_report = (out / f"{TRAIN}_stall" / "report.md").read_text()
    assert "3 K = 1 runs come from another contact model" in stall_report
    assert "measured under their own contact model (slide)" in stall_report
    assert "own contact model" not in (out / f"{TRAIN}_slide" / "report.md").read_text()
    with (out / "claims.csv").open(newline="") as f:
        reader = csv.DictReader(f)
        rows = list(reader)
    assert reader.fieldnames == [
        "claim",
        "condition",
        "paper",
        "ours",
        "ci_low",
        "ci_high",
        "seeds",
        "censored",
        "verdict",
    ]
    assert rows and {r["condition"] for r in rows} == {f"{TRAIN}_stall"}  # slide: SCR only
    assert {(r["seeds"], r["censored"]) for r in rows} == {("3", "0")}
    assert {r["verdict"] for r in rows} == {"not reproduced"}  # the same curves: no effect
    assert "## Decision rule" in (out / "claims.md").read_text()


def test_committed_run_summaries_share_scr_into_the_stall_condition():
    """docs/results/runs: SCR from before contact_model existed (slide), MCB-K2 under stall."""
    conditions = names(report.load_conditions(ROOT / "docs" / "results" / "runs"))
    stall = conditions[f"{TRAIN}_stall"]
    assert stall.shared and {r.method for r in stall.shared} == {"SCR"}
    assert {dict(r.setting)["contact_model"] for r in stall.shared} == {'"slide"'}
    assert {r.method for r in stall.runs} >= {"SCR", "MCB-K2"}
    rows = [
        r for r in report.evaluate_claims(list(conditions.values())) if r.condition == stall.name
    ]
    assert rows
    assert all(r.verdict == "inconclusive" for r in rows if r.seeds < MIN_SEEDS_FOR_VERDICT)
