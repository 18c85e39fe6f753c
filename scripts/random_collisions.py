"""Collisions per step of a uniformly random policy, per env id (task calibration).

Usage: python scripts/random_collisions.py [ENV_ID ...] [--layouts 5] [--steps 2000]

Each env id is driven with uniform random actions in [-1, 1]^2 (SCR: K = 1, reset on
every collision, success or timeout) for ``--steps`` steps on each of ``--layouts``
layouts (layout offsets 0, 1, ...), seeded, so the numbers repeat exactly.
"""

from __future__ import annotations

import argparse

from mcb_maniskill.calibration import random_collision_rate
from mcb_maniskill.config import ENV_IDS


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("env_ids", nargs="*", help=f"default: all of {list(ENV_IDS)}")
    parser.add_argument("--layouts", type=int, default=5, help="layouts per env id")
    parser.add_argument("--steps", type=int, default=2000, help="steps per layout")
    args = parser.parse_args(argv)
    if args.layouts < 1 or args.steps < 1:
        parser.error("--layouts and --steps must be >= 1")
    unknown = sorted(set(args.env_ids) - set(ENV_IDS))
    if unknown:
        parser.error(f"unknown env ids {unknown}; use some of {list(ENV_IDS)}")
    for env_id in args.env_ids or ENV_IDS:
        rate, episodes = random_collision_rate(env_id, args.layouts, args.steps)
        print(f"{env_id}: collisions_per_step={rate:.4f} episodes={episodes}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
