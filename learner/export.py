"""The CSV export of a case library: one row per case with its provenance, outcome and encoded features.
It owns the CSV layout only; it reads the library through its public `spec` and `cases()` and must not
write to it nor import learner.library."""
from __future__ import annotations

import csv
import json


def write_csv(lib, fh) -> int:
    """Every case, one row each: provenance, outcome, encoded features (numbers and strings as they
    are, vectors and point sets as JSON); returns the number of rows."""
    lib._require_spec()
    p_names, s_names = lib.spec.problem_names, lib.spec.solution_names
    header = (["id", "kind", "source", "level", "session", "time", "score", "log_score", "killed",
               "success", "reused"] + [f"problem.{n}" for n in p_names] + [f"solution.{n}" for n in s_names])
    cases = lib.cases(kind=None)
    w = csv.writer(fh)
    w.writerow(header)
    for c in cases:
        o = c.outcome
        w.writerow([c.id, c.kind, c.provenance.source, c.provenance.level, c.provenance.session,
                    c.provenance.time, "" if o is None else o.score, "" if o is None else o.log_score,
                    "" if o is None else o.killed, "" if o is None else int(o.success),
                    "" if c.reused is None else c.reused]
                   + [_csv_value(c.problem[n]) for n in p_names]
                   + [_csv_value(c.solution[n]) for n in s_names])
    return len(cases)


def _csv_value(v):
    """A feature value in a CSV cell: a string or number as it is (the writer quotes as CSV needs),
    a vector or point set as JSON."""
    return v if isinstance(v, (str, int, float)) else json.dumps(v)
