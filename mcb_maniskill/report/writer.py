"""Writing reports: one per condition, the claims table and an index over the conditions.

``report_sweep(DIR, OUT)`` groups the runs below ``DIR`` into conditions. A directory of one
condition gets its report in ``OUT`` itself (``OUT/report.md`` and the tables and figures
beside it); several get one each in ``OUT/<condition>/``. Either way ``OUT`` also receives
``claims.csv``, ``claims.md`` and ``index.md`` (the conditions, linked to their reports).
"""

from __future__ import annotations

import json
import logging
import os
from collections.abc import Callable, Sequence
from pathlib import Path

from ..errors import writable_dir
from .claims import evaluate_claims, write_claims
from .conditions import CONTACT_FIELD, NAMED_FIELDS, Condition, load_conditions, single_condition
from .figures import plot_k_ablation, plot_learning_curves, plot_steps_to_threshold
from .page import check_page, page_blocks, refresh_page
from .runs import BASELINE, ReportError, Run, by_method, env_ids
from .summaries import final_metrics, replay_summary, sr_range_over_k, steps_to_threshold
from .tables import (
    Table,
    final_metrics_table,
    paired_table,
    replay_table,
    runs_table,
    sr_curves_table,
    sr_intervals_table,
    sr_range_table,
    steps_intervals_table,
    steps_to_threshold_table,
)

logger = logging.getLogger(__name__)

Plot = tuple[str, str, Callable[[Path], bool]]  # file name, title, plot(path) -> drawn


def _tables(runs: Sequence[Run], baseline: str) -> list[Table]:
    return [
        runs_table(runs),
        final_metrics_table(final_metrics(runs)),
        steps_to_threshold_table(steps_to_threshold(runs, baseline=baseline), baseline),
        steps_intervals_table(runs, baseline),
        sr_intervals_table(runs, baseline),
        paired_table(runs, baseline),
        sr_range_table(sr_range_over_k(runs)),
        replay_table(replay_summary(runs)),
        *(sr_curves_table(runs, env_id) for env_id in env_ids(runs)),
    ]


def _figures(runs: Sequence[Run]) -> list[Plot]:
    thresholds = steps_to_threshold(runs)
    figures: list[Plot] = [
        (
            f"curves_{env_id}.png",
            f"Learning curves in {env_id} (mean ± std over seeds)",
            lambda p, e=env_id: plot_learning_curves(runs, e, p),
        )
        for env_id in env_ids(runs)
    ]
    return [
        *figures,
        (
            "steps_to_threshold.png",
            "Training steps to first reach an SR threshold",
            lambda p: plot_steps_to_threshold(thresholds, p),
        ),
        (
            "k_ablation.png",
            "Final SR against collision budget K",
            lambda p: plot_k_ablation(runs, p),
        ),
    ]


def _intro(condition: Condition, source: Path | None, baseline: str) -> str:
    runs = f"{len(condition.runs)} runs" + (f" from `{source}`" if source is not None else "")
    setting = ", ".join(f"`{k}={condition.setting.get(k)}`" for k in NAMED_FIELDS)
    if any(r.method == baseline for r in condition.runs):
        versus = f"Every comparison is against {baseline}."
    else:
        versus = f"This condition has no {baseline} run, so its tables compare nothing."
        logger.warning("%s has no %s run: its tables compare nothing", condition.name, baseline)
    text = f"# MCB sweep report\n\n{runs}; condition `{condition.name}` ({setting}). {versus}\n"
    if condition.shared:
        paths = ", ".join(f"`{r.path}`" for r in condition.shared)
        own = ", ".join(
            sorted({json.loads(dict(r.setting)[CONTACT_FIELD]) for r in condition.shared})
        )
        text += (
            f"\n{len(condition.shared)} K = 1 runs come from another contact model ({paths}): "
            "a K = 1 episode ends at its first collision, so the contact model changes neither "
            "its training nor its SR, AEL and ANS. Their AV is the one measured under their own "
            f"contact model ({own}): an evaluation episode differs only in its last, colliding "
            "step (blocked at v = 0 under stall), so AV differs slightly from a K = 1 run of this "
            "condition.\n"
        )
    return text


def write_condition_report(
    condition: Condition, out_dir: Path, source: Path | None = None, baseline: str = BASELINE
) -> Path:
    """Write one condition's tables (``.md`` + ``.csv``), PNG figures and ``report.md``, each
    method compared with ``baseline``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    parts = [_intro(condition, source, baseline)]
    for table in _tables(condition.runs, baseline):
        table.write(out_dir)
        csv_link = f"CSV: [{table.name}.csv]({table.name}.csv)"
        parts.append(f"## {table.title}\n\n{table.to_markdown()}\n\n{csv_link}\n")
    parts.append("## Figures\n")
    for name, title, plot in _figures(condition.runs):
        if plot(out_dir / name):
            parts.append(f"### {title}\n\n![{title}]({name})\n")
        else:
            parts.append(f"### {title}\n\n_Not produced: no data._\n")
    report = out_dir / "report.md"
    report.write_text("\n".join(parts))
    logger.info("wrote report to %s", report)
    return report


def write_report(
    runs: Sequence[Run], out_dir: Path, source: Path | None = None, baseline: str = BASELINE
) -> Path:
    """Write the report of ``runs``, which must form one condition, into ``out_dir``."""
    return write_condition_report(single_condition(runs), out_dir, source, baseline)


def _methods(condition: Condition) -> str:
    return ", ".join(f"{m} ({len(g)})" for m, g in by_method(condition.runs).items())


def conditions_table(conditions: Sequence[Condition], reports: Sequence[Path], base: Path) -> str:
    """Markdown table of each condition with its setting, methods (runs) and report, linked
    relative to ``base``."""
    lines = [
        "| Condition | Training env | Contact model | Robot | Runs | Methods (runs) | "
        "Shared K = 1 runs |",
        "|---|---|---|---|---|---|---|",
    ]
    for condition, report in zip(conditions, reports, strict=True):
        link = Path(os.path.relpath(report, base)).as_posix()
        setting = condition.setting
        lines.append(
            f"| [{condition.name}]({link}) | {condition.train_env} | "
            f"{setting.get('contact_model')} | {setting['robot']} | "
            f"{len(condition.runs)} | {_methods(condition)} | {len(condition.shared)} |"
        )
    return "\n".join(lines)


def write_index(conditions: Sequence[Condition], reports: Sequence[Path], out_dir: Path) -> Path:
    """``index.md``: each condition with its setting, methods (runs) and report."""
    index = out_dir / "index.md"
    index.write_text(
        "# Conditions\n\nThe paper's claims in every condition: [claims.md](claims.md) "
        f"([claims.csv](claims.csv)).\n\n{conditions_table(conditions, reports, out_dir)}\n"
    )
    return index


def _check_baseline(conditions: Sequence[Condition], baseline: str) -> None:
    """Refuse a chosen baseline that no condition has runs of (a sweep without SCR, the
    default, still gets its reports)."""
    methods = sorted({r.method for c in conditions for r in c.runs})
    if baseline != BASELINE and baseline not in methods:
        raise ReportError(f"baseline {baseline!r} has no runs; methods: {', '.join(methods)}")


def report_sweep(
    sweep_dir: Path,
    out_dir: Path | None = None,
    page: Path | None = None,
    baseline: str = BASELINE,
) -> Path:
    """Report every condition below ``sweep_dir`` into ``out_dir`` (default
    ``sweep_dir/report``); returns the report of a single condition, else ``index.md``.

    ``page``: a Markdown page whose generated blocks are refreshed too (:mod:`.page`).
    ``baseline``: the method label (e.g. ``MCB-K2``) that the condition reports compare every
    method with; one that no run has is refused, and a condition without it has no
    comparisons. The claims and the page's blocks test the paper's claims, so they always
    compare with SCR."""
    if page is not None:
        check_page(page)  # before any work, as the output directory
    conditions = load_conditions(sweep_dir)
    _check_baseline(conditions, baseline)
    out = writable_dir(out_dir if out_dir is not None else sweep_dir / "report")
    single = len(conditions) == 1
    reports = [
        write_condition_report(c, out if single else out / c.name, sweep_dir, baseline)
        for c in conditions
    ]
    claims = evaluate_claims(conditions)
    write_claims(claims, out)
    index = write_index(conditions, reports, out)
    if page is not None:
        blocks = page_blocks(conditions, claims, conditions_table(conditions, reports, page.parent))
        refreshed = refresh_page(page, blocks)
        logger.info("refreshed %s: %s", page, ", ".join(refreshed) or "no generated blocks")
    logger.info("%d conditions: %s", len(conditions), index)
    return reports[0] if single else index
