"""One way to map a function over tasks: in-process, a local process pool, or a Dask cluster.

    for result in map_tasks(fn, tasks, workers=2):             # local pool (spawn: safe with JAX)
    for result in map_tasks(fn, tasks, scheduler="tcp://host:8786"):   # an existing Dask cluster

Results arrive as tasks finish (not in task order), with a progress bar over tasks. ``fn`` must
be a module-level function so that it pickles.

A Dask cluster on several machines: start ``dask scheduler`` on one machine and ``dask worker
tcp://SCHEDULER:8786 --nworkers 1 --nthreads 1`` on each (the project installed on all of them),
then pass ``--scheduler tcp://SCHEDULER:8786``. On SLURM, dask-jobqueue's ``SLURMCluster`` (with
``cluster.scale(jobs=N)``) gives a scheduler address to pass the same way.
"""

from __future__ import annotations

import multiprocessing
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Callable, Iterable, Iterator

from tqdm import tqdm


def map_tasks(fn: Callable, tasks: Iterable, workers: int = 1, scheduler: str | None = None,
              progress: bool = True, desc: str = "tasks") -> Iterator:
    tasks = list(tasks)
    bar = tqdm(total=len(tasks), desc=desc, disable=not progress, dynamic_ncols=True)
    try:
        if scheduler:
            from distributed import Client, as_completed as dask_completed
            with Client(scheduler) as client:
                futures = client.map(fn, tasks, pure=False)
                for fut in dask_completed(futures):
                    bar.update(1)
                    yield fut.result()
        elif workers <= 1:
            for t in tasks:
                r = fn(t)
                bar.update(1)
                yield r
        else:
            ctx = multiprocessing.get_context("spawn")
            with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
                futures = [pool.submit(fn, t) for t in tasks]
                for fut in as_completed(futures):
                    bar.update(1)
                    yield fut.result()
    finally:
        bar.close()
