"""Loading tagged parameter files from ``models/`` (shipped in the wheel as ``qpsoft/models/``).

Every number in a model file is a *tagged leaf*::

    length_m: {value: [0.15, 0.14, 0.13, 0.13], source: paper, reason: "Table I, undeformed length"}

``source`` is one of ``paper`` (from the seed papers), ``public`` (data sheets, public models) or
``assumed`` (our choice; the reason says why). Loading checks the tags, and :class:`ModelReader`
hands out plain values with shape and range checks, raising :class:`~qpsoft.errors.ModelFileError`
that names the file and the dotted key.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator

import numpy as np
import yaml

from .errors import ModelFileError

SOURCES = ("paper", "public", "assumed")


def models_dir() -> Path:
    """The folder holding the robot description files (YAML model files, URDF).

    ``$QPSOFT_MODELS`` overrides it. An installed package carries them as its package data
    ``qpsoft/models/``; a source tree imported without installing it (or installed editable) keeps
    them in its top-level ``models/`` folder, the one the wheel is built from and the one the
    identification experiment writes to.
    """
    env = os.environ.get("QPSOFT_MODELS")
    if env:
        return Path(env)
    packaged = Path(__file__).resolve().parent / "models"
    if packaged.is_dir():
        return packaged
    return Path(__file__).resolve().parents[1] / "models"


def model_path(name: str) -> Path:
    """Path of a model file in :func:`models_dir` by file name (e.g. ``"hpn_arm.yaml"``)."""
    path = models_dir() / name
    if not path.is_file():
        raise ModelFileError(path, "<file>", "model file not found")
    return path


@dataclass(frozen=True)
class Tagged:
    """One value of a model file with its provenance."""

    value: Any
    source: str
    reason: str


def _is_leaf(node: Any) -> bool:
    return isinstance(node, dict) and "value" in node


def _parse(node: Any, path: Path, key: str) -> Any:
    if _is_leaf(node):
        extra = set(node) - {"value", "source", "reason"}
        if extra:
            raise ModelFileError(path, key, f"unexpected fields {sorted(extra)} in a tagged value")
        source = node.get("source")
        if source not in SOURCES:
            raise ModelFileError(path, key, f"'source' must be one of {SOURCES}, got {source!r}")
        reason = node.get("reason")
        if not isinstance(reason, str) or not reason.strip():
            raise ModelFileError(path, key, "every value needs a non-empty 'reason'")
        return Tagged(node["value"], source, reason)
    if isinstance(node, dict):
        return {k: _parse(v, path, f"{key}.{k}" if key else str(k)) for k, v in node.items()}
    if key == "":
        raise ModelFileError(path, "<root>", "top level must be a mapping")
    if isinstance(node, (str, bool)) or node is None:
        return node  # plain metadata (names, file references, flags) need no tag
    raise ModelFileError(path, key, "numeric values must be tagged: {value, source, reason}")


class ModelReader:
    """Typed access to a tagged model file.

    Args:
        path: the YAML file.
        data: an already-parsed mapping (for files generated in memory); ``path`` then only names it.
    """

    def __init__(self, path: str | os.PathLike[str], data: dict[str, Any] | None = None) -> None:
        self.path = Path(path)
        if data is None:
            if not self.path.is_file():
                raise ModelFileError(self.path, "<file>", "model file not found")
            try:
                with open(self.path, encoding="utf-8") as fh:
                    data = yaml.safe_load(fh)
            except yaml.YAMLError as exc:
                raise ModelFileError(self.path, "<file>", f"malformed YAML: {exc}") from exc
        if not isinstance(data, dict):
            raise ModelFileError(self.path, "<root>", "top level must be a mapping")
        self.tree = _parse(data, self.path, "")

    def _node(self, key: str) -> Any:
        node: Any = self.tree
        for part in key.split("."):
            if not isinstance(node, dict) or part not in node:
                raise ModelFileError(self.path, key, "missing")
            node = node[part]
        return node

    def has(self, key: str) -> bool:
        try:
            self._node(key)
        except ModelFileError:
            return False
        return True

    def tagged(self, key: str) -> Tagged:
        node = self._node(key)
        if not isinstance(node, Tagged):
            raise ModelFileError(self.path, key, "expected a tagged value {value, source, reason}")
        return node

    def text(self, key: str) -> str:
        node = self._node(key)
        if not isinstance(node, str):
            raise ModelFileError(self.path, key, "expected a string")
        return node

    def scalar(self, key: str, *, lo: float | None = None, hi: float | None = None,
               positive: bool = False) -> float:
        """A finite float, optionally inside ``[lo, hi]`` or strictly positive."""
        arr = self.array(key, shape=(), lo=lo, hi=hi, positive=positive)
        return float(arr)

    def array(self, key: str, shape: tuple[int, ...] | None = None, *, lo: float | None = None,
              hi: float | None = None, positive: bool = False) -> np.ndarray:
        """A finite float array of the given shape (``None``: any shape)."""
        raw = self.tagged(key).value
        try:
            arr = np.asarray(raw, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ModelFileError(self.path, key, f"not numeric: {raw!r}") from exc
        if shape is not None and arr.shape != tuple(shape):
            raise ModelFileError(self.path, key, f"expected shape {tuple(shape)}, got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ModelFileError(self.path, key, "contains NaN or inf")
        if positive and np.any(arr <= 0):
            raise ModelFileError(self.path, key, "must be > 0")
        if lo is not None and np.any(arr < lo):
            raise ModelFileError(self.path, key, f"must be >= {lo}")
        if hi is not None and np.any(arr > hi):
            raise ModelFileError(self.path, key, f"must be <= {hi}")
        return arr

    def leaves(self) -> Iterator[tuple[str, Tagged]]:
        """Every tagged value with its dotted key (for provenance reports)."""

        def walk(node: Any, prefix: str) -> Iterator[tuple[str, Tagged]]:
            if isinstance(node, Tagged):
                yield prefix, node
            elif isinstance(node, dict):
                for k, v in node.items():
                    yield from walk(v, f"{prefix}.{k}" if prefix else str(k))

        yield from walk(self.tree, "")


def tag(value: Any, source: str, reason: str) -> dict[str, Any]:
    """A tagged leaf as written to a model file (used by identification experiments)."""
    if source not in SOURCES:
        raise ValueError(f"source must be one of {SOURCES}")
    if isinstance(value, np.ndarray):
        value = value.tolist()
    return {"value": value, "source": source, "reason": reason}
