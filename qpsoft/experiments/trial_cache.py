"""On-disk store of trial results, each under a hash of its full configuration.

A trial's key is the SHA-256 of a canonical form of everything that determines its result: the
trial function's name, its task (configs, overrides, target pose, seeds, the settled start state),
the package's source (its version included) and the contents of every model file. Any change to one of them gives a new
key, so a stored result is never reused for a different trial. Each result is written to a
temporary file and renamed into place (atomic on POSIX), so an interrupted run leaves whole results
or none; a file that cannot be read back, or that holds another key, counts as missing.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import pickle
import tempfile
from collections.abc import Callable
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError


def canonical(x: Any) -> Any:
    """A JSON-serialisable form of ``x`` that is equal for equal values and differs otherwise.

    Floats are written in hexadecimal (exact), arrays as dtype, shape and the SHA-256 of their bytes,
    dataclasses as their type name and fields, mappings with sorted keys.

    Raises:
        InputError: ``x`` holds a value of a type with no canonical form.
    """
    if x is None or isinstance(x, (bool, str)):
        return x
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        return {"f": float(x).hex()}
    if isinstance(x, np.ndarray):
        a = np.ascontiguousarray(x)
        return {"a": [str(a.dtype), list(a.shape), hashlib.sha256(a.tobytes()).hexdigest()]}
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        return {"d": type(x).__qualname__,
                "v": {f.name: canonical(getattr(x, f.name)) for f in dataclasses.fields(x)}}
    if isinstance(x, dict):
        return {"m": [[canonical(k), canonical(v)] for k, v in sorted(x.items(), key=lambda kv: repr(kv[0]))]}
    if isinstance(x, (list, tuple)):
        return [canonical(v) for v in x]
    raise InputError(f"no canonical form for a value of type {type(x).__name__} in a trial configuration")


@lru_cache(maxsize=1)
def environment_fingerprint() -> str:
    """SHA-256 of the package's source (its version included) and of every model file.

    Any change to the code or a model file gives new keys: a stored result is only reused by the
    code and models that computed it.
    """
    from ..params import models_dir

    package = Path(__file__).resolve().parents[1]
    h = hashlib.sha256()
    for root, pattern in ((package, "*.py"), (models_dir(), "*")):
        for path in sorted(p for p in root.rglob(pattern) if p.is_file()):
            h.update(path.relative_to(root).as_posix().encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()


def trial_key(fn: Callable[[Any], Any], task: Any) -> str:
    """The key of ``fn(task)``: SHA-256 of the function's name, the task and the environment."""
    doc = {"fn": f"{fn.__module__}.{fn.__qualname__}", "task": canonical(task), "env": environment_fingerprint()}
    return hashlib.sha256(json.dumps(doc, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


class TrialCache:
    """Trial results in a folder, one file per key (``<root>/<key[:2]>/<key>.pkl``).

    Raises:
        InputError: ``root`` exists and is not a folder, or cannot be created.
    """

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)
        if self.root.exists() and not self.root.is_dir():
            raise InputError(f"trial cache '{self.root}' is an existing file")
        try:
            self.root.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise InputError(f"trial cache '{self.root}' cannot be created: {exc.strerror or exc}") from None

    def _path(self, key: str) -> Path:
        return self.root / key[:2] / f"{key}.pkl"

    def get(self, key: str) -> tuple[bool, Any]:
        """(True, result) when a whole result is stored under ``key``, else (False, None)."""
        try:
            with open(self._path(key), "rb") as fh:
                record = pickle.load(fh)
        except (OSError, pickle.UnpicklingError, EOFError, AttributeError, ImportError):
            return False, None  # absent, or written by an incompatible version: compute it again
        if not isinstance(record, dict) or record.get("key") != key:
            return False, None
        return True, record["result"]

    def put(self, key: str, result: Any) -> None:
        """Store ``result`` under ``key`` atomically (temporary file, then rename)."""
        path = self._path(key)
        path.parent.mkdir(exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-", suffix=".pkl")
        try:
            with os.fdopen(fd, "wb") as fh:
                pickle.dump({"key": key, "result": result}, fh, protocol=pickle.HIGHEST_PROTOCOL)
                fh.flush()
                os.fsync(fh.fileno())
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise

    def __len__(self) -> int:
        return sum(1 for _ in self.root.glob("*/[0-9a-f]*.pkl"))
