"""Reproduce every experiment of both papers into one results folder, with one report.

    qpsoft reproduce all --out results/reproduce [--quick]
    qpsoft reproduce table2 fig9_roll --out results/reproduce

Each experiment runs through its own command (:data:`COMMANDS`, the same code path as its script),
writing into ``OUT/<name>/``; then ``OUT/report.md`` and ``OUT/report.html`` collect every
experiment's table (our numbers beside the paper's), its figures (embedded in the HTML), the wall
time it took, the git commit of the source tree and the versions of the packages it ran on.
The identification experiment runs with ``--dry-run``: reproducing never rewrites a model file.
"""

from __future__ import annotations

import base64
import html
import importlib.metadata as md
import platform
import re
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

from ..errors import InputError
from . import (aerial_chirp, aerial_cube, aerial_design, aerial_disturbance, aerial_model_validation,
               fig5_identification, fig8, fig9_roll, fig10_blocked_torque, fig11_tasks, table2)
from .cli_args import ArgumentParser, ExperimentCommand, add_command_arguments, execute

#: Every experiment, in the order a report reads best: System S, then System A.
COMMANDS: dict[str, ExperimentCommand] = {c.name: c for c in (
    table2.COMMAND, fig5_identification.COMMAND, fig8.COMMAND, fig9_roll.COMMAND, fig10_blocked_torque.COMMAND,
    fig11_tasks.COMMAND, aerial_disturbance.COMMAND, aerial_cube.COMMAND, aerial_chirp.COMMAND,
    aerial_model_validation.COMMAND, aerial_design.COMMAND)}
EXTRA_ARGS: dict[str, tuple[str, ...]] = {"fig5_identification": ("--dry-run",)}
PACKAGES = ("qpsoft", "numpy", "scipy", "casadi", "osqp", "qpsolvers", "daqp", "proxsuite", "pin", "matplotlib")


@dataclass
class Ran:
    """One experiment of a reproduction: its folder, summary file, wall time [s] and figures."""

    name: str
    out: Path
    summary: Path
    wall_s: float
    figures: list[Path] = field(default_factory=list)


def select(names: Sequence[str]) -> list[str]:
    """``["all"]`` → every experiment; else the names, checked (InputError naming the unknown ones)."""
    if list(names) == ["all"]:
        return list(COMMANDS)
    unknown = [n for n in names if n not in COMMANDS]
    if unknown or not names:
        raise InputError(f"unknown experiment(s) {unknown}; choose 'all' or from {list(COMMANDS)}")
    return list(dict.fromkeys(names))


def provenance() -> dict[str, Any]:
    """The git commit (and whether the tree had changes) of the source, Python and package versions."""
    root = Path(__file__).resolve().parents[2]
    commit, dirty = "unknown (not a git checkout)", None
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True,
                                check=True, timeout=10).stdout.strip()
        dirty = bool(subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=root,
                                    capture_output=True, text=True, check=True, timeout=10).stdout.strip())
    except (OSError, subprocess.SubprocessError):
        pass
    versions = {}
    for pkg in PACKAGES:
        try:
            versions[pkg] = md.version(pkg)
        except md.PackageNotFoundError:
            versions[pkg] = "not installed"
    return {"commit": commit, "uncommitted_changes": dirty, "python": platform.python_version(),
            "machine": platform.machine(), "versions": versions}


def run_one(name: str, out: Path, quick: bool, seed: int | None, workers: int | None, progress: bool) -> Ran:
    """Run one experiment's command into ``out/<name>``."""
    cmd = COMMANDS[name]
    p = ArgumentParser(prog=name)
    add_command_arguments(p, cmd)
    argv = ["--out", str(out / name), *EXTRA_ARGS.get(name, ())]
    argv += ["--quick"] if quick else []
    argv += ["--seed", str(seed)] if seed is not None else []
    argv += ["--workers", str(workers)] if workers is not None and cmd.parallel else []
    argv += [] if progress else ["--no-progress"]
    tic = time.perf_counter()
    execute(cmd, p.parse_args(argv))
    folder = out / name
    return Ran(name, folder, folder / cmd.summary, time.perf_counter() - tic, sorted(folder.glob("*.png")))


def reproduce(names: Sequence[str], out: str | Path, quick: bool = False, seed: int | None = None,
              workers: int | None = None, progress: bool = True) -> tuple[Path, Path]:
    """Run the experiments ``names`` (or ``["all"]``) into ``out`` and write the report.

    Returns:
        The Markdown and HTML report paths.
    """
    chosen = select(names)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    tic = time.perf_counter()
    ran = [run_one(n, out, quick, seed, workers, progress) for n in chosen]
    info = {**provenance(), "quick": quick, "seed": seed, "wall_s": time.perf_counter() - tic}
    md_text = report_markdown(ran, info, out)
    (out / "report.md").write_text(md_text, encoding="utf-8")
    (out / "report.html").write_text(report_html(ran, info, out), encoding="utf-8")
    return out / "report.md", out / "report.html"


def _header(info: dict[str, Any]) -> list[str]:
    changed = {True: " (with uncommitted changes)", False: "", None: ""}[info["uncommitted_changes"]]
    v = ", ".join(f"{k} {x}" for k, x in info["versions"].items())
    return [f"Commit `{info['commit']}`{changed}; Python {info['python']} ({info['machine']}); {v}.",
            f"{'Quick smoke runs' if info['quick'] else 'Full protocols'}; "
            f"seed {info['seed'] if info['seed'] is not None else 'each protocol’s own'}; "
            f"total wall time {info['wall_s']:.0f} s."]


def _body(r: Ran) -> str:
    text = r.summary.read_text(encoding="utf-8") if r.summary.is_file() else "(no summary written)"
    return re.sub(r"^#+ .*\n", "", text, count=1).strip()


def report_markdown(ran: Sequence[Ran], info: dict[str, Any], out: Path) -> str:
    """One Markdown report: provenance, then per experiment its table and figure links."""
    lines = ["# qpsoft reproduction report", "", *_header(info), ""]
    for r in ran:
        lines += [f"## {r.name}", "", f"`qpsoft reproduce {r.name}` — {r.wall_s:.0f} s, files in "
                  f"`{r.out.relative_to(out)}/`.", "", _body(r), ""]
        lines += [f"![{f.stem}]({f.relative_to(out)})" for f in r.figures] + [""]
    return "\n".join(lines)


def markdown_to_html(text: str) -> str:
    """The subset of Markdown our summaries use: headings, pipe tables, lists, paragraphs, `code`."""
    out: list[str] = []
    table: list[list[str]] = []

    def inline(s: str) -> str:
        s = html.escape(s)
        s = re.sub(r"`([^`]+)`", r"<code>\1</code>", s)
        return re.sub(r"\*\*([^*]+)\*\*", r"<b>\1</b>", s)

    def flush() -> None:
        if table:
            rows = [r for r in table if not all(set(c.strip()) <= set("-: ") for c in r)]
            out.append("<table>" + "".join(
                "<tr>" + "".join(f"<{'th' if i == 0 else 'td'}>{inline(c.strip())}</{'th' if i == 0 else 'td'}>"
                                 for c in row) + "</tr>" for i, row in enumerate(rows)) + "</table>")
            table.clear()

    for line in text.splitlines():
        if line.startswith("|"):
            table.append(line.strip().strip("|").split("|"))
            continue
        flush()
        m = re.match(r"^(#+) (.*)", line)
        if m:
            n = min(len(m[1]) + 1, 6)
            out.append(f"<h{n}>{inline(m[2])}</h{n}>")
        elif line.startswith(("- ", "* ")):
            out.append(f"<li>{inline(line[2:])}</li>")
        elif line.strip():
            out.append(f"<p>{inline(line)}</p>")
    flush()
    return "\n".join(out)


def report_html(ran: Sequence[Ran], info: dict[str, Any], out: Path) -> str:
    """A standalone HTML report: the same content, figures embedded as base64 PNG."""
    parts = ["<!doctype html><html><head><meta charset='utf-8'><title>qpsoft reproduction report</title>",
             "<style>body{font-family:sans-serif;max-width:1100px;margin:auto}table{border-collapse:collapse}"
             "td,th{border:1px solid #bbb;padding:2px 6px;font-size:90%}img{max-width:100%}</style></head><body>",
             "<h1>qpsoft reproduction report</h1>", *(f"<p>{html.escape(h)}</p>" for h in _header(info))]
    for r in ran:
        parts += [f"<h2>{html.escape(r.name)}</h2>", f"<p>{r.wall_s:.0f} s; files in "
                  f"<code>{html.escape(str(r.out.relative_to(out)))}/</code></p>", markdown_to_html(_body(r))]
        for f in r.figures:
            data = base64.b64encode(f.read_bytes()).decode()
            parts.append(f"<figure><img alt='{html.escape(f.stem)}' src='data:image/png;base64,{data}'>"
                         f"<figcaption>{html.escape(f.name)}</figcaption></figure>")
    return "\n".join(parts + ["</body></html>"])


def add_parser(sub: Any) -> None:
    """The ``qpsoft reproduce`` subcommand on an argparse subparsers object."""
    from .cli_args import non_negative_int, positive_int

    s = sub.add_parser("reproduce", help="run every experiment (or the named ones) into one folder with one report",
                       description="Run every experiment of both papers (or the named ones) into one results "
                       "folder and write report.md and report.html: our numbers beside the paper's, figures, "
                       "the git commit and package versions.")
    s.add_argument("names", nargs="+", metavar="NAME", help=f"'all' or any of: {', '.join(COMMANDS)}")
    s.add_argument("--out", default="results/reproduce", help="results folder (default results/reproduce)")
    s.add_argument("--quick", action="store_true", help="each experiment's short smoke version")
    s.add_argument("--seed", type=non_negative_int, default=None, help="one seed for all (default: each protocol's)")
    s.add_argument("--workers", type=positive_int, default=None, help="parallel processes (default: all cores)")
    s.add_argument("--no-progress", action="store_true", help="no progress bars")
    s.set_defaults(func=_cmd_reproduce)


def _cmd_reproduce(args: Any) -> int:
    select(args.names)  # a typo fails before any work
    md_path, html_path = reproduce(args.names, args.out, args.quick, args.seed, args.workers, not args.no_progress)
    print(f"report: {md_path} and {html_path}")
    return 0
