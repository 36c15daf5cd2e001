"""Loading tagged parameter files from ``models/`` (shipped in the wheel as ``qpsoft/models/``).

Every number in a model file is a *tagged leaf*::

    length_m: {value: [0.15, 0.14, 0.13, 0.13], source: paper, reason: "Table I, undeformed length"}

``source`` is one of ``paper`` (from the seed papers), ``public`` (data sheets, public models) or
``assumed`` (our choice; the reason says why). Loading checks the tags, and :class:`ModelReader`
hands out plain values with shape and range checks, raising :class:`~qpsoft.errors.ModelFileError`
that names the file and the dotted key. A repeated key, a boolean where a number belongs and a value
outside the physical :class:`Bound` of its key (a unit slip: Pa under a ``_bar`` key) are errors too.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterator

import numpy as np
import yaml

from .errors import InputError, ModelFileError

SOURCES = ("paper", "public", "assumed")
_SAFE_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # libyaml when built with it: the same tree, faster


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


@dataclass(frozen=True)
class Bound:
    """The physical range of one parameter, in the unit it is checked in.

    Wide enough for any real robot of this kind, narrow enough that a unit slip (a factor of 10³ or
    10⁵) falls outside it. ``lo_open``: strictly above ``lo`` (stiffnesses, slopes, rates, masses).
    """

    lo: float = -math.inf
    hi: float = math.inf
    lo_open: bool = False
    integer: bool = False

    @classmethod
    def positive(cls, hi: float = math.inf) -> Bound:
        """(0, hi]: a mass, stiffness, slope, rate or time constant."""
        return cls(0.0, hi, lo_open=True)

    def problem(self, value: Any) -> str | None:
        """Why ``value`` (a finite number or array) lies outside the bound; ``None`` if it does not."""
        arr = np.asarray(value, dtype=float)
        low = arr <= self.lo if self.lo_open else arr < self.lo
        if np.any(low) or np.any(arr > self.hi):
            left, right = ("(", "]") if self.lo_open else ("[", "]")
            return f"{arr.tolist()} outside the physical range {left}{self.lo:g}, {self.hi:g}{right}"
        if self.integer and not np.all(arr == np.round(arr)):
            return f"{arr.tolist()} must be a whole number"
        return None


def _has_bool(raw: Any) -> bool:
    if isinstance(raw, (bool, np.bool_)):
        return True
    return isinstance(raw, (list, tuple)) and any(_has_bool(x) for x in raw)


def _has_text(raw: Any) -> bool:
    # numpy turns "3" into 3.0; a quoted number in a model file is a typo, not a number
    if isinstance(raw, str):
        return True
    return isinstance(raw, (list, tuple)) and any(_has_text(x) for x in raw)


def checked_field(name: str, value: Any, bound: Bound) -> Any:
    """``value`` of the parameter field ``name`` if it is numeric, finite and inside ``bound``.

    The check every override path shares with the model-file loaders (typed :class:`InputError`
    naming the field). Returns ``value`` unchanged, so a valid override is bit-identical.
    """
    if _has_bool(value) or _has_text(value):
        raise InputError(f"parameter '{name}' must be a number, got {value!r}")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f"parameter '{name}' must be a number, got {value!r}") from exc
    if not np.all(np.isfinite(arr)):
        raise InputError(f"parameter '{name}' must be finite, got {value!r}")
    problem = bound.problem(arr)
    if problem:
        raise InputError(f"parameter '{name}' = {problem}")
    return value


def check_fields(obj: Any, bounds: dict[str, Bound]) -> None:
    """:func:`checked_field` on every field of the dataclass ``obj`` named in ``bounds``."""
    for name, bound in bounds.items():
        checked_field(name, getattr(obj, name), bound)


def _first_duplicate(node: yaml.Node, prefix: str, seen_nodes: set[int] | None = None) -> tuple[str, int] | None:
    """The dotted key and line of the first repeated mapping key under ``node`` (PyYAML keeps the last).

    Raises:
        yaml.YAMLError: a node is reached twice (an alias ``*a`` of an anchor ``&a``): model files are
            plain trees, and a recursive alias would never end.
    """
    seen_nodes = set() if seen_nodes is None else seen_nodes
    if id(node) in seen_nodes:
        raise yaml.YAMLError(f"'{prefix or '<root>'}' reuses an anchored node (&/*): not allowed in model files")
    seen_nodes.add(id(node))
    children: list[tuple[str, yaml.Node]] = []
    if isinstance(node, yaml.MappingNode):
        seen: set[str] = set()
        for key_node, value_node in node.value:
            name = str(key_node.value)
            dotted = f"{prefix}.{name}" if prefix else name
            if name in seen:
                return dotted, key_node.start_mark.line + 1
            seen.add(name)
            children.append((dotted, value_node))
    elif isinstance(node, yaml.SequenceNode):
        children = [(f"{prefix}[{i}]", v) for i, v in enumerate(node.value)]
    for dotted, child in children:
        found = _first_duplicate(child, dotted, seen_nodes)
        if found:
            return found
    return None


def load_yaml_strict(path: Path) -> Any:
    """Parse a YAML file like ``yaml.safe_load``, but a repeated mapping key is a ModelFileError."""
    try:
        with open(path, encoding="utf-8") as fh:
            loader = _SAFE_LOADER(fh)
            try:
                node = loader.get_single_node()
                if node is None:
                    return None
                found = _first_duplicate(node, "")
                if found:
                    raise ModelFileError(path, found[0], f"key given twice (again on line {found[1]})")
                return loader.construct_document(node)
            finally:
                loader.dispose()
    except yaml.YAMLError as exc:
        raise ModelFileError(path, "<file>", f"malformed YAML: {exc}") from exc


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
            data = load_yaml_strict(self.path)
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
        if _has_bool(raw):
            raise ModelFileError(self.path, key, f"a boolean where a number belongs: {raw!r}")
        if _has_text(raw):
            raise ModelFileError(self.path, key, f"not numeric: {raw!r}")
        try:
            arr = np.asarray(raw, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ModelFileError(self.path, key, f"not numeric: {raw!r}") from exc
        if shape is not None and arr.shape != tuple(shape):
            raise ModelFileError(self.path, key, f"expected shape {tuple(shape)}, got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ModelFileError(self.path, key, "contains NaN or inf")
        if positive and np.any(arr <= 0):
            raise ModelFileError(self.path, key, f"must be > 0, got {arr.tolist()}")
        if lo is not None and np.any(arr < lo):
            raise ModelFileError(self.path, key, f"must be >= {lo:g}, got {arr.tolist()}")
        if hi is not None and np.any(arr > hi):
            raise ModelFileError(self.path, key, f"must be <= {hi:g}, got {arr.tolist()}")
        return arr

    def integer(self, key: str, *, lo: float | None = None, hi: float | None = None) -> int:
        """A whole number (a count), optionally inside ``[lo, hi]``; 4.5 is an error, not 4."""
        value = self.scalar(key, lo=lo, hi=hi)
        if not value.is_integer():
            raise ModelFileError(self.path, key, f"must be a whole number, got {value}")
        return int(value)

    def si(self, key: str, bound: Bound, to_si: Callable[[Any], Any] = float,
           shape: tuple[int, ...] = ()) -> Any:
        """The value at ``key`` converted by ``to_si`` and checked against the SI ``bound``.

        For parameters that can also be overridden in code: the loader and the override check the
        same :class:`Bound`. A scalar reaches ``to_si`` as a float, an array as an ndarray.
        """
        arr = self.array(key, shape)
        value = to_si(float(arr) if arr.shape == () else arr)
        problem = bound.problem(value)
        if problem:
            raise ModelFileError(self.path, key, f"{problem} in SI units (a unit slip?); file value {arr.tolist()}")
        return value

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
