"""The `teachpad` subcommands of learner/: `teachpad spec check FILE [--packet SAMPLE.xml ...]`."""
from __future__ import annotations

from pathlib import Path

from learner.spec import check_spec, parse_spec


def register(sub) -> None:
    """Add this package's subcommands to the `teachpad` parser."""
    spec = sub.add_parser("spec", help="feature specs of the learner")
    ssub = spec.add_subparsers(dest="spec_command", metavar="SPEC", required=True)
    check = ssub.add_parser("check", help="check a feature spec (exit 0 and a summary, or 1 and the problems)")
    check.add_argument("file", help="the spec (XML)")
    check.add_argument("--packet", action="append", default=[], metavar="SAMPLE.xml",
                       help="a sample packet to extract the features from (repeatable)")
    check.set_defaults(func=run_check)


def run_check(args) -> int:
    path = Path(args.file)
    try:
        text = path.read_bytes()
        samples = [(p, Path(p).read_bytes()) for p in args.packet]
    except OSError as e:
        print(f"{e.filename}: cannot read: {e.strerror}")
        return 1
    problems = check_spec(text, str(path), samples)
    if problems:
        for p in problems:
            print(p)
        return 1
    print(summary(parse_spec(text, str(path)), len(samples)))
    return 0


def summary(spec, n_samples: int = 0) -> str:
    def describe(f):
        weight = "learned" if f.weight is None else f"weight {f.weight:g}"
        return f"  {f.name}: {f.type_key}, metric {f.metric}, {weight}"

    lines = [f"{spec.source}: spec {spec.name!r} is valid",
             f" problem (<{spec.problem_packet}>): {len(spec.problem)} features"]
    lines += [describe(f) for f in spec.problem]
    lines.append(f" solution (<{spec.solution_packet}>): {len(spec.solution)} features")
    lines += [f"  {f.name}: {f.type_key}, metric {f.metric}" for f in spec.solution]
    if spec.outcome:
        lines.append(f" outcome from <{spec.outcome.packet}>")
    lines.append(f" retrieval {spec.strategy}, k={spec.k}, target {spec.target}; reuse {spec.reuse}")
    if n_samples:
        lines.append(f" {n_samples} sample packet(s) extract cleanly")
    return "\n".join(lines)
