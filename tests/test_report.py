"""Tests for mcb_maniskill.report and scripts/report.py on hand-written run directories."""

from __future__ import annotations

import csv
import importlib.util
import json
import logging
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pytest

from mcb_maniskill import report
from mcb_maniskill.errors import UserError
from mcb_maniskill.report.runs import Curve

ROOT = Path(__file__).resolve().parents[1]
TRAIN, UNSEEN = "MCBNav-v0", "MCBNavUnseen-v0"
STEPS = (1000, 2000, 3000, 4000, 5000)

# (relative dir, method, seed, K, tau, training-env SR curve); unseen SR = training SR - 0.1
RUNS = [
    ("multirun/2024-01-01/00-00-00/0", "scr", 0, 1, None, (0.1, 0.3, 0.5, 0.7, 0.8)),
    ("multirun/2024-01-01/00-00-00/1", "scr", 1, 1, None, (0.1, 0.4, 0.6, 0.7, 0.9)),
    ("multirun/2024-01-01/00-00-00/2", "scr", 2, 1, None, (0.2, 0.3, 0.4, 0.5, 0.6)),
    ("mcb_k2/s0", "mcb_k2", 0, 2, None, (0.5, 0.7, 0.8, 0.9, 0.9)),
    ("mcb_k2/s1", "mcb_k2", 1, 2, None, (0.3, 0.6, 0.8, 0.8, 1.0)),
    ("mcb_k2/s2", "mcb_k2", 2, 2, None, (0.4, 0.5, 0.7, 0.9, 0.9)),
    ("pf/s0", "mcb_k2_pf3", 0, 2, 3.0, (0.3, 0.5, 0.7, 0.85, 0.9)),
    ("pf/s1", "mcb_k2_pf3", 1, 2, 3.0, (0.3, 0.5, 0.7, 0.85, 0.92)),
    ("custom/k3/s0", "custom", 0, 3, None, (0.2, 0.4, 0.6, 0.8, 0.85)),
    ("custom/k3/s1", "custom", 1, 3, None, (0.2, 0.4, 0.6, 0.7, 0.75)),
    ("custom/k5/s0", "custom", 0, 5, None, (0.1, 0.2, 0.3, 0.5, 0.82)),
    ("custom/k5pf3/s0", "custom", 0, 5, 3.0, (0.2, 0.4, 0.6, 0.8, 0.88)),
]


def write_run(
    run_dir: Path,
    method: str,
    seed: int,
    budget: int,
    tau: float | None,
    sr: tuple[float, ...],
    *,
    hydra_only: bool = False,
    replay: bool = True,
    total_steps: int = STEPS[-1],
    env_id: str = TRAIN,
    contact_model: str | None = None,
    unseen: bool = True,
) -> None:
    """A run directory as the trainer writes it; AV, AEL and ANS follow from seed and SR.
    ``contact_model`` None writes no such line (a config from before the field existed);
    ``unseen`` False evaluates in the training env only."""
    cfg_path = run_dir / (".hydra/config.yaml" if hydra_only else "config.yaml")
    cfg_path.parent.mkdir(parents=True)
    cfg_path.write_text(
        f"method: {method}\nseed: {seed}\ncollision_budget: {budget}\n"
        f"pf_tau_deg: {'null' if tau is None else tau}\nenv_id: {env_id}\n"
        f"total_steps: {total_steps}\neval_every: {STEPS[0]}\n"
        + ("" if contact_model is None else f"contact_model: {contact_model}\n")
    )
    with (run_dir / "eval.csv").open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["step", "env_id", "sr", "av", "ael", "ans"])
        for i, step in enumerate(STEPS):
            envs = ((TRAIN, sr[i], 0.35), (UNSEEN, round(sr[i] - 0.1, 6), 0.3))
            for env_id, env_sr, av in envs[: 2 if unseen else 1]:
                ans = round(2 * env_sr - 1, 6)
                writer.writerow([step, env_id, env_sr, av + 0.01 * seed, 100 - 10 * i + seed, ans])
    if replay:
        stats = {
            "collision_candidates": 100 * budget + seed,
            "candidate_ratio": 0.01 * budget + 0.001 * seed,
            "pf_filtered_ratio": 0.0 if tau is None else 0.5 + 0.01 * seed,
            "stored_collision_ratio": 0.005 + 0.001 * seed,
            "transitions": 5000,
            "stored": 4900,
            "pf_filtered": 0,
            "stored_collisions": 25,
        }
        (run_dir / "replay_stats.json").write_text(json.dumps(stats))


def make_run(
    method: str,
    seed: int,
    sr: Sequence[float],
    *,
    budget: int = 1,
    tau: float | None = None,
    env_id: str = TRAIN,
    contact_model: str = "slide",
    every: int = 1000,
    stored_ratio: float = 0.005,
) -> report.Run:
    """A run in memory: SR ``sr`` at steps ``every, 2 * every, ...`` in the training env."""
    steps = np.arange(1, len(sr) + 1) * every
    metrics = {m: np.zeros(len(sr)) for m in ("av", "ael", "ans")}
    curve = Curve(steps, {"sr": np.asarray(sr, dtype=float), **metrics})
    setting = (("contact_model", json.dumps(contact_model)), ("env_id", json.dumps(env_id)))
    return report.Run(
        path=Path(f"{method}/{contact_model}/{seed}"),
        method=report.method_label(method, budget, tau),
        seed=seed,
        budget=budget,
        tau=tau,
        eval_every=every,
        curves={TRAIN: curve},
        replay={"stored_collision_ratio": stored_ratio},
        setting=setting,
    )


@pytest.fixture(scope="module")
def sweep(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("sweep")
    for rel, *spec in RUNS:
        write_run(root / rel, *spec)
    # Hydra-only config and no replay statistics: only a single K for tau = 0.5
    sr = (0.1, 0.2, 0.3, 0.4, 0.5)
    write_run(root / "custom/k10pf05/s0", "custom", 0, 10, 0.5, sr, hydra_only=True, replay=False)
    return root


@pytest.fixture(scope="module")
def runs(sweep: Path) -> list[report.Run]:
    return report.load_runs(sweep)


@pytest.fixture(scope="module")
def out_dir(runs: list[report.Run], tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("report")
    report.write_report(runs, out)
    return out


def by_key(rows, *fields):
    return {tuple(getattr(r, f) for f in fields): r for r in rows}


def test_method_labels(caplog):
    assert report.method_label("scr", 1, None) == "SCR"
    assert report.method_label("mcb_k2_pf3", 2, 3.0) == "MCB-K2-PF3"
    assert report.method_label("custom", 5, 2.0) == "MCB-K5-PF2"
    assert report.method_label("custom", 2, 0.5) == "MCB-K2-PF0.5"
    assert report.method_label("custom", 1, None) == "SCR"
    assert "mcb_k2 ran with K=5" not in caplog.text
    assert report.method_label("mcb_k2", 5, None) == "MCB-K2"
    assert "mcb_k2 ran with K=5" in caplog.text


def test_unfinished_run_is_skipped_with_a_warning(tmp_path, caplog):
    """Still running: fewer evaluations than total_steps / eval_every (and no replay_stats.json
    yet), or its last evaluation written for one env but not the other."""
    curve = (0.1, 0.2, 0.3, 0.4, 0.5)
    write_run(tmp_path / "done", "scr", 0, 1, None, curve)
    write_run(tmp_path / "running", "scr", 1, 1, None, curve, total_steps=8000, replay=False)
    write_run(tmp_path / "evaluating", "scr", 2, 1, None, curve)
    eval_csv = tmp_path / "evaluating" / "eval.csv"
    eval_csv.write_text("".join(eval_csv.read_text().splitlines(keepends=True)[:-1]))
    with caplog.at_level(logging.WARNING):
        runs = report.load_runs(tmp_path)
    assert [r.seed for r in runs] == [0]
    running = f"skipping {tmp_path / 'running'}: unfinished run: last evaluation at step 5000 of"
    assert f"{running} 8000" in caplog.text
    assert "unfinished run: last evaluation at step 4000 of 5000" in caplog.text
    assert "no replay_stats.json" not in caplog.text


def test_unreadable_files_skip_their_run_with_a_warning(tmp_path, caplog):
    curve = (0.1, 0.2, 0.3, 0.4, 0.5)
    write_run(tmp_path / "good", "scr", 0, 1, None, curve)
    for seed, name in enumerate(("stats", "csv", "yaml"), start=1):
        write_run(tmp_path / name, "scr", seed, 1, None, curve)
    (tmp_path / "stats" / "replay_stats.json").write_text('{"collision_candidates": 1')
    with (tmp_path / "csv" / "eval.csv").open("a") as f:
        f.write(f"6000,{TRAIN},,,,\n")
    (tmp_path / "yaml" / "config.yaml").write_text("method: [scr\n")
    with caplog.at_level(logging.WARNING):
        runs = report.load_runs(tmp_path)
    assert [r.seed for r in runs] == [0]
    for name in ("stats", "csv", "yaml"):
        assert f"skipping {tmp_path / name}" in caplog.text


def test_runs_of_other_settings_or_twice_the_same_run_are_refused(tmp_path):
    curve = (0.1, 0.2, 0.3, 0.4, 0.5)
    write_run(tmp_path / "a" / "s0", "scr", 0, 1, None, curve)
    write_run(tmp_path / "a" / "s1", "scr", 1, 1, None, curve)
    with (tmp_path / "a" / "s1" / "config.yaml").open("a") as f:
        f.write("log_every: 7\nlidar_range: 4.0\n")  # logging may differ; a default written out
    write_run(tmp_path / "b" / "s0", "scr", 0, 1, None, curve, env_id=UNSEEN)
    with pytest.raises(report.ReportError, match=f"env_id: .{TRAIN}., .{UNSEEN}."):
        report.load_runs(tmp_path)
    assert len(report.load_runs(tmp_path / "a")) == 2
    write_run(tmp_path / "a" / "again" / "s0", "scr", 0, 1, None, curve)
    with pytest.raises(report.ReportError, match="SCR seed 0 is more than one run"):
        report.load_runs(tmp_path / "a")


def test_reevaluated_step_keeps_last_row(tmp_path):
    run_dir = tmp_path / "run"
    write_run(run_dir, "scr", 0, 1, None, (0.1, 0.2, 0.3, 0.4, 0.5))
    with (run_dir / "eval.csv").open("a") as f:
        f.write(f"5000,{TRAIN},0.9,0.4,50,0.5\n")
    curve = report.load_run(run_dir).curves[TRAIN]
    assert curve.steps.tolist() == list(STEPS)
    assert curve.final("sr") == 0.9
    assert curve.first_step_reaching(0.5) == 5000


METHOD_ORDER = ["SCR", "MCB-K2", "MCB-K2-PF3", "MCB-K3", "MCB-K5", "MCB-K5-PF3", "MCB-K10-PF0.5"]
"""Methods in the report's order: by K, then unfiltered before filtered."""


def test_load_runs_finds_nested_and_hydra_runs(runs):
    assert len(runs) == len(RUNS) + 1
    assert {r.method for r in runs} == set(METHOD_ORDER)
    hydra_run = next(r for r in runs if r.method == "MCB-K10-PF0.5")
    assert hydra_run.tau == 0.5 and hydra_run.budget == 10 and hydra_run.replay is None
    assert report.env_ids(runs) == [TRAIN, UNSEEN]


def test_final_metrics(runs):
    rows = by_key(report.final_metrics(runs), "method", "env_id")
    order = list(dict.fromkeys(r.method for r in report.final_metrics(runs)))
    assert order == METHOD_ORDER
    scr = rows["SCR", TRAIN].metrics
    assert scr["sr"].n == 3
    assert scr["sr"].mean == pytest.approx(0.766667, abs=1e-6)
    assert scr["sr"].std == pytest.approx(0.124722, abs=1e-6)
    assert scr["av"].mean == pytest.approx(0.36)
    assert scr["av"].std == pytest.approx(0.0081650, abs=1e-7)
    assert scr["ael"].mean == pytest.approx(61.0)
    assert scr["ans"].mean == pytest.approx(2 * 0.766667 - 1, abs=1e-5)
    mcb = rows["MCB-K2", TRAIN].metrics
    assert mcb["sr"].mean == pytest.approx(0.933333, abs=1e-6)
    assert mcb["sr"].std == pytest.approx(0.0471405, abs=1e-6)
    assert rows["MCB-K2", UNSEEN].metrics["sr"].mean == pytest.approx(0.833333, abs=1e-6)
    assert rows["MCB-K2", UNSEEN].metrics["av"].mean == pytest.approx(0.31)


def test_steps_to_threshold_and_reduction(runs):
    rows = by_key(report.steps_to_threshold(runs), "method", "env_id", "threshold")
    scr50 = rows["SCR", TRAIN, 0.5]
    assert (scr50.steps.n, scr50.never) == (3, 0)
    assert scr50.steps.mean == pytest.approx(10000 / 3)
    assert scr50.steps.std == pytest.approx(471.4045, abs=1e-3)
    scr70 = rows["SCR", TRAIN, 0.7]  # seed 2 never reaches 70 %: counted, not averaged
    assert (scr70.steps.mean, scr70.steps.std, scr70.steps.n, scr70.never) == (4000, 0, 2, 1)
    assert rows["SCR", UNSEEN, 0.8].never == 2
    assert math.isnan(rows["SCR", TRAIN, 0.5].reduction)  # the baseline itself
    assert rows["MCB-K2", TRAIN, 0.5].steps.mean == pytest.approx(5000 / 3)
    assert rows["MCB-K2", TRAIN, 0.5].reduction == pytest.approx(0.5)
    assert rows["MCB-K2", TRAIN, 0.7].reduction == pytest.approx(1 / 3)
    assert rows["MCB-K2", TRAIN, 0.8].reduction == pytest.approx(1 / 3)
    never = rows["MCB-K10-PF0.5", TRAIN, 0.8]
    assert (never.steps.n, never.never) == (0, 1)
    assert math.isnan(never.steps.mean) and math.isnan(never.reduction)


def test_steps_to_threshold_ignore_crossings_after_a_shorter_run_that_never_arrives():
    """An SCR run that ends at 4000 short of 80 % caps the threshold's horizon at 4000, so an
    MCB-K2 run that ran on to cross at 6000 counts as never reaching it."""
    short = make_run("scr", 0, (0.1, 0.3, 0.5, 0.6))
    longer = make_run("mcb_k2", 0, (0.1, 0.3, 0.5, 0.6, 0.7, 0.9), budget=2)
    rows = by_key(report.steps_to_threshold([short, longer]), "method", "env_id", "threshold")
    assert rows["MCB-K2", TRAIN, 0.8].never == 1
    assert rows["MCB-K2", TRAIN, 0.5].steps.mean == 3000  # both reach 50 %: read in full
    scr_arrives = make_run("scr", 0, (0.1, 0.3, 0.9, 0.9))  # 80 % at 3000: its crossing known
    rows = by_key(report.steps_to_threshold([scr_arrives, longer]), "method", "env_id", "threshold")
    assert rows["MCB-K2", TRAIN, 0.8].steps.mean == 6000


def test_threshold_without_scr_has_no_reduction(runs):
    rows = report.steps_to_threshold([r for r in runs if r.method != "SCR"])
    assert rows and all(math.isnan(r.reduction) for r in rows)


def test_sr_range_over_k(runs):
    rows = by_key(report.sr_range_over_k(runs), "tau", "env_id")
    assert set(rows) == {(None, TRAIN), (None, UNSEEN), (3.0, TRAIN), (3.0, UNSEEN)}
    assert rows[None, TRAIN].budgets == (2, 3, 5)  # SCR (K = 1) is not a budget of the range
    assert rows[None, TRAIN].sr_range == pytest.approx(0.933333 - 0.8, abs=1e-6)
    assert rows[None, UNSEEN].sr_range == pytest.approx(0.933333 - 0.8, abs=1e-6)
    assert rows[3.0, TRAIN].budgets == (2, 5)
    assert rows[3.0, TRAIN].sr_range == pytest.approx(0.03)


def test_replay_summary(runs):
    rows = by_key(report.replay_summary(runs), "tau", "budget")
    assert list(rows) == [(None, 1), (None, 2), (None, 3), (None, 5), (3.0, 2), (3.0, 5)]
    k2 = rows[None, 2]
    assert k2.runs == 3
    assert k2.means["collision_candidates"] == pytest.approx(201)
    assert k2.means["candidate_ratio"] == pytest.approx(0.021)
    assert k2.means["stored_collision_ratio"] == pytest.approx(0.006)
    pf = rows[3.0, 2]
    assert pf.runs == 2
    assert pf.means["collision_candidates"] == pytest.approx(200.5)
    assert pf.means["pf_filtered_ratio"] == pytest.approx(0.505)
    # the fixture's counters: 100 dropped bridges of C = 100 K + seed candidates
    assert rows[None, 1].repeat_share is None
    assert k2.repeat_share == pytest.approx(
        (np.mean([0, 1 / 201, 2 / 202]), 1 - np.mean([100 / c for c in (200, 201, 202)]))
    )
    assert "episodes" not in k2.means  # the fixture's files predate the episode counters


def test_repeat_share_bounds_by_hand():
    replay = {"collision_candidates": 228, "transitions": 30000, "stored": 29947, "pf_filtered": 0}
    low, high = report.summaries.repeat_share_bounds(replay, 2)
    assert (low, high) == pytest.approx((1 - 53 / 114, 1 - 53 / 228))
    low3, _ = report.summaries.repeat_share_bounds(replay, 3)
    assert low3 == pytest.approx(1 - 53 / 152)  # at K = 3 at least 2/3 of C are local
    assert report.summaries.repeat_share_bounds(replay, 1) is None
    assert report.summaries.repeat_share_bounds({"collision_candidates": 5}, 2) is None
    few = dict(replay, stored=29800)  # B = 200: more bridges than the fewest local collisions
    assert report.summaries.repeat_share_bounds(few, 2) == pytest.approx((0.0, 1 - 200 / 228))
    exact = dict(replay, local_collisions=120, repeat_share=0.55)  # counted by newer runs
    assert report.summaries.repeat_share_bounds(exact, 2) == (0.55, 0.55)


def test_replay_table_shows_episode_counters_where_every_run_has_them(tmp_path):
    for seed, (episodes, early) in enumerate([(300, 2.0), (500, 3.0)]):
        run_dir = tmp_path / f"k2_{seed}"
        write_run(run_dir, "mcb_k2", seed, 2, None, (0.1, 0.3, 0.5, 0.7, 0.9))
        stats = json.loads((run_dir / "replay_stats.json").read_text())
        stats.update(episodes=episodes, early_collisions_per_episode=early)
        (run_dir / "replay_stats.json").write_text(json.dumps(stats))
    (row,) = report.replay_summary(report.load_runs(tmp_path))
    assert (row.means["episodes"], row.means["early_collisions_per_episode"]) == (400.0, 2.5)
    markdown = report.tables.replay_table([row]).to_markdown()
    assert "| 400 | 2.50 |" in markdown


def read_csv(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def test_report_files(out_dir):
    for name in ("runs", "final_metrics", "steps_to_threshold", "sr_range", "replay_stats"):
        assert (out_dir / f"{name}.md").read_text().startswith("# ")
        assert (out_dir / f"{name}.csv").stat().st_size > 0
    figures = [f"curves_{TRAIN}.png", f"curves_{UNSEEN}.png", "steps_to_threshold.png"]
    figures.append("k_ablation.png")
    for name in figures:
        assert (out_dir / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    text = (out_dir / "report.md").read_text()
    for name in figures:
        assert f"]({name})" in text
    assert "| SCR | MCBNav-v0 | 3 | 0.767 ± 0.125 |" in text
    assert "Not produced" not in text


def test_report_csv_values(out_dir):
    final = {(r["method"], r["env_id"]): r for r in read_csv(out_dir / "final_metrics.csv")}
    assert float(final["MCB-K2", TRAIN]["sr_mean"]) == pytest.approx(0.933333, abs=1e-6)
    assert float(final["MCB-K2", TRAIN]["ael_std"]) == pytest.approx(np.std([0, 1, 2]))
    steps = read_csv(out_dir / "steps_to_threshold.csv")
    key = ("MCB-K2", TRAIN, "50.0")
    row = next(r for r in steps if (r["method"], r["env_id"], r["threshold_pct"]) == key)
    assert float(row["reduction_pct"]) == pytest.approx(50.0)
    ranges = {(r["pf_tau_deg"], r["env_id"]): r for r in read_csv(out_dir / "sr_range.csv")}
    assert float(ranges["none", TRAIN]["sr_range_pct"]) == pytest.approx(13.3333, abs=1e-3)
    assert ranges["none", TRAIN]["budgets"] == "2, 3, 5"
    replay = read_csv(out_dir / "replay_stats.csv")
    replay = {(r["pf_tau_deg"], r["collision_budget"]): r for r in replay}
    assert float(replay["3", "2"]["pf_filtered_ratio_pct"]) == pytest.approx(50.5)


def test_figures_without_data_are_skipped(tmp_path, caplog):
    sweep = tmp_path / "sweep"
    write_run(sweep / "a", "scr", 0, 1, None, (0.1, 0.1, 0.2, 0.2, 0.3))
    (sweep / "broken").mkdir()
    (sweep / "broken" / "eval.csv").write_text("step,env_id,sr,av,ael,ans\n")
    with caplog.at_level(logging.INFO, logger="mcb_maniskill.report"):
        path = report.report_sweep(sweep)
    assert path == sweep / "report" / "report.md"
    assert not (sweep / "report" / "k_ablation.png").exists()
    assert not (sweep / "report" / "steps_to_threshold.png").exists()
    assert (sweep / "report" / f"curves_{TRAIN}.png").stat().st_size > 0
    assert "skipping k_ablation.png" in caplog.text
    assert "skipping steps_to_threshold.png" in caplog.text
    assert "skipping" in caplog.text and "broken" in caplog.text
    assert path.read_text().count("Not produced") == 2


def load_cli():
    spec = importlib.util.spec_from_file_location("report_cli", ROOT / "scripts" / "report.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_cli_writes_report(sweep, tmp_path, capsys):
    out = tmp_path / "out"
    assert load_cli().main([str(sweep), "--out", str(out)]) == 0
    assert str(out / "report.md") in capsys.readouterr().out
    assert (out / "report.md").is_file()  # one condition: its report in OUT itself
    assert "[MCBNav-v0_slide](report.md)" in (out / "index.md").read_text()
    claims = read_csv(out / "claims.csv")
    assert claims and {r["condition"] for r in claims} == {"MCBNav-v0_slide"}


@pytest.mark.parametrize(
    "kind, message",
    [("dir", "no run found"), (None, "does not exist"), ("file", "is not a directory")],
)
def test_cli_errors_without_runs(tmp_path, kind, message):
    sweep = tmp_path / "sweep"
    if kind == "dir":
        sweep.mkdir()
    elif kind == "file":
        sweep.write_text("")
    with pytest.raises(report.ReportError, match=message):
        load_cli().main([str(sweep)])
    assert not (sweep / "report").exists()


def test_sr_curves_table_lists_every_run_and_step(tmp_path: Path):
    write_run(tmp_path / "a", "scr", 0, 1, None, (0.1, 0.6, 0.7, 0.8, 0.9))
    write_run(tmp_path / "b", "mcb_k2", 1, 2, None, (0.3, 0.9, 0.9, 0.9, 0.95))
    table = report.sr_curves_table(report.load_runs(tmp_path), TRAIN)
    assert [(row[0], row[1]) for row in table.rows] == [("MCB-K2", 1), ("SCR", 0)]
    assert table.rows[0][2:] == (0.3, 0.9, 0.9, 0.9, 0.95)
    assert len(table.columns) == 2 + len(STEPS)


def test_cli_baseline_sets_what_the_tables_compare_with_but_not_the_claims(sweep, tmp_path):
    default, other = tmp_path / "scr", tmp_path / "k2"
    assert load_cli().main([str(sweep), "--out", str(default)]) == 0
    assert load_cli().main([str(sweep), "--out", str(other), "--baseline", "MCB-K2"]) == 0
    assert "Every comparison is against MCB-K2." in (other / "report.md").read_text()
    steps = read_csv(other / "steps_to_threshold.csv")
    key = ("SCR", TRAIN, "50.0")
    row = next(r for r in steps if (r["method"], r["env_id"], r["threshold_pct"]) == key)
    assert float(row["reduction_pct"]) == pytest.approx(-100.0)  # 3,333 steps against 1,667
    finals = {
        r["method"]: r for r in read_csv(other / "sr_intervals.csv") if r["measure"] == "final SR"
    }
    assert float(finals["SCR"]["difference_pp"]) == pytest.approx(-16.6667, abs=1e-3)
    assert finals["MCB-K2"]["difference_pp"] == "nan"  # the baseline itself
    paired = read_csv(other / "paired.csv")
    row = next(r for r in paired if (r["method"], r["measure"]) == ("SCR", "final SR"))
    assert (row["pairs"], float(row["paired"])) == ("3", pytest.approx(-16.6667, abs=1e-3))
    assert "against MCB-K2 over the seeds" in (other / "paired.md").read_text()
    assert "| Reduction vs MCB-K2 (%) [95 % CI] |" in (other / "steps_intervals.md").read_text()
    assert (other / "claims.csv").read_text() == (default / "claims.csv").read_text()


def test_cli_refuses_a_baseline_without_runs(sweep, tmp_path):
    with pytest.raises(report.ReportError, match=r"baseline 'MCB-K7' has no runs; methods: .*SCR"):
        load_cli().main([str(sweep), "--out", str(tmp_path / "out"), "--baseline", "MCB-K7"])
    assert not (tmp_path / "out").exists()


def test_cli_checks_the_page_and_the_output_directory_before_any_work(sweep, tmp_path):
    out = tmp_path / "out"
    with pytest.raises(report.ReportError, match="page .*missing.md does not exist"):
        load_cli().main([str(sweep), "--out", str(out), "--page", str(tmp_path / "missing.md")])
    assert not out.exists()
    (tmp_path / "file").write_text("")
    with pytest.raises(UserError, match="output directory .*file/out is not writable"):
        load_cli().main([str(sweep), "--out", str(tmp_path / "file" / "out")])


def test_a_sweep_without_scr_is_reported_with_nothing_to_compare(tmp_path):
    write_run(tmp_path / "sweep/a", "mcb_k2", 0, 2, None, (0.1, 0.3, 0.5, 0.7, 0.9))
    write_run(tmp_path / "sweep/b", "mcb_k2", 1, 2, None, (0.2, 0.4, 0.6, 0.8, 0.9))
    path = report.report_sweep(tmp_path / "sweep", tmp_path / "out")
    assert "This condition has no SCR run, so its tables compare nothing." in path.read_text()
    finals = [r for r in read_csv(tmp_path / "out/sr_intervals.csv") if r["measure"] == "final SR"]
    assert finals and all(r["difference_pp"] == "nan" for r in finals)
