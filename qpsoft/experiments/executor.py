"""The trial executor: in process, on a local Dask cluster, or on a running one, with an on-disk cache.

:func:`map_trials` is ``[fn(t) for t in tasks]``: every task carries its own seeds, so the result
is bit-identical whatever runs it. ``workers`` 1 runs in this process; more start a local Dask
cluster (one process per worker, one thread each: the trials are CPU-bound Python);
``scheduler`` sends the work to a running Dask cluster at that address. With a
:class:`~.trial_cache.TrialCache` each result is stored as it arrives under the hash of its full
configuration, so an interrupted run continues where it stopped. The workers of a running cluster
must import the same qpsoft source and model files as the caller, whose source the keys hash.

:func:`map_chained` runs two dependent stages (each first result makes follow-up tasks, e.g. a
sweep's cell settling, then that cell's trials) on one executor: one local cluster serves both
stages (one start-up, one import of the package and its compiled functions per worker), and each
first result's follow-ups are submitted as soon as it arrives, so no worker waits at a barrier
between the stages.
"""

from __future__ import annotations

import argparse
import logging
import os
import threading
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager, nullcontext
from typing import Any, Self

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


def worker_preload(setup: str | None = None) -> list[str]:
    """The preload text of a local cluster's worker processes.

    Each worker ignores SIGINT: Ctrl-C in a terminal reaches the whole process group, and the
    caller, which gets it too, shuts the cluster down (its workers with it) after writing what it
    has; a worker that took the signal itself would only print its own traceback. With ``setup``
    (``"module:function"``, no arguments) each worker also runs that function once at start.
    """
    text = "import signal\nsignal.signal(signal.SIGINT, signal.SIG_IGN)\n"
    if setup is not None:  # the text has spaces: a module whose dask_setup runs the function
        module, function = setup.split(":")
        text += f"def dask_setup(worker):\n    from {module} import {function}\n    {function}()\n"
    return [text]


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
                      silence_logs=logging.ERROR, preload=worker_preload()) as cluster, Client(cluster) as client:
        yield client


class EarlyCluster:
    """A local Dask cluster of ``workers`` single-threaded processes, started at construction in a
    background thread so that it comes up while the caller prepares the tasks (target sampling, the
    settle at the initial state); each worker runs ``setup`` (``"module:function"``, no arguments)
    once it has started, e.g. to build what every trial needs before the first one arrives.

    Use it as a context manager and hand it to :func:`map_trials`; it is shut down on exit.
    """

    def __init__(self, workers: int, setup: str | None = None) -> None:
        self._cluster: Any = None
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._start, args=(workers, setup), daemon=True)
        self._thread.start()

    def _start(self, workers: int, setup: str | None) -> None:
        try:
            from distributed import LocalCluster
        except ImportError:
            self._error = InputError("parallel trials need dask.distributed: pip install 'dask[distributed]'")
            return
        preload = worker_preload(setup)
        try:
            self._cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                         dashboard_address=None, silence_logs=logging.ERROR, preload=preload)
        except Exception as exc:  # noqa: BLE001 - any failed start reaches the caller in cluster()
            self._error = exc

    def cluster(self) -> Any:
        """The started cluster (waits for it); the error of a failed start is raised here."""
        self._thread.join()
        if self._error is not None:
            raise self._error
        return self._cluster

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self._thread.join()
        if self._cluster is not None:
            self._cluster.close()


def early_cluster(workers: int | None, n_tasks: int, scheduler: str | None = None, cache: TrialCache | None = None,
                  setup: str | None = None) -> EarlyCluster | nullcontext[None]:
    """An :class:`EarlyCluster` for the ``n_tasks`` trials that :func:`map_trials` will run on a
    local cluster, or an empty context (None) where it would not start one: a ``scheduler``, one
    worker or task, or a ``cache`` (which trials remain is known only once the tasks are).

    Raises:
        InputError: ``workers`` is not None or an integer >= 1.
    """
    n_workers = check_workers(workers)
    if scheduler is not None or cache is not None or n_workers <= 1 or n_tasks <= 1:
        return nullcontext(None)
    return EarlyCluster(min(n_workers, n_tasks), setup)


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
               cache: TrialCache | None = None, cluster: EarlyCluster | None = None) -> list[Any]:
    """``[fn(t) for t in tasks]``, in task order, with a progress bar; the drop-in for
    :func:`~.common.parallel_map` with a Dask ``scheduler`` address and a trial ``cache``.
    ``cluster``: an :class:`EarlyCluster` (see :func:`early_cluster`) to run on instead of starting
    a local cluster here.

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
        if cluster is not None and scheduler is None and len(todo) > 1:
            from distributed import Client

            with Client(cluster.cluster()) as client:
                _run_dask(client, fn, tasks, todo, store)
        elif scheduler is None and (n_workers <= 1 or len(todo) <= 1):
            for i in todo:
                store(i, fn(tasks[i]))
        elif todo:
            with dask_client(scheduler, min(n_workers, len(todo))) as client:
                _run_dask(client, fn, tasks, todo, store)
    finally:
        bar.close()
    return out


def _grow(bar: Any, n: int) -> None:
    """Add ``n`` steps (may be negative) to a progress bar's total (a silent bar has none)."""
    if n and getattr(bar, "total", None) is not None:
        bar.total += n
        bar.refresh()


def map_chained(first: Callable[[Any], Any], tasks: Sequence[Any], then: Callable[[Any], Any],
                expand: Callable[[int, Any], Sequence[Any]], workers: int | None = None, progress: bool = True,
                desc: str = "trials", scheduler: str | None = None, cache: TrialCache | None = None,
                per_task: int = 0) -> tuple[list[Any], list[list[Any]]]:
    """``r = [first(t) for t in tasks]`` and, per ``i``, ``[then(u) for u in expand(i, r[i])]``, on one
    executor (module text); both in task order, so bit-identical whatever ran them.

    ``first`` and ``then`` must be module-level functions; ``expand`` runs in this process.
    ``per_task`` is the expected number of follow-ups per first task (the progress bar's total until
    the follow-ups are known). In process the first stage runs whole before the second.

    Raises:
        InputError: ``workers`` is not None or an integer >= 1; Dask is missing or unreachable.
    """
    n_workers = check_workers(workers)
    firsts: list[Any] = [None] * len(tasks)
    seconds: list[list[Any]] = [[] for _ in tasks]
    bar = progress_bar(len(tasks) * (1 + per_task), progress, desc, "task")
    lookup = cache.get if cache is not None else (lambda key: (False, None))
    todo_first, done = [], []  # (index, cache key) to compute; indices found in the cache
    for i, t in enumerate(tasks):
        key = trial_key(first, t) if cache is not None else ""
        found, firsts[i] = lookup(key)
        if found:
            done.append(i)
        else:
            todo_first.append((i, key))

    def finish(key: str, result: Any) -> None:
        if cache is not None:
            cache.put(key, result)
        bar.update(1)

    def follow_ups(i: int) -> list[tuple[int, int, Any, str]]:
        """Cell ``i``'s follow-ups not yet stored: (i, j, task, key); the stored ones are filled in."""
        more = list(expand(i, firsts[i]))
        seconds[i] = [None] * len(more)
        _grow(bar, len(more) - per_task)
        todo = []
        for j, u in enumerate(more):
            key = trial_key(then, u) if cache is not None else ""
            found, result = lookup(key)
            if found:
                seconds[i][j] = result
                bar.update(1)
            else:
                todo.append((i, j, u, key))
        return todo

    bar.update(len(done))
    try:
        if scheduler is None and n_workers <= 1:
            for i, key in todo_first:
                firsts[i] = first(tasks[i])
                finish(key, firsts[i])
            for i in range(len(tasks)):
                for i_, j, u, key in follow_ups(i):
                    seconds[i_][j] = then(u)
                    finish(key, seconds[i_][j])
        else:
            pending = [u for i in done for u in follow_ups(i)]
            if todo_first or pending:
                size = min(n_workers, max(1, len(todo_first) * (1 + per_task) + len(pending)))
                with dask_client(scheduler, size) as client:
                    _run_chained(client, first, then, tasks, todo_first, pending, firsts, seconds, finish, follow_ups)
    finally:
        bar.close()
    return firsts, seconds


def _run_chained(client: Any, first: Callable[[Any], Any], then: Callable[[Any], Any], tasks: Sequence[Any],
                 todo_first: list[tuple[int, str]], pending: list[tuple[int, int, Any, str]], firsts: list[Any],
                 seconds: list[list[Any]], finish: Callable[[str, Any], None],
                 follow_ups: Callable[[int], list[tuple[int, int, Any, str]]]) -> None:
    """The Dask part of :func:`map_chained`: first tasks at a higher priority (so every first result,
    and with it its follow-ups, arrives early), each first result's follow-ups submitted on arrival."""
    from distributed import as_completed

    where: dict[str, tuple[int, int, str]] = {}  # future key -> (i, j or -1 for a first task, cache key)
    futures = []

    def submit(fn: Callable[[Any], Any], task: Any, i: int, j: int, key: str, priority: int) -> Any:
        fut = client.submit(TypedErrors(fn), task, pure=False, priority=priority)
        where[fut.key] = (i, j, key)
        futures.append(fut)
        return fut

    ac = as_completed([submit(first, tasks[i], i, -1, key, 1) for i, key in todo_first]
                      + [submit(then, u, i, j, key, 0) for i, j, u, key in pending], with_results=True)
    try:
        for fut, result in ac:
            i, j, key = where.pop(fut.key)
            finish(key, result)
            if j >= 0:
                seconds[i][j] = result
                continue
            firsts[i] = result
            for i_, j_, u, key_ in follow_ups(i):
                ac.add(submit(then, u, i_, j_, key_, 0))
    finally:
        client.cancel(futures)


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
