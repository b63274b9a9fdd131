"""Station-day jobs run serially or on Dask (``distributed``): an in-process local cluster sized to the
machine by default, or an existing cluster given by its scheduler's address. The jobs share nothing;
the caller gathers the results (in the jobs' order) and writes them."""

from __future__ import annotations

import logging
import os
from collections.abc import Callable, Sequence

from rig.monitor.job import StationDayJob, run_job
from rig.monitor.model import StationDay


def default_workers() -> int:
    """One worker per core, at most four: the jobs are numeric, one thread each."""
    return max(1, min(4, os.cpu_count() or 1))


def run_serial(jobs: Sequence[StationDayJob], progress: Callable[[StationDay], None] | None = None) -> list[StationDay]:
    out = []
    for job in jobs:
        out.append(run_job(job))
        if progress is not None:
            progress(out[-1])
    return out


def run_dask(jobs: Sequence[StationDayJob], *, scheduler: str | None = None, workers: int | None = None,
             processes: bool = True, progress: Callable[[StationDay], None] | None = None) -> list[StationDay]:
    """The jobs on Dask: on the cluster at ``scheduler`` (``tcp://HOST:8786``), else on a local cluster
    of ``workers`` single-threaded workers (in processes, or threads of this process)."""
    from distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler is None:
        cluster = LocalCluster(n_workers=workers or default_workers(), threads_per_worker=1, processes=processes,
                               dashboard_address=None, silence_logs=logging.CRITICAL)
        client = Client(cluster)
    else:
        client = Client(scheduler, timeout="10s")
    try:
        futures = client.map(run_job, list(jobs), pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        results: list[StationDay | None] = [None] * len(futures)
        for future in as_completed(futures):
            day = future.result()
            results[index[future.key]] = day
            if progress is not None:
                progress(day)
        return [r for r in results if r is not None]
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
