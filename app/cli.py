"""The `teachpad` command line. Each package adds its own subcommands through a `register(subparsers)`
function in its `cli` module; this module only joins them. A handler returns the process exit code:
0 success, 1 a check that found problems, 2 bad input."""
from __future__ import annotations

import argparse
import sys

from app import reach as app_reach
from app import serve_cli
from bench import cli as bench_cli
from learner import cli as learner_cli
from recording import cli as recording_cli
from robot import cli as robot_cli
from web_tablet import cli as tablet_cli


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="teachpad",
        description="Teach Darwin a slingshot game on a shared tablet.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    tablet_cli.register(sub)
    learner_cli.register(sub)
    app_reach.register(robot_cli.register(sub))
    bench_cli.register(sub, extra_speed_sections=_app_speed_sections)
    recording_cli.register(sub)
    serve_cli.register(sub)
    return parser


def _app_speed_sections() -> dict:
    from app import speed, speed_classroom
    from recording import speed as recording_speed

    return {"app": speed.section, "classroom": speed_classroom.section,
            "recorder": lambda: recording_speed.section(speed.workstation_cpu)}


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    argv = sys.argv[1:] if argv is None else list(argv)
    args = parser.parse_args(argv or ["serve"])  # `teachpad` alone starts the workstation
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    return int(args.func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
