"""A results page's generated blocks: tables over every condition, refreshed in place.

A Markdown page (``docs/results.md``) marks each generated block with a pair of comments,
``<!-- report:NAME -->`` and ``<!-- /report:NAME -->``. :func:`refresh_page` replaces what
lies between them with the block of that name from :func:`page_blocks`:

- ``claims``: the claims table (:mod:`.claims`);
- ``conditions``: each condition with its setting, methods and report;
- ``overview``: per condition, method and family, the steps to each SR threshold, the final
  SR and the early-window AUC with their intervals;
- ``robots``: the overview's rows of the conditions that differ only in the robot, for
  settings that were run with more than one robot;
- ``mechanism``: the replay statistics of every condition (:func:`~.tables.replay_table`);
- ``ablation``: MCB-K2's early-window AUC gain over SCR on the training family of every
  condition, largest first (the ranking that picks the ablations' condition);
- ``robustness`` and ``replay-pf3``: the filter ablation beside the paper's robustness and
  replay tables (:mod:`.paper`).

The prose around the blocks is the page author's; only the blocks regenerate.
"""

from __future__ import annotations

import json
import re
from collections.abc import Sequence
from pathlib import Path

from .claims import ClaimRow, claims_table
from .conditions import Condition
from .paper import pf3_replay_table, robustness_table
from .runs import BASELINE, THRESHOLDS, ReportError
from .stats import (
    EARLY_AUC,
    EARLY_FRACTION,
    FINAL_SR,
    STEPS_MEASURES,
    Comparison,
    Samples,
    common_horizon,
    estimates,
)
from .summaries import replay_summary
from .tables import Cell, Column, Table, replay_table

_MARKER = re.compile(r"<!-- /?report:")
_BLOCK = re.compile(
    r"(<!-- report:([\w-]+) -->\n)((?:(?!<!-- /?report:).)*?)(<!-- /report:\2 -->)", re.DOTALL
)
"""A block: its opening marker, content without any marker, and its closing marker."""
BLOCK_NAMES = (
    "claims",
    "conditions",
    "overview",
    "robots",
    "mechanism",
    "ablation",
    "robustness",
    "replay-pf3",
)
"""The names of the blocks that :func:`page_blocks` generates."""


def overview_table(conditions: Sequence[Condition]) -> Table:
    """One row per condition, method and evaluated family, read at the condition's common
    horizon in that family."""
    cols = (
        Column("condition", "Condition"),
        Column("method", "Method"),
        Column("family", "Family"),
        Column("runs", "Runs"),
        Column("horizon", "Horizon H", 0),
        *(Column(m.key, f"{m.label[0].upper()}{m.label[1:]} [95 % CI]", 0) for m in STEPS_MEASURES),
        Column("censored", f"Censored ({' / '.join(f'{t:.0%}' for t in THRESHOLDS)})"),
        Column(FINAL_SR.key, "Final SR [95 % CI]", 3),
        Column(EARLY_AUC.key, "Early-window AUC [95 % CI]", 3),
    )
    measures = (*STEPS_MEASURES, FINAL_SR, EARLY_AUC)
    cells: list[tuple[Cell, ...]] = []
    for condition in conditions:
        found = {
            (e.method, e.env_id, e.measure.key): e for e in estimates(condition.runs, measures)
        }
        for method, env_id in dict.fromkeys((m, env) for m, env, _ in found):
            row = [found.get((method, env_id, m.key)) for m in measures]
            if None in row:
                continue
            evaluated = [r for r in condition.runs if env_id in r.curves]
            steps, (final, early) = row[: len(STEPS_MEASURES)], row[len(STEPS_MEASURES) :]
            cells.append(
                (
                    condition.name,
                    method,
                    f"{condition.family(env_id)} ({env_id})",
                    final.runs,
                    common_horizon(evaluated, env_id),
                    *(e.value for e in steps),
                    " / ".join(str(e.censored) for e in steps),
                    final.value,
                    early.value,
                )
            )
    notes = (
        "Means over seeds with 95 % percentile bootstrap intervals. A censored run never "
        "reached the threshold by the threshold's horizon H_t (H, or later where every run "
        "that never reaches it ran longer than H); its step count is then H_t + one "
        "evaluation interval, a lower bound, so a censored mean is a bound too."
    )
    return Table("overview", "Every condition at a glance", cols, cells, notes)


def robots_table(conditions: Sequence[Condition]) -> Table:
    """:func:`overview_table` of the conditions whose setting was run with several robots."""

    def without_robot(c: Condition) -> str:
        return json.dumps({k: v for k, v in c.setting.items() if k != "robot"}, sort_keys=True)

    robots: dict[str, set[str]] = {}
    for c in conditions:
        robots.setdefault(without_robot(c), set()).add(c.setting["robot"])
    several = [c for c in conditions if len(robots[without_robot(c)]) > 1]
    robot_of = {c.name: c.setting["robot"] for c in several}
    table = overview_table(several)
    cols = (table.columns[0], Column("robot", "Robot"), *table.columns[1:])
    rows = [(row[0], robot_of[str(row[0])], *row[1:]) for row in table.rows]
    return Table("robots", "Per robot", cols, rows, table.notes)


def mechanism_table(conditions: Sequence[Condition]) -> Table:
    """The replay statistics of every condition, one row per condition, filter and K."""
    rows: list[tuple[Cell, ...]] = []
    template = replay_table([])
    for condition in conditions:
        table = replay_table(replay_summary(condition.runs))
        rows += [(condition.name, *row) for row in table.rows]
    cols = (Column("condition", "Condition"), *template.columns)
    return Table("mechanism", template.title, cols, rows, template.notes)


ABLATION_METHOD = "MCB-K2"
"""The method whose early-window gain over SCR picks the ablations' condition."""


def ablation_table(conditions: Sequence[Condition]) -> Table:
    """Per condition with MCB-K2 and SCR runs on its training family, MCB-K2's early-window
    AUC gain over SCR there, largest estimate first. Only those two methods' runs set the
    horizon, so that ablation runs added to a condition leave its gain as it was."""
    cols = (
        Column("condition", "Condition"),
        Column("seeds", "Seeds (fewer of the two)"),
        Column("horizon", "Horizon H", 0),
        Column("gain_pp", "Early-window AUC gain (pp) [95 % CI]", 1),
        Column("p_higher", "P(higher than SCR) [95 % CI]", 2),
    )
    found: list[tuple[str, int, Comparison]] = []
    for condition in conditions:
        env_id = condition.train_env
        pair = [
            r
            for r in condition.runs
            if r.method in (ABLATION_METHOD, BASELINE) and env_id in r.curves
        ]
        if not pair:
            continue
        samples = Samples.of(pair, env_id)
        if c := samples.comparison(EARLY_AUC, ABLATION_METHOD, BASELINE):
            found.append((condition.name, samples.horizon, c))
    found.sort(key=lambda f: -f[2].effect.estimate)
    rows: list[tuple[Cell, ...]] = [
        (name, c.seeds, horizon, c.effect.scaled(100.0), c.improvement)
        for name, horizon, c in found
    ]
    notes = (
        f"{ABLATION_METHOD}'s mean SR over the training family's evaluations in "
        f"(0, {EARLY_FRACTION:g} H] minus SCR's, in percentage points, with 95 % percentile "
        "bootstrap intervals over seeds; H counts the runs of these two methods only. Largest "
        "estimate first."
    )
    return Table("ablation", "Where the budget helps most early on", cols, rows, notes)


def page_blocks(
    conditions: Sequence[Condition], claims: Sequence[ClaimRow], conditions_md: str
) -> dict[str, str]:
    """Every block a page may hold, by name, as Markdown (``conditions_md``: the conditions
    table with its links relative to the page)."""
    blocks = {
        "claims": claims_table(claims).to_markdown(),
        "conditions": conditions_md,
        "overview": overview_table(conditions).to_markdown(),
        "robots": robots_table(conditions).to_markdown(),
        "mechanism": mechanism_table(conditions).to_markdown(),
        "ablation": ablation_table(conditions).to_markdown(),
        "robustness": robustness_table(conditions).to_markdown(),
        "replay-pf3": pf3_replay_table(conditions).to_markdown(),
    }
    assert tuple(blocks) == BLOCK_NAMES
    return blocks


def check_page(page: Path) -> str:
    """The text of ``page``, once its generated blocks are known to be sound. Raises
    :class:`ReportError` for a missing page, a block name not in :data:`BLOCK_NAMES` or an
    unmatched marker."""
    if not page.is_file():
        raise ReportError(f"page {page} does not exist")
    text = page.read_text()
    found = list(_BLOCK.finditer(text))
    unknown = sorted({m.group(2) for m in found} - set(BLOCK_NAMES))
    if unknown:
        known = sorted(BLOCK_NAMES)
        raise ReportError(f"{page}: unknown generated blocks {unknown}; known: {known}")
    stray = len(_MARKER.findall(text)) - 2 * len(found)
    if stray:
        raise ReportError(
            f"{page}: {stray} report markers are not a matched <!-- report:NAME --> / "
            "<!-- /report:NAME --> pair; fix them, nothing was written"
        )
    return text


def refresh_page(page: Path, blocks: dict[str, str]) -> list[str]:
    """Replace each marked block of ``page`` with ``blocks[NAME]`` (checked with
    :func:`check_page` first); returns the names replaced."""
    text = check_page(page)
    page.write_text(_BLOCK.sub(lambda m: f"{m.group(1)}{blocks[m.group(2)]}\n{m.group(4)}", text))
    return [m.group(2) for m in _BLOCK.finditer(text)]
