"""The trial executor: in process, on a local Dask cluster, or on a running one, with an on-disk cache.

:func:`map_trials` is ``[fn(t) for t in tasks]``: every task carries its own seeds, so the result
is bit-identical whatever runs it. ``workers`` 1 runs in this process; more start a local Dask
cluster (one process per worker, one thread each: the trials are CPU-bound Python);
``scheduler`` sends the work to a running Dask cluster at that address. With a
:class:`~.trial_cache.TrialCache` each result is stored as it arrives under the hash of its full
configuration, so an interrupted run continues where it stopped. The workers of a running cluster
must import the same qpsoft source and model files as the caller, whose source the keys hash.
"""

from __future__ import annotations

import argparse
import logging
import os
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from typing import Any

import numpy as np

from ..errors import InputError
from .common import TypedErrors
from .progress import progress_bar
from .trial_cache import TrialCache, trial_key


def check_workers(workers: int | None) -> int:
    """The number of worker processes: ``workers``, or every core when None.

    Raises:
        InputError: ``workers`` is not None or an integer >= 1.
    """
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, (int, np.integer))
                                or workers < 1):
        raise InputError(f"workers must be an integer >= 1 (or None: all cores), got {workers!r}")
    return int(workers or os.cpu_count() or 1)


@contextmanager
def dask_client(scheduler: str | None, workers: int) -> Iterator[Any]:
    """A Dask client: of the cluster at ``scheduler``, or of a local cluster of ``workers``
    single-threaded processes, shut down on exit.

    Raises:
        InputError: dask.distributed is not installed, or no scheduler answers at ``scheduler``.
    """
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise InputError("parallel trials need dask.distributed: pip install 'dask[distributed]'") from None
    if scheduler is not None:
        try:
            client = Client(scheduler, timeout="20s")
        except (OSError, TimeoutError) as exc:
            raise InputError(f"no Dask scheduler at '{scheduler}': {exc}") from None
        try:
            yield client
        finally:
            client.close()
        return
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                      silence_logs=logging.ERROR) as cluster, Client(cluster) as client:
        yield client


def _run_dask(client: Any, fn: Callable[[Any], Any], tasks: Sequence[Any], todo: list[int],
              store: Callable[[int, Any], None]) -> None:
    from distributed import as_completed

    index = {}
    futures = []
    for i in todo:
        fut = client.submit(TypedErrors(fn), tasks[i], pure=False)
        index[fut.key] = i
        futures.append(fut)
    try:
        for fut, result in as_completed(futures, with_results=True):
            store(index[fut.key], result)
    finally:
        client.cancel(futures)


def map_trials(fn: Callable[[Any], Any], tasks: Sequence[Any], workers: int | None = None,
               progress: bool = True, desc: str = "trials", scheduler: str | None = None,
               cache: TrialCache | None = None) -> list[Any]:
    """``[fn(t) for t in tasks]``, in task order, with a progress bar; the drop-in for
    :func:`~.common.parallel_map` with a Dask ``scheduler`` address and a trial ``cache``.

    ``fn`` must be a module-level function (it is sent to the workers by reference). A
    :class:`QpsoftError` raised by a task reaches the caller with its own type; the results that
    arrived before it are already in the cache.

    Raises:
        InputError: ``workers`` is not None or an integer >= 1; Dask is missing or unreachable.
    """
    n_workers = check_workers(workers)
    out: list[Any] = [None] * len(tasks)
    keys = [trial_key(fn, t) for t in tasks] if cache is not None else []
    todo = []
    for i in range(len(tasks)):
        found, result = cache.get(keys[i]) if cache is not None else (False, None)
        if found:
            out[i] = result
        else:
            todo.append(i)
    bar = progress_bar(len(tasks), progress, desc, "trial", initial=len(tasks) - len(todo))

    def store(i: int, result: Any) -> None:
        if cache is not None:
            cache.put(keys[i], result)
        out[i] = result
        bar.update(1)

    try:
        if scheduler is None and (n_workers <= 1 or len(todo) <= 1):
            for i in todo:
                store(i, fn(tasks[i]))
        elif todo:
            with dask_client(scheduler, min(n_workers, len(todo))) as client:
                _run_dask(client, fn, tasks, todo, store)
    finally:
        bar.close()
    return out


def add_executor_arguments(p: argparse.ArgumentParser, cache_in_out: bool = False) -> None:
    """``--scheduler`` (a running Dask cluster) and ``--cache`` (the trial cache folder; without it
    ``<out>/cache`` when ``cache_in_out``, else no cache)."""
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="address of a running Dask scheduler, e.g. tcp://host:8786 (default: a local "
                        "cluster of --workers processes)")
    p.add_argument("--cache", default=None, metavar="DIR",
                   help="trial cache folder: each trial's result is stored under the hash of its full "
                        "configuration, so an interrupted run continues where it stopped (default: "
                        + ("<out>/cache)" if cache_in_out else "none)"))
    p.set_defaults(cache_in_out=cache_in_out)


def executor_options(args: argparse.Namespace) -> dict[str, Any]:
    """:func:`map_trials`'s ``scheduler`` and ``cache`` from :func:`add_executor_arguments`' options."""
    cache_dir = args.cache if args.cache is not None else os.path.join(args.out, "cache") if args.cache_in_out else None
    return {"scheduler": args.scheduler, "cache": TrialCache(cache_dir) if cache_dir is not None else None}
