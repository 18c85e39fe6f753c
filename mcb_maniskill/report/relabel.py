"""Copies of run summaries with config fields changed, for comparisons the grouping rules do
not make on their own.

The report compares methods within one condition (see :mod:`.conditions`). Some questions
cut across conditions or seeds: MCB-K2 pooled over both contact models, MCB-K2 under one
contact model against the other, or one batch of seeds alone. :func:`relabel_runs` copies
the summary files of chosen runs into a new directory, with config fields set to new values
and the seed shifted where two copies would otherwise share one, so that
``scripts/report.py`` run on that directory makes the comparison. The originals are not
touched. With ``longest``, a run kept under several lengths (a run continued with
``resume=true``) is copied once, at its longest.
"""

from __future__ import annotations

import shutil
from collections.abc import Iterable, Mapping
from dataclasses import fields
from pathlib import Path

import yaml

from ..config import LENGTH_AND_LOGGING_FIELDS, TrainConfig
from ..errors import UserError
from .runs import config_path

_TOP_LEVEL_FIELDS = frozenset(f.name for f in fields(TrainConfig))
SUMMARY_FILES = ("config.yaml", "eval.csv", "replay_stats.json")
"""The files of a committed run summary; ``replay_stats.json`` is copied where it exists."""


def parse_seeds(spec: str) -> set[int]:
    """Seeds from ``"0-9,12"``: comma-separated seeds and inclusive ranges."""
    seeds: set[int] = set()
    for part in spec.split(","):
        lo, sep, hi = part.strip().partition("-")
        try:
            first, last = int(lo), int(hi if sep else lo)
        except ValueError:
            raise UserError(f"bad seed list {spec!r}: use e.g. 0-9,12") from None
        if first > last:
            raise UserError(f"bad seed range {part.strip()!r} in {spec!r}: write it low-high")
        seeds.update(range(first, last + 1))
    return seeds


def parse_overrides(items: Iterable[str]) -> dict[str, object]:
    """``key=value`` strings as a dict, each value read as YAML (``1``, ``stall``, ``null``)."""
    overrides: dict[str, object] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise UserError(f"bad override {item!r}: use key=value")
        try:
            overrides[key] = yaml.safe_load(value)
        except yaml.YAMLError:
            raise UserError(f"bad override {item!r}: the value is not valid YAML") from None
    return overrides


def _read_config(run_dir: Path) -> dict:
    """A run summary's config as a dict (``.hydra/config.yaml`` where it has only that)."""
    try:
        path = config_path(run_dir)
    except UserError:
        path = None
    if path is None or not (run_dir / "eval.csv").is_file():
        raise UserError(f"{run_dir} is not a run summary (needs config.yaml and eval.csv)")
    try:
        config = yaml.safe_load(path.read_text())
    except yaml.YAMLError as err:
        raise UserError(f"{path} is not valid YAML: {err}".splitlines()[0]) from None
    if not isinstance(config, dict):
        raise UserError(f"{path} is not a run config (a mapping of fields)")
    return config


def _longer_of(first: tuple[Path, dict], second: tuple[Path, dict]) -> tuple[Path, dict]:
    """The longer of two summaries of one run, continued: their configs agree but for length
    and logging, and the shorter eval.csv is the start of the longer one. Of two with the
    same rows, the one with more ``total_steps`` (a run continued past its last eval)."""
    (dir_a, cfg_a), (dir_b, cfg_b) = first, second
    differ = [
        f"{key}: {cfg_a.get(key)} vs {cfg_b.get(key)}"
        for key in sorted((set(cfg_a) | set(cfg_b)) - LENGTH_AND_LOGGING_FIELDS)
        if cfg_a.get(key) != cfg_b.get(key)
    ]
    if differ:
        raise UserError(f"{dir_a} and {dir_b} are not one run: {'; '.join(differ)}")
    rows_a, rows_b = ((d / "eval.csv").read_text().splitlines() for d in (dir_a, dir_b))
    common = min(len(rows_a), len(rows_b))
    if rows_a[:common] != rows_b[:common]:
        raise UserError(f"{dir_a} and {dir_b} are not one run: their eval.csv rows differ")
    length_a, length_b = (
        (len(rows), int(cfg.get("total_steps") or 0))
        for rows, cfg in ((rows_a, cfg_a), (rows_b, cfg_b))
    )
    return first if length_a > length_b else second


def relabel_runs(
    run_dirs: Iterable[Path],
    out: Path,
    overrides: Mapping[str, object] | None = None,
    seeds: set[int] | None = None,
    seed_offset: int = 0,
    longest: bool = False,
) -> list[Path]:
    """Copy each run in ``run_dirs`` whose seed is in ``seeds`` (all if None) to
    ``out/<run name>``, with the config fields in ``overrides`` set and ``seed_offset`` added
    to its seed. Returns the new run directories.

    Runs of the same name are refused, unless ``longest`` is set: then they must be one run
    at several lengths (configs equal but for length and logging, each eval.csv the start of
    the longest), and the longest is copied.

    An override must name a top-level field of :class:`~mcb_maniskill.config.TrainConfig` or
    of the run's config, and a destination must not exist yet, so a typo or a second copy of
    the same run is refused, not merged (so is one directory given twice). Every run is
    checked before the first is copied, so bad input leaves ``out`` as it was."""
    overrides = dict(overrides or {})
    plan: dict[Path, tuple[Path, dict]] = {}
    for run_dir in run_dirs:
        config = _read_config(run_dir)
        unknown = sorted(set(overrides) - set(config) - _TOP_LEVEL_FIELDS)
        if unknown:
            raise UserError(f"{run_dir}: no config field {', '.join(unknown)}")
        if seeds is not None and config["seed"] not in seeds:
            continue
        dest = out / run_dir.name
        if dest in plan and plan[dest][0].resolve() == run_dir.resolve():
            raise UserError(f"{run_dir} is given twice")
        if dest in plan and not longest:
            raise UserError(f"two runs named {run_dir.name}: {plan[dest][0]} and {run_dir}")
        if dest.exists():
            raise UserError(f"{dest} exists already; relabel into a new directory")
        plan[dest] = (
            _longer_of(plan[dest], (run_dir, config)) if dest in plan else (run_dir, config)
        )
    for run_dir, config in plan.values():
        config.update(overrides)
        if not isinstance(config.get("seed"), int):
            raise UserError(f"{run_dir}: the run config needs an integer seed")
        config["seed"] += seed_offset
    if not plan:
        raise UserError("no run matched the seed list")
    for dest, (run_dir, config) in plan.items():
        dest.mkdir(parents=True)
        (dest / "config.yaml").write_text(yaml.safe_dump(config, sort_keys=False))
        for name in SUMMARY_FILES[1:]:
            if (run_dir / name).is_file():
                shutil.copy2(run_dir / name, dest / name)
    return list(plan)
