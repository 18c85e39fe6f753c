"""Tests for mcb_maniskill.report.relabel and scripts/relabel_runs.py on hand-written runs."""

from __future__ import annotations

import itertools
import runpy
from pathlib import Path

import pytest
import yaml
from test_report import ROOT, write_run

from mcb_maniskill.errors import UserError
from mcb_maniskill.report import load_conditions
from mcb_maniskill.report.relabel import parse_overrides, parse_seeds, relabel_runs

SR = (0.2, 0.4, 0.6, 0.8, 0.9)


@pytest.fixture
def runs(tmp_path):
    """SCR seeds 0-2 and MCB-K2 seeds 0-2 under each contact model."""
    src = tmp_path / "runs"
    for seed in range(3):
        write_run(src / f"scr_s{seed}", "scr", seed, 1, None, SR, contact_model="slide")
        for model in ("slide", "stall"):
            run = src / f"{model}_k2_s{seed}"
            write_run(run, "mcb_k2", seed, 2, None, SR, contact_model=model)
    return src


def test_pooled_copies_join_one_condition_and_keep_the_originals(runs, tmp_path):
    out = tmp_path / "pool"
    relabel_runs(sorted(runs.glob("s*_k2_s*")), out / "a")  # slide and stall: two conditions
    assert len(load_conditions(out)) == 2
    pool = tmp_path / "pool2"
    relabel_runs(sorted(runs.glob("stall_k2_s*")), pool)
    new = relabel_runs(
        sorted(runs.glob("slide_k2_s*")), pool, {"contact_model": "stall"}, seed_offset=1000
    )
    (condition,) = load_conditions(pool)
    assert condition.setting["contact_model"] == "stall"
    assert sorted(r.seed for r in condition.runs) == [0, 1, 2, 1000, 1001, 1002]
    config = yaml.safe_load((new[0] / "config.yaml").read_text())
    assert (config["contact_model"], config["seed"]) == ("stall", 1000)
    assert (new[0] / "eval.csv").read_text() == (runs / "slide_k2_s0" / "eval.csv").read_text()
    assert (new[0] / "replay_stats.json").is_file()
    assert "contact_model: slide" in (runs / "slide_k2_s0" / "config.yaml").read_text()


def test_a_method_relabelled_as_the_baseline(runs, tmp_path):
    out = tmp_path / "contact"
    relabel_runs(sorted(runs.glob("stall_k2_s*")), out)
    relabel_runs(
        sorted(runs.glob("slide_k2_s*")),
        out / "as_scr",
        parse_overrides(["method=scr", "collision_budget=1", "contact_model=stall"]),
    )
    (condition,) = load_conditions(out)
    methods = sorted(r.method for r in condition.runs)
    assert methods == ["MCB-K2"] * 3 + ["SCR"] * 3


def test_seed_list_selects_runs(runs, tmp_path):
    copied = relabel_runs(sorted(runs.glob("scr_s*")), tmp_path / "out", seeds=parse_seeds("0,2"))
    assert sorted(p.name for p in copied) == ["scr_s0", "scr_s2"]
    assert parse_seeds("0-2, 5") == {0, 1, 2, 5}


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (
            lambda src, out: relabel_runs([src / "scr_s0"], out, {"contact_modle": "stall"}),
            "no config field contact_modle",
        ),
        (
            lambda src, out: [relabel_runs([src / "scr_s0"], out) for _ in range(2)],
            "exists already",
        ),
        (lambda src, out: relabel_runs([src / "scr_s0"], out, seeds={7}), "no run matched"),
        (lambda src, out: relabel_runs([src], out), "is not a run summary"),
        (lambda src, out: parse_seeds("0-x"), "bad seed list"),
        (lambda src, out: parse_seeds("5-3"), "bad seed range"),
        (lambda src, out: relabel_runs([src / "scr_s0", src / "scr_s0"], out), "given twice"),
        (
            lambda src, out: relabel_runs([src / "scr_s0", src / "scr_s0"], out, longest=True),
            "given twice",
        ),
        (lambda src, out: parse_overrides(["seed=["]), "not valid YAML"),
        (lambda src, out: parse_overrides(["seed"]), "bad override"),
    ],
    ids=[
        "unknown_field",
        "existing_dest",
        "no_match",
        "not_a_run",
        "bad_seeds",
        "reversed_range",
        "twice",
        "twice_longest",
        "bad_yaml",
        "bad_override",
    ],
)
def test_bad_input_is_refused(runs, tmp_path, call, message):
    with pytest.raises(UserError, match=message):
        call(runs, tmp_path / "out")


def test_bad_run_leaves_no_copy(runs, tmp_path):
    (runs / "broken").mkdir()
    with pytest.raises(UserError, match="broken is not a run summary"):
        relabel_runs([runs / "scr_s0", runs / "broken"], tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_missing_field_gets_a_default_and_bad_seed_is_refused(runs, tmp_path):
    config = runs / "scr_s0" / "config.yaml"
    config.write_text(config.read_text().replace("contact_model: slide\n", ""))
    (new,) = relabel_runs([runs / "scr_s0"], tmp_path / "a", {"contact_model": "stall"})
    assert yaml.safe_load((new / "config.yaml").read_text())["contact_model"] == "stall"
    config.write_text(config.read_text().replace("seed: 0", "seed: null"))
    with pytest.raises(UserError, match="needs an integer seed"):
        relabel_runs([runs / "scr_s0"], tmp_path / "b")


def test_script_takes_several_overrides_after_one_flag(runs, tmp_path, capsys):
    main = runpy.run_path(str(ROOT / "scripts" / "relabel_runs.py"))["main"]
    args = [str(runs / "slide_k2_s1"), "--out", str(tmp_path / "out"), "--set", "seed=5"]
    assert main([*args, "method=scr", "--seed-offset", "10"]) == 0
    assert "1 runs copied" in capsys.readouterr().out
    config = yaml.safe_load((tmp_path / "out" / "slide_k2_s1" / "config.yaml").read_text())
    assert (config["seed"], config["method"]) == (15, "scr")


def _shorter_copy(run: Path, dest: Path, lines: int, **changes: object) -> Path:
    """``run`` as it stood after the first ``lines`` lines of its eval.csv (the header
    included), with config fields changed."""
    dest.mkdir(parents=True)
    rows = (run / "eval.csv").read_text().splitlines(keepends=True)
    (dest / "eval.csv").write_text("".join(rows[:lines]))
    config = yaml.safe_load((run / "config.yaml").read_text()) | changes
    (dest / "config.yaml").write_text(yaml.safe_dump(config))
    return dest


def test_longest_keeps_a_continued_run_at_its_longest(runs, tmp_path):
    long = runs / "scr_s0"
    short = _shorter_copy(long, tmp_path / "a" / "scr_s0", 5, total_steps=2000)
    mid = _shorter_copy(long, tmp_path / "b" / "scr_s0", 7, total_steps=3000, resume=True)
    for i, order in enumerate(itertools.permutations([short, mid, long])):
        out = tmp_path / f"out{i}"
        (new,) = relabel_runs(order, out, {"method": "x"}, seed_offset=10, longest=True)
        assert (new / "eval.csv").read_text() == (long / "eval.csv").read_text()
        config = yaml.safe_load((new / "config.yaml").read_text())
        assert (config["total_steps"], config["seed"], config["method"]) == (5000, 10, "x")
    with pytest.raises(UserError, match="two runs named scr_s0"):
        relabel_runs([short, long], tmp_path / "refused")


def test_longest_of_equal_rows_is_the_one_run_further(runs, tmp_path):
    """A run continued past its last eval has the same rows and more total_steps."""
    long = runs / "scr_s0"
    further = _shorter_copy(long, tmp_path / "a" / "scr_s0", 11, total_steps=5500)
    for i, order in enumerate(([long, further], [further, long])):
        (new,) = relabel_runs(order, tmp_path / f"out{i}", longest=True)
        assert yaml.safe_load((new / "config.yaml").read_text())["total_steps"] == 5500


def test_script_longest_flag(runs, tmp_path, capsys):
    main = runpy.run_path(str(ROOT / "scripts" / "relabel_runs.py"))["main"]
    short = _shorter_copy(runs / "scr_s0", tmp_path / "a" / "scr_s0", 5, total_steps=2000)
    args = [str(short), str(runs / "scr_s0"), "--out", str(tmp_path / "out")]
    assert main([*args, "--longest"]) == 0
    assert "1 runs copied" in capsys.readouterr().out
    assert (tmp_path / "out" / "scr_s0" / "eval.csv").read_text().count("\n") == 11


@pytest.mark.parametrize(
    ("changes", "message"),
    [({"contact_model": "stall"}, "contact_model: slide vs stall"), ({}, "eval.csv rows differ")],
    ids=["setting", "rows"],
)
def test_longest_refuses_two_different_runs(runs, tmp_path, changes, message):
    other = _shorter_copy(runs / "scr_s0", tmp_path / "other" / "scr_s0", 5, **changes)
    if not changes:
        with (other / "eval.csv").open("a") as f:
            f.write("3000,MCBNav-v0,0.1,0.3,90,-0.8\n")
    with pytest.raises(UserError, match=message):
        relabel_runs([runs / "scr_s0", other], tmp_path / "out", longest=True)
    assert not (tmp_path / "out").exists()
