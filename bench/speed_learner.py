"""`teachpad bench speed`, learner part: retrieval with the default slingshot spec at 1k / 10k / 100k
cases, weight learning at 300 / 3000 cases, encoding per case, storing per case, and peak memory at
100k. Printed, never asserted.

The large case bases are synthetic encoded slingshot states (level, score, birds, pigs at plausible
places, with a launch that depends on the first pig), appended straight to the in-memory store, because
what is measured is the query and the fit, not the teaching of 100k shots. Encoding and storing are
measured on real packets from a bundled level.
"""
from __future__ import annotations

import os
import tempfile
import time
import tracemalloc

import numpy as np

import web_tablet
from bench.speed import Measurement, median_seconds
from learner.columns import CaseStore
from learner.extraction import Encoder
from learner.library import CaseLibrary
from learner.retrieval import AdaptiveRetriever, KNNRetriever
from learner.spec import load_spec
from web_tablet import packets
from web_tablet.ballistics import first_contact
from web_tablet.game import Game
from web_tablet.level import load_level
from web_tablet.levels import bundled_level_paths

SECTION = "learner"
DEFAULT_SPEC = web_tablet.DEFAULT_SPEC_PATH
LEVELS = ("01-direct", "02-tower", "03-stone", "04-mixed")


def synthetic_case(rng: np.random.Generator) -> tuple[dict, dict]:
    n_pigs = int(rng.integers(0, 6))
    pigs = [(float(rng.uniform(-3, 9)), float(rng.uniform(-3.3, 2))) for _ in range(n_pigs)]
    problem = {"score": int(rng.integers(0, 60)) * 500, "level": str(rng.choice(LEVELS)),
               "birdsLeft": int(rng.integers(0, 5)), "pigsLeft": n_pigs, "pigs": pigs}
    target = pigs[0] if pigs else (5.0, -3.0)
    solution = {"angle": float(np.clip(10 + 4 * target[0] + 6 * target[1] + rng.normal(0, 2), -80, 85)),
                "power": float(np.clip(0.5 + 0.04 * target[0] + rng.normal(0, 0.03), 0.05, 1.0)),
                "aim": [(target[0] - 0.3, target[1] + 0.1)]}
    return problem, solution


def synthetic_store(spec, n: int, seed: int = 0) -> CaseStore:
    rng = np.random.default_rng(seed)
    store = CaseStore(spec.problem, spec.solution)
    for i in range(n):
        problem, solution = synthetic_case(rng)
        store.append(i + 1, problem, solution)
    return store


def median_wall_and_cpu(fn, repeats: int, warmup: int = 1) -> tuple[float, float]:
    """Median wall and CPU seconds of `fn()`: on a shared machine the wall time also counts the time
    other processes held the cores, the CPU time does not."""
    for _ in range(warmup):
        fn()
    wall, cpu = [], []
    for _ in range(repeats):
        w, c = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - w)
        cpu.append(time.process_time() - c)
    return float(np.median(wall)), float(np.median(cpu))


def _timed(name: str, fn, repeats: int, scale: float, unit: str, target: str = "", note: str = "",
           warmup: int = 1) -> list[Measurement]:
    wall, cpu = median_wall_and_cpu(fn, repeats, warmup)
    return [Measurement(SECTION, name, wall * scale, unit, target, note),
            Measurement(SECTION, f"{name}, CPU time", cpu * scale, unit, target)]


def _retrieval(spec, sizes=(1_000, 10_000, 100_000)) -> list[Measurement]:
    out = []
    targets = {(1, 10_000): "<= 2 ms", (1, 100_000): "<= 20 ms", (4, 10_000): "<= 1 ms", (4, 100_000): "<= 8 ms"}
    rng = np.random.default_rng(99)
    queries = [synthetic_case(rng)[0] for _ in range(20)]
    for n in sizes:
        store = synthetic_store(spec, n)
        knn = KNNRetriever(spec, k=1).fit(store)
        it = iter(queries * 100)
        out += _timed(f"retrieval k=1, default spec, {n} cases", lambda: knn.query(next(it)), 15, 1e3, "ms",
                      targets.get((1, n), ""), "median of 15 queries", warmup=2)
        out += _timed(f"retrieval k=4, default spec, {n} cases", lambda: knn.query(next(it), 4), 15, 1e3, "ms",
                      targets.get((4, n), ""), "median of 15 queries", warmup=2)
    return out


def _weight_learning(spec, sizes=(300, 3_000)) -> list[Measurement]:
    out = []
    targets = {300: "<= 60 ms", 3_000: "<= 400 ms"}
    for n in sizes:
        store = synthetic_store(spec, n, seed=n)
        out += _timed(f"weight learning (F1, 5-fold CV), {n} cases", lambda: AdaptiveRetriever(spec, seed=0).fit(store),
                      3, 1e3, "ms", targets[n], "cold fit: cross-validated shrinkage, adaptation check")
        warm = AdaptiveRetriever(spec, seed=0).fit(store)
        out += _timed(f"weight refit (warm start, lambda kept), {n} cases", lambda: warm.fit(store), 3, 1e3, "ms",
                      warmup=0)
    return out


def _real_packets():
    game = Game(load_level(bundled_level_paths()[-1]), seed=0)
    state = packets.state_packet(game, 1, 0)
    touch = packets.touch_packet(2, 0.0, "teacher", game.level.name, 0, (212.0, 540.0, 0.0),
                                 (150.0, 585.0, 0.6), (35.0, 0.8), aim=first_contact(game, 35.0, 0.8))
    return state, touch


def _encoding_and_storing(spec) -> list[Measurement]:
    state, touch = _real_packets()
    enc = Encoder(spec)
    t = median_seconds(lambda: (enc.problem(state), enc.solution(touch)), repeats=200, warmup=5)
    out = [Measurement(SECTION, f"encoding per case (state {len(state)} B + touch packet)", t * 1e6, "us")]
    with tempfile.TemporaryDirectory() as d:
        lib = CaseLibrary(os.path.join(d, "speed.sqlite"), "slingshot")
        lib.reencode(spec)
        t = median_seconds(lambda: lib.add_case(state, touch), repeats=30, warmup=2)
        out.append(Measurement(SECTION, "store one case (own transaction, WAL, synchronous=FULL)", t * 1e3, "ms"))
        lib.add_cases([(state, touch, None, None)] * 2000)
        lib.close()
        t0 = time.perf_counter()
        CaseLibrary(os.path.join(d, "speed.sqlite"), "slingshot").close()
        out.append(Measurement(SECTION, "reopen a library of 2032 cases (load + decode)",
                               (time.perf_counter() - t0) * 1e3, "ms"))
    return out


def _peak_memory(spec, n: int = 100_000) -> list[Measurement]:
    tracemalloc.start()
    store = synthetic_store(spec, n)
    built = tracemalloc.get_traced_memory()[0]
    knn = KNNRetriever(spec, k=1).fit(store)
    knn.query(synthetic_case(np.random.default_rng(1))[0])
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return [Measurement(SECTION, f"memory of {n} encoded cases (default spec)", built / 2**20, "MB"),
            Measurement(SECTION, f"peak memory, {n} cases, fit + query", peak / 2**20, "MB",
                        "", "tracemalloc (numpy arrays included)")]


def section() -> list[Measurement]:
    spec = load_spec(DEFAULT_SPEC)
    return _retrieval(spec) + _weight_learning(spec) + _encoding_and_storing(spec) + _peak_memory(spec)
