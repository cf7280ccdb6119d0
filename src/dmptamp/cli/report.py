"""`dmptamp report RUN_DIR`: one self-contained HTML page of a run directory (results, figures, video)."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("report", help="write a self-contained HTML report of a run directory", description=__doc__)
    p.add_argument("run_dir", metavar="RUN_DIR", help="a folder with run.json (and train.json, figures/, *.mp4), "
                                                     "as `dmptamp demo` writes")
    p.add_argument("--out", metavar="PATH", help="where to write the page (default RUN_DIR/report.html)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from dmptamp.experiments.report import write_report

    path = write_report(args.run_dir, args.out)
    print(f"report written to {path} ({path.stat().st_size / 1e6:.1f} MB)")
    return 0
