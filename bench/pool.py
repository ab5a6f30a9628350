"""Running independent bench jobs in parallel: a local process pool by default, or a Dask cluster
(`dask.distributed`, the optional `dask` extra) when given its scheduler address. Results come back in
job order whatever order they finish in, so a run is the same however it was spread out."""
from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Callable, Sequence, TypeVar

from bench.progress import ProgressBar

J = TypeVar("J")
R = TypeVar("R")


def run_jobs(fn: Callable[[J], R], jobs: Sequence[J], workers: int | None = None,
             dask_address: str | None = None, progress: ProgressBar | None = None,
             label: Callable[[J], str] = str) -> list[R]:
    """`[fn(job) for job in jobs]`, computed in parallel. `fn` must be a module-level function and
    jobs picklable. `workers=1` runs in this process (no pool), which is what tests and debuggers want."""
    if dask_address:
        return _run_dask(fn, jobs, dask_address, progress, label)
    workers = workers or os.cpu_count() or 1
    if workers == 1 or len(jobs) <= 1:
        results = []
        for job in jobs:
            results.append(fn(job))
            if progress:
                progress.advance(label(job))
        return results
    results: list = [None] * len(jobs)
    with ProcessPoolExecutor(max_workers=min(workers, len(jobs))) as pool:
        futures = {pool.submit(fn, job): i for i, job in enumerate(jobs)}
        for fut in as_completed(futures):
            i = futures[fut]
            results[i] = fut.result()
            if progress:
                progress.advance(label(jobs[i]))
    return results


def _run_dask(fn, jobs, address, progress, label):
    try:
        from distributed import Client, as_completed as dask_completed
    except ImportError as e:
        raise RuntimeError("--dask needs the optional dependency: pip install 'teachpad[dask]'") from e
    with Client(address) as client:
        futures = client.map(fn, list(jobs), pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        results: list = [None] * len(jobs)
        for fut in dask_completed(futures):
            i = index[fut.key]
            results[i] = fut.result()
            if progress:
                progress.advance(label(jobs[i]))
    return results
