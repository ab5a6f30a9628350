"""`teachpad bench ...`."""
from __future__ import annotations

import sys

from bench import speed


def register(sub, extra_speed_sections=None) -> None:
    """Add `bench` and its subcommands. `extra_speed_sections` is a callable giving sections of parts
    bench may not import (the app)."""
    bench = sub.add_parser("bench", help="benchmarks and the paper's experiments")
    bsub = bench.add_subparsers(dest="bench_command", metavar="BENCH", required=True)
    p = bsub.add_parser("speed", help="speed and memory of every part (printed, not asserted)")
    p.add_argument("--only", nargs="*", help="section names to run (default: all)")
    p.add_argument("--json", action="store_true", help="print the results as JSON, and nothing else on stdout")
    p.add_argument("--compare", metavar="FILE", help="print each figure beside the one in FILE (an earlier --json "
                                                     "output) and the ratio now / then")
    p.add_argument("--seconds", type=float, help="how long the sections that run for a set time run "
                                                  "(the classroom: 60 s unless given)")

    p.add_argument("--markdown", metavar="FILE", help="print the figures with a goal of FILE (a --json output) as "
                                                      "a Markdown table, and run nothing")

    def run_speed(args) -> int:
        extra = extra_speed_sections() if extra_speed_sections else {}
        try:
            if args.markdown:
                print(speed.markdown(speed.load_results(args.markdown, raw=True)), end="")
                return 0
            speed.run(args.only, extra, as_json=args.json, compare=args.compare, seconds=args.seconds)
        except ValueError as e:
            print(f"teachpad bench speed: {e}", file=sys.stderr)
            return 2
        return 0

    p.set_defaults(func=run_speed)

    from bench import generalise, table1
    table1.add_parser(bsub)
    generalise.add_parser(bsub)
