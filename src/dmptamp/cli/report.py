"""`dmptamp report RUN_DIR`: one self-contained HTML page of a run directory (results, figures, video)."""

from __future__ import annotations

import argparse
from pathlib import Path

from dmptamp.cli.common import info


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("report", help="write a self-contained HTML report of a run directory", description=__doc__)
    p.add_argument("run_dir", metavar="RUN_DIR", help="a folder with run.json (and train.json, figures/, *.mp4), "
                                                     "as `dmptamp demo` writes")
    p.add_argument("--out", metavar="PATH", help="where to write the page (default RUN_DIR/report.html)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from dmptamp.experiments.reporting.report import find_figures, write_report

    path = write_report(args.run_dir, args.out)
    figures = find_figures(Path(args.run_dir))
    if figures:
        info(f"embedded {len(figures)} figure(s) from {', '.join(sorted({str(f.parent) for f in figures}))}")
    else:
        info(f"warning: no figures (*.png) in {args.run_dir}/figures/ or {args.run_dir}/; write them with "
             f"`dmptamp run --figures {args.run_dir}/figures`")
    print(f"report written to {path} ({path.stat().st_size / 1e6:.1f} MB)")
    return 0
