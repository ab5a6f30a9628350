"""The physics part of `teachpad bench speed`: how much faster than real time a shot simulates to rest,
on the heaviest real Science Birds level beside the checkout and on every bundled level, plus the cost
of loading (with its settle phase), of a snapshot / restore pair, of a state packet and of a rendered
screen."""
from __future__ import annotations

import os
import statistics
import time
from pathlib import Path

from bench.speed import Measurement, median_seconds
from web_tablet import packets
from web_tablet.game import Game
from web_tablet.level import Level, load_level
from web_tablet.levels import bundled_level_paths

SECTION = "physics"
REPO = Path(__file__).resolve().parent.parent
SHOTS = [(a, p) for a in (8.0, 20.0, 32.0, 45.0, 60.0) for p in (0.75, 1.0)]   # spread over the level
TARGET = ">= 100x"
HEAVY_TARGET = ">= 200x"   # the heaviest shared level


def shared_levels_dir() -> Path | None:
    """The real level files, found as the tests find them ($TEACHPAD_SHARED or ../shared)."""
    for c in (os.environ.get("TEACHPAD_SHARED"), REPO.parent / "shared"):
        if c and (Path(c) / "levels" / "sciencebirds").is_dir():
            return Path(c) / "levels" / "sciencebirds"
    return None


def heaviest_shared_level() -> Level | None:
    root = shared_levels_dir()
    if root is None:
        return None
    levels = [load_level(p) for p in sorted(root.rglob("*.xml")) if not p.name.endswith("_solution.xml")]
    return max(levels, key=lambda lv: len(lv.objects()))


def shot_ratios(level: Level) -> tuple[list[float], list[float]]:
    """Simulated / elapsed seconds for each of SHOTS, each from the level's start (a restored snapshot):
    by the wall clock and by this process's CPU time (the latter is what an idle machine would show
    when other work shares the cores)."""
    game = Game(level)
    start = game.snapshot()
    wall, cpu = [], []
    for angle, power in SHOTS:
        game.restore(start)
        w0, c0 = time.perf_counter(), time.process_time()
        out = game.launch(angle, power)
        wall.append(out.sim_seconds / max(time.perf_counter() - w0, 1e-9))
        cpu.append(out.sim_seconds / max(time.process_time() - c0, 1e-9))
    return wall, cpu


def _load_note() -> str:
    try:
        return f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores"
    except OSError:
        return ""


def section() -> list[Measurement]:
    out: list[Measurement] = []
    heavy = heaviest_shared_level()
    if heavy is None:
        out.append(Measurement(SECTION, "shot to rest, heaviest shared level", float("nan"), "x", HEAVY_TARGET,
                               "skipped: ../shared (real level files) is not beside this checkout"))
    else:
        label = f"{heavy.name}, {len(heavy.objects())} objects"
        wall, cpu = shot_ratios(heavy)
        out.append(Measurement(SECTION, f"shot to rest, heaviest shared ({label}) median", statistics.median(wall),
                               "x", HEAVY_TARGET, f"wall clock; min {min(wall):.0f}x over {len(wall)} shots; {_load_note()}"))
        out.append(Measurement(SECTION, f"shot to rest, heaviest shared ({heavy.name}) median, CPU time",
                               statistics.median(cpu), "x", HEAVY_TARGET, f"min {min(cpu):.0f}x"))
        out.append(Measurement(SECTION, f"load + settle ({heavy.name})", median_seconds(lambda: Game(heavy), 5) * 1e3,
                               "ms"))
        game = Game(heavy)
        out.append(Measurement(SECTION, f"snapshot + restore ({heavy.name})",
                               median_seconds(lambda: game.restore(game.snapshot()), 9) * 1e3, "ms"))
        text = packets.state_packet(game, 0)
        out.append(Measurement(SECTION, f"state packet build ({heavy.name})",
                               median_seconds(lambda: packets.state_packet(game, 0), 21) * 1e3, "ms",
                               note=f"{len(text)} bytes"))
        out.append(Measurement(SECTION, f"state packet parse ({heavy.name})",
                               median_seconds(lambda: packets.parse_state_packet(text), 21) * 1e3, "ms"))
    from web_tablet.render import render_png
    shown = Game(load_level(bundled_level_paths()[-1]))
    out.append(Measurement(SECTION, f"render the tablet screen as PNG ({shown.level.name})",
                           median_seconds(lambda: render_png(shown), 7) * 1e3, "ms"))
    for path in bundled_level_paths():
        level = load_level(path)
        wall, cpu = shot_ratios(level)
        out.append(Measurement(SECTION, f"shot to rest, bundled {level.name} median", statistics.median(wall), "x",
                               TARGET, f"wall clock; min {min(wall):.0f}x; CPU time median {statistics.median(cpu):.0f}x"))
    return out
