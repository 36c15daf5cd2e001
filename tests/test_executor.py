"""The trial executor and its cache: the same results in process and on Dask workers, typed errors
from a worker, results served from the cache, and keys that tell configurations apart."""

from __future__ import annotations

import logging
import os
import pickle
import signal
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from qpsoft.errors import InputError
from qpsoft.experiments.executor import map_trials
from qpsoft.experiments.trial_cache import TrialCache, canonical, trial_key

CALLS: list[int] = []


def noisy_sum(task: tuple[int, int]) -> float:
    """A seeded random sum; a negative length is a typed error."""
    seed, n = task
    if n < 0:
        raise InputError(f"n must be >= 0, got {n}")
    CALLS.append(seed)
    return float(np.random.default_rng(seed).standard_normal(n).sum())


@dataclass(frozen=True)
class Settings:
    gain: float
    pose: np.ndarray


@pytest.fixture(scope="module")
def scheduler():
    """A running two-worker Dask cluster (the workers import this module), shut down at the end."""
    distributed = pytest.importorskip("distributed")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("PYTHONPATH", os.pathsep.join([str(Path(__file__).parent), os.environ.get("PYTHONPATH", "")]))
        with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                      silence_logs=logging.ERROR) as cluster:
            yield cluster.scheduler_address


TASKS = [(seed, 200) for seed in range(6)]


def test_dask_results_equal_in_process_results_in_task_order(scheduler: str) -> None:
    direct = [noisy_sum(t) for t in TASKS]
    assert map_trials(noisy_sum, TASKS, workers=1, progress=False) == direct
    assert map_trials(noisy_sum, TASKS, scheduler=scheduler, progress=False) == direct


def test_worker_error_is_typed_and_earlier_results_are_kept(scheduler: str, tmp_path: Path) -> None:
    cache = TrialCache(tmp_path)
    with pytest.raises(InputError, match="n must be >= 0, got -1"):
        map_trials(noisy_sum, [*TASKS, (7, -1)], scheduler=scheduler, progress=False, cache=cache)
    assert len(cache) <= len(TASKS)
    CALLS.clear()
    out = map_trials(noisy_sum, TASKS, workers=1, progress=False, cache=cache)
    assert out == [noisy_sum(t) for t in TASKS]


def test_cache_serves_every_stored_result(tmp_path: Path) -> None:
    cache = TrialCache(tmp_path / "c")
    CALLS.clear()
    first = map_trials(noisy_sum, TASKS, workers=1, progress=False, cache=cache)
    assert len(CALLS) == len(TASKS) and len(cache) == len(TASKS)
    CALLS.clear()
    assert map_trials(noisy_sum, TASKS, workers=1, progress=False, cache=cache) == first
    assert CALLS == []


def test_workers_must_be_a_positive_integer() -> None:
    for bad in (0, -1, 1.5, True):
        with pytest.raises(InputError, match="workers must be an integer"):
            map_trials(noisy_sum, TASKS, workers=bad, progress=False)


def test_trial_key_tells_configurations_apart() -> None:
    pose = np.array([0.0, 0.45, 0.3])
    base = trial_key(noisy_sum, Settings(1.0, pose))
    assert trial_key(noisy_sum, Settings(1.0, pose.copy())) == base
    assert trial_key(noisy_sum, Settings(float(np.nextafter(1.0, 2.0)), pose)) != base
    assert trial_key(noisy_sum, Settings(1.0, pose.astype(np.float32))) != base
    assert trial_key(noisy_sum, Settings(1.0, pose[::-1].copy())) != base
    assert trial_key(map_trials, Settings(1.0, pose)) != base
    assert canonical((1, 2)) != canonical((1.0, 2.0))
    with pytest.raises(InputError, match="no canonical form"):
        canonical({1, 2})


def test_cache_ignores_truncated_foreign_and_temporary_files(tmp_path: Path) -> None:
    cache = TrialCache(tmp_path)
    a, b = trial_key(noisy_sum, (1, 2)), trial_key(noisy_sum, (1, 3))
    cache.put(a, 1.5)
    assert cache.get(a) == (True, 1.5)
    path = tmp_path / a[:2] / f"{a}.pkl"
    path.write_bytes(path.read_bytes()[:10])  # a torn write
    assert cache.get(a) == (False, None)
    path.write_bytes(pickle.dumps({"key": b, "result": 2.0}))  # another trial's result under this name
    assert cache.get(a) == (False, None)
    (tmp_path / a[:2] / ".tmp-x.pkl").write_bytes(b"partial")
    assert len(cache) == 1
    with pytest.raises(InputError, match="is an existing file"):
        TrialCache(path)


def test_early_cluster_only_where_a_local_cluster_would_start(tmp_path: Path) -> None:
    from contextlib import nullcontext

    from qpsoft.experiments.executor import early_cluster

    for workers, n, scheduler, cache in ((1, 6, None, None), (2, 1, None, None), (2, 6, "tcp://x:1", None),
                                         (2, 6, None, TrialCache(tmp_path))):
        assert isinstance(early_cluster(workers, n, scheduler, cache), nullcontext)
    with pytest.raises(InputError, match="workers must be an integer"):
        early_cluster(0, 6)


def test_trials_on_an_early_cluster_equal_in_process_results(monkeypatch: pytest.MonkeyPatch) -> None:
    pytest.importorskip("distributed")
    from qpsoft.experiments.executor import EarlyCluster

    here = str(Path(__file__).parent)
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([here, os.environ.get("PYTHONPATH", "")]))
    direct = [noisy_sum(t) for t in TASKS]
    with EarlyCluster(2, setup="gc:collect") as cluster:  # each worker runs gc.collect() on start
        assert map_trials(noisy_sum, TASKS, workers=2, progress=False, cluster=cluster) == direct
        from distributed import Client

        with Client(cluster.cluster()) as client:  # Ctrl-C is the caller's to handle, not the workers'
            handlers = client.run(signal.getsignal, signal.SIGINT)
        assert list(handlers.values()) == [signal.SIG_IGN, signal.SIG_IGN]
