"""The same bench jobs give the same results in this process, on a local process pool and on a Dask
cluster."""
import pytest

from bench.pool import run_jobs
from bench.progress import ProgressBar
from bench.protocol import TEACHER_ROUNDS, run_job
from bench.results import Job
from web_tablet.levels import bundled_level_paths

DIRECT = str(bundled_level_paths()[0])
JOBS = [Job(teacher="novice", strategy=s, seed=seed, levels=(DIRECT,), ks=(1,), queries_per_level=1, round_cap=2)
        for s, seed in (("knn", 0), ("random", 1), ("adaptive", 2))]


def fingerprint(results):
    return [(r.job, r.shots, r.queries, r.demonstrations) for r in results]


@pytest.fixture(scope="module")
def serial():
    done = fingerprint(run_jobs(run_job, JOBS, workers=1))
    TEACHER_ROUNDS.clear()  # so the pool and the cluster play the teacher's rounds themselves
    return done


def test_process_pool_matches_serial(serial, capsys):
    import io
    stream = io.StringIO()
    bar = ProgressBar(len(JOBS), "jobs", stream=stream)
    assert fingerprint(run_jobs(run_job, JOBS, workers=2, progress=bar, label=Job.label)) == serial
    assert bar.done == len(JOBS) and f"{len(JOBS)}/{len(JOBS)}" in stream.getvalue()


def test_dask_cluster_matches_serial(serial):
    import distributed  # a required test dependency (the [test] extra): missing, this test fails
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        assert fingerprint(run_jobs(run_job, JOBS, dask_address=cluster.scheduler_address)) == serial
