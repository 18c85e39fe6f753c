"""Turn a sweep directory of training runs into the paper's tables and figures.

Usage: python scripts/report.py SWEEP_DIR [--out DIR]   (default DIR: SWEEP_DIR/report)
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

from mcb_maniskill.report import ReportError, report_sweep


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sweep_dir", type=Path, help="directory holding run dirs (with eval.csv)")
    parser.add_argument("--out", type=Path, default=None, help="output dir (SWEEP_DIR/report)")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    try:
        report = report_sweep(args.sweep_dir, args.out)
    except ReportError as err:
        parser.error(str(err))
    print(f"report written to {report}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
