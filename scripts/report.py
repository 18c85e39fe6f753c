"""Turn a directory of training runs into the paper's tables, figures and claims table.

Usage: python scripts/report.py DIR [--out OUT] [--page PAGE] [--baseline METHOD]
(default OUT: DIR/report)

The runs below DIR (at any depth) are grouped into conditions (task pair, contact model and
every other setting but method, K, tau, seed, run length and logging). One condition: its
report is OUT/report.md; several: OUT/<condition>/report.md each. OUT also gets claims.md,
claims.csv and index.md. ``--page`` also refreshes the generated blocks of a Markdown page
(``<!-- report:NAME -->`` ... ``<!-- /report:NAME -->``, see ``mcb_maniskill.report.page``),
such as docs/results.md. ``--baseline`` (default SCR) names the method label, e.g. MCB-K2,
that each condition's tables compare every method with; the claims always compare with SCR,
as the paper does. Bad input is one line, ``error: <message>``, with exit code 2
(``main`` itself raises :class:`~mcb_maniskill.report.ReportError`, a UserError).
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

from mcb_maniskill.cli import user_errors
from mcb_maniskill.report import BASELINE, report_sweep


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sweep_dir", type=Path, help="directory holding run dirs (with eval.csv)")
    parser.add_argument("--out", type=Path, default=None, help="output dir (DIR/report)")
    parser.add_argument("--page", type=Path, default=None, help="Markdown page to refresh")
    parser.add_argument(
        "--baseline", default=BASELINE, help="method the tables compare with (SCR), e.g. MCB-K2"
    )
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    report = report_sweep(args.sweep_dir, args.out, args.page, args.baseline)
    print(f"report written to {report}")
    return 0


if __name__ == "__main__":
    with user_errors():
        raise SystemExit(main())
