"""`teachpad bench speed`: the speed and memory numbers of every part, printed, never asserted.

Each part contributes a *section*: a function returning a list of `Measurement`. The physics, learner
and robot sections live in `bench/speed_*.py`; the app adds its own section from `app/` (bench does not
import the app), through `run(extra_sections=...)`.
"""
from __future__ import annotations

import json
import os
import platform
import statistics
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
    target: str = ""  # the target, as text, e.g. "<= 2 ms"
    note: str = ""


Section = Callable[[], list[Measurement]]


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


def run(only: Iterable[str] | None = None, extra_sections: dict[str, Section] | None = None,
        as_json: bool = False, out=print) -> list[Measurement]:
    sections = dict(builtin_sections())
    sections.update(extra_sections or {})
    names = list(only) if only else list(sections)
    unknown = [n for n in names if n not in sections]
    if unknown:
        raise ValueError(f"unknown speed section(s): {', '.join(unknown)}; known: {', '.join(sections)}")
    results: list[Measurement] = []
    if not as_json:
        out("machine: " + ", ".join(f"{k}={v}" for k, v in machine().items()))
    for name in names:
        got = sections[name]()
        results.extend(got)
        if not as_json:
            for m in got:
                target = f"  (target {m.target})" if m.target else ""
                note = f"  [{m.note}]" if m.note else ""
                out(f"{m.section:>8}  {m.name:<58} {m.value:>12.4g} {m.unit:<8}{target}{note}")
    if as_json:
        out(json.dumps({"machine": machine(), "measurements": [asdict(m) for m in results]}, indent=2))
    return results
