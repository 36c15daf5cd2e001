"""The command line every experiment shares (the ``experiments/`` scripts and ``qpsoft table2``).

Each experiment module describes its command as an :class:`ExperimentCommand`: its own options,
how they make its config, how it runs and writes. :func:`run_command` adds ``--seed``, ``--out``,
``--quick`` (and ``--workers``, ``--no-progress``), builds the config and checks the output folder
before any work (a System S command also ``--algorithm paper|qpsoft``), and reports a bad argument or a failed run as one line ``<prog>: error: …`` with
exit status 2, like the ``qpsoft`` command.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from ..control.presets import ALGORITHMS
from ..errors import QpsoftError
from .output import Report, check_out_dir, write_report


class ArgumentParser(argparse.ArgumentParser):
    """argparse whose usage errors are one line on stderr with exit status 2, and whose ``float``
    options take finite numbers only (a NaN or inf duration would pass every ``> 0`` check)."""

    def add_argument(self, *args: Any, **kwargs: Any) -> argparse.Action:  # type: ignore[override]
        if kwargs.get("type") is float:
            kwargs["type"] = finite_float
        return super().add_argument(*args, **kwargs)

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message}\n")


def non_negative_int(text: str) -> int:
    """An argparse type: an integer >= 0."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not an integer") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"{v} is negative")
    return v


def positive_int(text: str) -> int:
    """An argparse type: an integer >= 1."""
    v = non_negative_int(text)
    if v < 1:
        raise argparse.ArgumentTypeError("must be at least 1")
    return v


def finite_float(text: str) -> float:
    """An argparse type: a finite number."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a number") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"'{text}' is not a finite number")
    return v


def float_list(text: str) -> tuple[float, ...]:
    """An argparse type: comma-separated finite numbers."""
    try:
        return tuple(finite_float(x) for x in text.split(","))
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a comma-separated list of finite numbers") from None


def word_list(text: str) -> tuple[str, ...]:
    """An argparse type: comma-separated names."""
    return tuple(x.strip() for x in text.split(",") if x.strip())


def given(args: argparse.Namespace, **names: str) -> dict[str, Any]:
    """Config settings from the options the user gave: ``{field: args.<option>}`` for every
    ``field=option`` whose value is not None (the config's default stands for the others)."""
    return {fld: getattr(args, opt) for fld, opt in names.items() if getattr(args, opt) is not None}


def build_config(cls: Any, args: argparse.Namespace, **settings: Any) -> Any:
    """``cls.quick(**settings)`` with ``--quick``, else ``cls(**settings)``; ``--seed`` and
    ``--algorithm`` when given."""
    settings = {**given(args, seed="seed"), **({"algorithm": args.algorithm} if "algorithm" in args else {}),
                **({"paper_jacobian": args.paper_jacobian} if "paper_jacobian" in args else {}),
                **settings}
    return cls.quick(**settings) if args.quick else cls(**settings)


@dataclass(frozen=True)
class ExperimentCommand:
    """One experiment's command line.

    Attributes:
        name: the command (``qpsoft <name>`` / the script's name); ``--out`` defaults to ``results/<name>``.
        doc: the experiment module's docstring; its first paragraph is the command's help.
        configure: the config from the parsed options and ``quick`` (raises on bad settings).
        run: ``(config, args) -> result``.
        report: ``result -> Report`` (what :func:`write_report` writes).
        summary: the written Markdown file printed at the end.
        add_arguments: adds the experiment's own options.
        parallel: the experiment runs trials in a process pool (``--workers``).
        algorithm: a System S experiment: ``--algorithm paper|qpsoft`` picks the controller.
    """

    name: str
    doc: str
    configure: Callable[[argparse.Namespace], Any]
    run: Callable[[Any, argparse.Namespace], Any]
    report: Callable[[Any], Report]
    summary: str
    add_arguments: Callable[[argparse.ArgumentParser], None] = lambda p: None
    parallel: bool = True
    algorithm: bool = False

    @property
    def help(self) -> str:
        return " ".join(self.doc.split("\n\n")[0].split())

    @property
    def default_out(self) -> str:
        return f"results/{self.name}"


def run_options(args: argparse.Namespace) -> dict[str, Any]:
    """The run function's keyword arguments from the shared options: ``progress`` (and ``workers``)."""
    return {"progress": not args.no_progress, **({"workers": args.workers} if "workers" in args else {})}


def add_command_arguments(p: argparse.ArgumentParser, cmd: ExperimentCommand) -> None:
    """The shared options, then the experiment's own."""
    p.add_argument("--seed", type=non_negative_int, default=None, help="base seed of every random number "
                   "(default: the protocol's)")
    p.add_argument("--out", default=cmd.default_out, help=f"output folder (default {cmd.default_out}); "
                   "files of an earlier run there are overwritten")
    p.add_argument("--quick", action="store_true", help="a short smoke run of the whole pipeline")
    if cmd.parallel:
        p.add_argument("--workers", type=positive_int, default=None,
                       help="parallel processes (default: all cores; 1 = in process)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    if cmd.algorithm:
        p.add_argument("--algorithm", choices=ALGORITHMS, default="qpsoft",
                       help="controller: 'qpsoft' (ours, default) or 'paper' (Sec. IV as published)")
        p.add_argument("--paper-jacobian", choices=("fd", "analytic"), default="fd",
                       help="J_c of the paper algorithm: 'fd' (finite differences, as published; default) or "
                            "'analytic' (the same iterates, about 30x faster)")
    cmd.add_arguments(p)


def execute(cmd: ExperimentCommand, args: argparse.Namespace) -> int:
    """Build the config and check the output folder, then run, write and print the summary.

    Raises:
        QpsoftError: a bad setting or output folder (before any work), or a failed run.
    """
    cfg = cmd.configure(args)
    out = check_out_dir(args.out)
    tic = time.perf_counter()
    result = cmd.run(cfg, args)
    paths = write_report(cmd.report(result), out)
    print(paths[cmd.summary].read_text(encoding="utf-8"))
    print(f"{cmd.name} in {time.perf_counter() - tic:.0f} s; wrote {', '.join(str(p) for p in paths.values())}")
    return 0


#: Exit status of a command stopped by Ctrl-C (128 + SIGINT, the shell's convention).
INTERRUPTED_STATUS = 130


def report_errors(prog: str, fn: Callable[[], int]) -> int:
    """``fn()``, with a :class:`QpsoftError` printed as one line ``<prog>: error: …`` and status 2,
    and Ctrl-C as one line ``<prog>: interrupted …`` and status 130 (what was written is kept: a
    sweep's ``sweep.json`` says it is incomplete, and its trial cache lets the same command resume)."""
    try:
        return int(fn() or 0)
    except QpsoftError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{prog}: interrupted; results written so far are kept (a sweep resumes when the same "
              "command is run again)", file=sys.stderr)
        return INTERRUPTED_STATUS


def run_command(cmd: ExperimentCommand, argv: Sequence[str] | None = None) -> int:
    """The whole command line of one experiment script: parse, check, run; the exit status."""
    p = ArgumentParser(prog=cmd.name, description=cmd.help)
    add_command_arguments(p, cmd)
    args = p.parse_args(argv)
    return report_errors(cmd.name, lambda: execute(cmd, args))
