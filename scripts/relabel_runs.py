"""Copy run summaries with config fields changed, so that report.py compares them anew.

Usage: python scripts/relabel_runs.py RUN_DIR... --out OUT [--set KEY=VALUE...]
       [--seeds 0-9,12] [--seed-offset N] [--longest]

Each RUN_DIR (config.yaml, eval.csv, optionally replay_stats.json) whose seed is in
``--seeds`` is copied to OUT/<its name>, with every ``--set`` field of its config.yaml
replaced and ``--seed-offset`` added to its seed; the originals are not touched. ``--set``
takes one or more KEY=VALUE up to the next flag, so give it after the run dirs. Every run is
checked before any is copied, and a copy never overwrites: several calls can fill one OUT.
Two RUN_DIRs of one name are refused, unless ``--longest`` is given: then they must be one
run kept at several lengths (continued with ``resume=true``; configs equal but for length
and logging, each eval.csv the start of the longest one), and the longest is copied.
For example, MCB-K2's runs under both contact models pooled against SCR, the stall copies
first, then the slide ones relabelled with seeds that do not clash:

    R=docs/results/runs/hard_v5
    python scripts/relabel_runs.py $R/*_scr_seed* $R/*_stall_mcb_k2_seed* --out /tmp/pool
    python scripts/relabel_runs.py $R/MCBNavHard-v5_mcb_k2_seed* --out /tmp/pool \\
        --set contact_model=stall --seed-offset 1000
    python scripts/report.py /tmp/pool

Bad input is one line, ``error: <message>``, with exit code 2.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from mcb_maniskill.cli import user_errors
from mcb_maniskill.report.relabel import parse_overrides, parse_seeds, relabel_runs


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dirs", type=Path, nargs="+", help="run summary directories")
    parser.add_argument("--out", type=Path, required=True, help="directory to copy into")
    parser.add_argument(
        "--set",
        dest="overrides",
        action="extend",
        nargs="+",
        default=[],
        metavar="KEY=VALUE",
        help="config fields to replace (after the run dirs)",
    )
    parser.add_argument("--seeds", default=None, help="seeds to copy, e.g. 0-9,12 (all)")
    parser.add_argument("--seed-offset", type=int, default=0, help="added to every seed (0)")
    parser.add_argument(
        "--longest", action="store_true", help="copy a run kept at several lengths at its longest"
    )
    args = parser.parse_args(argv)
    seeds = None if args.seeds is None else parse_seeds(args.seeds)
    copied = relabel_runs(
        args.run_dirs,
        args.out,
        parse_overrides(args.overrides),
        seeds,
        seed_offset=args.seed_offset,
        longest=args.longest,
    )
    print(f"{len(copied)} runs copied to {args.out}")
    return 0


if __name__ == "__main__":
    with user_errors():
        raise SystemExit(main())
