"""Copies of run summaries with config fields changed, for comparisons the grouping rules do
not make on their own.

The report compares methods within one condition (see :mod:`.conditions`). Some questions
cut across conditions or seeds: MCB-K2 pooled over both contact models, MCB-K2 under one
contact model against the other, or one batch of seeds alone. :func:`relabel_runs` copies
the summary files of chosen runs into a new directory, with config fields set to new values
and the seed shifted where two copies would otherwise share one, so that
``scripts/report.py`` run on that directory makes the comparison. The originals are not
touched.
"""

from __future__ import annotations

import shutil
from collections.abc import Iterable, Mapping
from pathlib import Path

import yaml

from ..errors import UserError

SUMMARY_FILES = ("config.yaml", "eval.csv", "replay_stats.json")
"""The files of a committed run summary; ``replay_stats.json`` is copied where it exists."""


def parse_seeds(spec: str) -> set[int]:
    """Seeds from ``"0-9,12"``: comma-separated seeds and inclusive ranges."""
    seeds: set[int] = set()
    for part in spec.split(","):
        lo, sep, hi = part.strip().partition("-")
        try:
            seeds.update(range(int(lo), int(hi if sep else lo) + 1))
        except ValueError:
            raise UserError(f"bad seed list {spec!r}: use e.g. 0-9,12") from None
    return seeds


def parse_overrides(items: Iterable[str]) -> dict[str, object]:
    """``key=value`` strings as a dict, each value read as YAML (``1``, ``stall``, ``null``)."""
    overrides: dict[str, object] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise UserError(f"bad override {item!r}: use key=value")
        overrides[key] = yaml.safe_load(value)
    return overrides


def relabel_runs(
    run_dirs: Iterable[Path],
    out: Path,
    overrides: Mapping[str, object] | None = None,
    seeds: set[int] | None = None,
    seed_offset: int = 0,
) -> list[Path]:
    """Copy each run in ``run_dirs`` whose seed is in ``seeds`` (all if None) to
    ``out/<run name>``, with the config fields in ``overrides`` set and ``seed_offset`` added
    to its seed. Returns the new run directories.

    An override must name a field the run's config.yaml already has, and a destination must
    not exist yet, so a typo or a second copy of the same run is refused, not merged."""
    overrides = dict(overrides or {})
    copied = []
    for run_dir in run_dirs:
        config_path = run_dir / "config.yaml"
        if not config_path.is_file() or not (run_dir / "eval.csv").is_file():
            raise UserError(f"{run_dir} is not a run summary (needs config.yaml and eval.csv)")
        config = yaml.safe_load(config_path.read_text())
        unknown = sorted(set(overrides) - set(config))
        if unknown:
            raise UserError(f"{config_path} has no field {', '.join(unknown)}")
        if seeds is not None and config["seed"] not in seeds:
            continue
        dest = out / run_dir.name
        if dest.exists():
            raise UserError(f"{dest} exists already; relabel into a new directory")
        dest.mkdir(parents=True)
        config.update(overrides)
        config["seed"] += seed_offset
        (dest / "config.yaml").write_text(yaml.safe_dump(config, sort_keys=False))
        for name in SUMMARY_FILES[1:]:
            if (run_dir / name).is_file():
                shutil.copy2(run_dir / name, dest / name)
        copied.append(dest)
    if not copied:
        raise UserError("no run matched the seed list")
    return copied
