"""`teachpad recover`, `teachpad log summary` and `teachpad replay`: the command line of recordings.
Exit codes as everywhere: 0 success, 1 a check that found problems, 2 bad input."""
from __future__ import annotations

import json
from pathlib import Path

from recording import summary as log_summary
from recording.reader import LogError, read_log
from recording.recover import recover


def register(sub) -> None:
    p = sub.add_parser("recover", help="turn an unfinished or damaged session recording into a valid, indexed "
                                       "file (in place only when nothing is lost; else beside it)")
    p.add_argument("log", type=Path, help="the .mcap file")
    p.add_argument("-o", "--out", type=Path, help="write here instead of in place (LOG is kept)")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.set_defaults(func=run_recover)

    lg = sub.add_parser("log", help="session recordings")
    lsub = lg.add_subparsers(dest="log_command", metavar="LOG_COMMAND", required=True)
    s = lsub.add_parser("summary", help="library growth, demonstrations, trials, scores, interaction time")
    s.add_argument("log", type=Path, help="the .mcap file (finished or not)")
    s.add_argument("--csv", type=Path, help="write the timeline (one row per event) as CSV")
    s.add_argument("--png", type=Path, help="plot of library growth and scores (default: LOG with .png)")
    s.add_argument("--json", action="store_true", help="print the summary as JSON")
    s.set_defaults(func=run_summary)
    lay = lsub.add_parser("layout", help="write the Foxglove layout for session recordings")
    lay.add_argument("-o", "--out", type=Path, default=Path("teachpad_layout.json"),
                     help="the layout JSON to write (default teachpad_layout.json)")
    lay.set_defaults(func=run_layout)

    from recording import replay  # needs the learner; the other commands do not

    replay.register(sub)


def run_recover(args) -> int:
    """Exit 0: recovered with nothing lost (or nothing to do); 1: something could not be read (the
    original is kept), or nothing recovered; 2: not a recording, or being written."""
    try:
        report = recover(args.log, args.out)
    except LogError as e:
        print(f"teachpad recover: {e}")
        return 2
    if args.json:
        print(json.dumps(report.as_dict(), indent=2))
    else:
        print(report.describe())
        for problem in report.problems:
            print(f"  {problem}")
    return 0 if report.nothing_to_do or report.lossless else 1


def run_summary(args) -> int:
    try:
        recording = read_log(args.log)
    except LogError as e:
        print(f"teachpad log summary: {e}")
        return 2
    summary = log_summary.summarize(recording)
    png = args.png or args.log.with_suffix(".png")
    log_summary.plot(summary, png)
    if args.csv:
        log_summary.write_csv(summary, args.csv)
    if args.json:
        print(json.dumps({**summary.as_dict(), "png": str(png), "csv": str(args.csv or "")}, indent=2))
    else:
        print(log_summary.describe(summary))
        print(f"  plot: {png}" + (f"; timeline CSV: {args.csv}" if args.csv else ""))
    return 0


def run_layout(args) -> int:
    from recording.layout import write_layout
    from robot.model import URDF_PATH

    write_layout(args.out, URDF_PATH)
    print(f"{args.out}: Foxglove layout (Layouts -> Import from file...), URDF {URDF_PATH}")
    return 0
