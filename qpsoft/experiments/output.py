"""The one output writer of every experiment.

An experiment describes what it writes as a :class:`Report` — CSV tables, JSON documents (our numbers
beside the paper's), Markdown text and PNG figures, each by file name — and :func:`write_report`
writes it into the output folder. JSON is strict (NaN and inf become null, arrays lists) and may
record the SHA-256 of the model files the run used (:func:`provenance`).
"""

from __future__ import annotations

import csv
import hashlib
import json
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError

#: The System S model files a run reads (recorded by the Fig. 8–11 documents).
SOFT_ARM_MODELS = ("hpn_arm.yaml", "hpn_plant.yaml", "hpn_control.yaml")


@dataclass(frozen=True)
class Table:
    """A CSV table: a header and rows of already formatted cells."""

    header: Sequence[str]
    rows: Iterable[Sequence[Any]]


@dataclass(frozen=True)
class Plot:
    """A figure: ``draw(pyplot)`` returns it; saved at ``dpi``."""

    draw: Callable[[Any], Any]
    dpi: int = 120


@dataclass
class Report:
    """Everything one experiment writes, by file name (``provenance``: model files whose SHA-256
    every JSON document records)."""

    tables: dict[str, Table] = field(default_factory=dict)
    documents: dict[str, Mapping[str, Any]] = field(default_factory=dict)
    markdown: dict[str, str] = field(default_factory=dict)
    figures: dict[str, Plot] = field(default_factory=dict)
    provenance: tuple[str, ...] = ()


def jsonable(x: Any) -> Any:
    """``x`` with arrays as lists, tuples as lists, NaN/inf floats as None and numpy ints as ints."""
    if isinstance(x, dict):
        return {k: jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, (np.floating, float)):
        return None if not np.isfinite(x) else float(x)
    if isinstance(x, (np.integer,)):
        return int(x)
    return x


def provenance(names: Sequence[str]) -> dict[str, str]:
    """SHA-256 (first 16 hex digits) of each named model file."""
    from ..params import model_path

    return {name: hashlib.sha256(model_path(name).read_bytes()).hexdigest()[:16] for name in names}


def pyplot() -> Any:
    """matplotlib.pyplot on the non-interactive backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def markdown_table(header: Sequence[str], rows: Iterable[Sequence[Any]]) -> list[str]:
    """Lines of a Markdown table (cells already formatted)."""
    return ["| " + " | ".join(header) + " |", "|" + "---|" * len(header),
            *("| " + " | ".join(str(c) for c in row) + " |" for row in rows)]


def check_out_dir(out_dir: str | Path) -> Path:
    """The output folder, checked (and created) before any work: it must be a folder in which a file
    can be created; files of an earlier run in it are overwritten.

    Raises:
        InputError: the path is a file, or the folder cannot be created or written.
    """
    import tempfile

    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise InputError(f"output folder '{out}' is an existing file")
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=out):
            pass
    except OSError as exc:
        raise InputError(f"output folder '{out}' cannot be written: {exc.strerror or exc}") from None
    return out


def write_report(report: Report, out_dir: str | Path) -> dict[str, Path]:
    """Write every table, document, text and figure of ``report`` into ``out_dir`` (created).

    Returns:
        The written files by file name.
    """
    out = check_out_dir(out_dir)
    paths: dict[str, Path] = {}
    for name, table in report.tables.items():
        with open(out / name, "w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow(table.header)
            w.writerows(table.rows)
        paths[name] = out / name
    extra = {"model_files_sha256": provenance(report.provenance)} if report.provenance else {}
    for name, doc in report.documents.items():
        (out / name).write_text(json.dumps(jsonable({**doc, **extra}), indent=2), encoding="utf-8")
        paths[name] = out / name
    for name, text in report.markdown.items():
        (out / name).write_text(text, encoding="utf-8")
        paths[name] = out / name
    if report.figures:
        plt = pyplot()
        for name, plot in report.figures.items():
            fig = plot.draw(plt)
            fig.tight_layout()
            fig.savefig(out / name, dpi=plot.dpi)
            plt.close(fig)
            paths[name] = out / name
    return paths
