"""`teachpad bench speed`: the speed and memory numbers of every part, printed, never asserted.

Each part contributes a *section*: a function returning a list of `Measurement`. The physics, learner
and robot sections live in `bench/speed_*.py`; the app adds its own section from `app/` (bench does not
import the app), through `run(extra_sections=...)`.
"""
from __future__ import annotations

import contextlib
import functools
import inspect
import json
import math
import os
import platform
import statistics
import sys
import time
from dataclasses import asdict, dataclass
from typing import Callable, Iterable

import numpy as np


@dataclass
class Measurement:
    section: str
    name: str
    value: float
    unit: str
    target: str = ""  # the goal, as text, e.g. "<= 2 ms"
    note: str = ""
    series: list | None = None  # figures over time, rows of [seconds, value, ...] (JSON only)


Section = Callable[[], list[Measurement]]
HIGHER_IS_BETTER = {"x", "k msg/s"}   # units of rates; every other figure (time, share, memory) is a cost


def median_seconds(fn: Callable[[], object], repeats: int = 7, warmup: int = 1) -> float:
    """Median wall time of `fn()` over `repeats` runs after `warmup` untimed runs."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def machine() -> dict:
    """What the numbers were measured on."""
    return {
        "platform": platform.platform(),
        "processor": _cpu_model() or platform.processor() or platform.machine(),
        "cpus": os.cpu_count(),
        "memory_gb": round(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**30, 1)
        if hasattr(os, "sysconf") else None,
        "load_1min": round(os.getloadavg()[0], 2) if hasattr(os, "getloadavg") else None,
        "python": platform.python_version(),
        "numpy": np.__version__,
    }


def _cpu_model() -> str:
    """The CPU's marketing name on Linux ("" elsewhere): platform.processor() is often empty there."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return ""


def builtin_sections() -> dict[str, Section]:
    """The sections bench knows itself, by name, imported lazily so one broken part does not hide the rest."""
    from bench import speed_sections

    return speed_sections.SECTIONS


def load_results(path, raw: bool = False) -> dict:
    """An earlier `--json` output, its figures by (section, name) (`raw`: as they are in the file); a file
    that is not one is refused with its name."""
    try:
        with open(path, encoding="utf-8") as f:
            data = json.load(f)
        by_name = {(m["section"], m["name"]): m for m in data["measurements"]}
        if not all(isinstance(m["value"], (int, float, type(None))) for m in by_name.values()):
            raise ValueError("a value is not a number")
        return data if raw else {"machine": data.get("machine", {}), "measurements": by_name}
    except (OSError, ValueError, KeyError, TypeError, AttributeError) as e:
        raise ValueError(f"{path}: not a `teachpad bench speed --json` output ({e})") from None


def ratio(now: float, before: float) -> float:
    """now / before (nan when either is missing or the earlier one is 0)."""
    if before is None or not math.isfinite(before) or before == 0 or not math.isfinite(now):
        return float("nan")
    return now / before


def _compared(m: Measurement, earlier: dict | None) -> str:
    """ "  was V, xR faster/slower" beside a figure, or "  new" when the earlier run lacked it."""
    if earlier is None:
        return ""
    old = earlier["measurements"].get((m.section, m.name))
    if old is None:
        return "  (not in the earlier run)"
    r = ratio(m.value, old["value"])
    if not math.isfinite(r):
        return "  was not measured" if old["value"] is None else f"  was {old['value']:.4g}"
    better = r > 1 if m.unit in HIGHER_IS_BETTER else r < 1
    word = "same" if abs(r - 1) < 0.005 else ("better" if better else "worse")
    return f"  was {old['value']:.4g}, ratio {r:.3g} ({word})"


@contextlib.contextmanager
def stdout_to_stderr():
    """Send everything written to stdout meanwhile to stderr: viser prints its banner and "Server
    stopped" whatever `verbose` says, and child processes inherit the descriptor, so this works on
    file descriptor 1 as well as on `sys.stdout`."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        os.dup2(2, 1)
        with contextlib.redirect_stdout(sys.stderr):
            yield
    finally:
        sys.stderr.flush()
        os.dup2(saved, 1)
        os.close(saved)


def run(only: Iterable[str] | None = None, extra_sections: dict[str, Section] | None = None,
        as_json: bool = False, compare: str | None = None, seconds: float | None = None,
        out=print) -> list[Measurement]:
    """Run the sections named in `only` (default: all) and print their figures, as text (beside the
    figures of the earlier `--json` output `compare`, with the ratio) or as JSON on stdout alone.
    `seconds`: how long the sections that run for a set time (they take a `seconds` argument) run."""
    sections = dict(builtin_sections())
    sections.update(extra_sections or {})
    names = list(only) if only else list(sections)
    unknown = [n for n in names if n not in sections]
    if unknown:
        raise ValueError(f"unknown speed section(s): {', '.join(unknown)}; known: {', '.join(sections)}")
    earlier = load_results(compare) if compare else None
    results: list[Measurement] = []
    measured_on, t0 = machine(), time.perf_counter()
    if not as_json:
        out("machine: " + ", ".join(f"{k}={v}" for k, v in measured_on.items()))
        if earlier:
            out(f"compared with {compare}: " + ", ".join(f"{k}={v}" for k, v in earlier["machine"].items()))
    for name in names:
        section = sections[name]
        if seconds is not None and "seconds" in inspect.signature(section).parameters:
            section = functools.partial(section, seconds=seconds)
        with stdout_to_stderr() if as_json else contextlib.nullcontext():
            got = section()
        results.extend(got)
        if not as_json:
            for m in got:
                target = f"  (target {m.target})" if m.target else ""
                note = f"  [{m.note}]" if m.note else ""
                out(f"{m.section:>8}  {m.name:<58} {m.value:>12.4g} {m.unit:<8}{target}{_compared(m, earlier)}{note}")
    if as_json:
        rows = [asdict(m) for m in results]
        if earlier:
            for row in rows:
                old = earlier["measurements"].get((row["section"], row["name"]))
                row["before"] = None if old is None else old["value"]
                row["ratio"] = None if old is None else _json_number(ratio(row["value"], old["value"]))
        measured_on["load_1min_end"] = machine()["load_1min"]
        measured_on["seconds"] = round(time.perf_counter() - t0, 1)
        doc = {"machine": measured_on, "measurements": [{**r, "value": _json_number(r["value"])} for r in rows]}
        if earlier:
            doc["compared_with"] = {"file": str(compare), "machine": earlier["machine"]}
        out(dumps(doc))
    return results


def dumps(doc: dict) -> str:
    """JSON with one line per figure (a committed run diffs figure by figure)."""
    parts = [f" {json.dumps(k)}: {json.dumps(v)}" for k, v in doc.items() if k != "measurements"]
    rows = ",\n".join("  " + json.dumps(m) for m in doc["measurements"])
    return "{\n" + ",\n".join(parts + [f' "measurements": [\n{rows}\n ]']) + "\n}"


def markdown(doc: dict) -> str:
    """The figures of a `--json` output that have a goal, as a Markdown table, with the machine and
    load they were measured at."""
    m = doc["machine"]
    lines = [f"Measured on {m.get('cpus')} cores ({m.get('processor')}), Python {m.get('python')}, load average "
             f"{m.get('load_1min')} at the start and {m.get('load_1min_end')} at the end of the "
             f"{m.get('seconds', 0) / 60:.0f}-minute run.", "",
             "| part | figure | measured | goal | note |", "|---|---|---|---|---|"]
    for row in doc["measurements"]:
        if row.get("target"):
            value = "not measured" if row["value"] is None else f"{row['value']:.4g} {row['unit']}"
            cells = [row["section"], row["name"], value, row["target"], row.get("note", "")]
            lines.append("| " + " | ".join(c.replace("|", "/") for c in cells) + " |")
    return "\n".join(lines) + "\n"


def _json_number(v: float):
    """JSON has no NaN: a skipped figure is null."""
    return v if isinstance(v, (int, float)) and math.isfinite(v) else None
