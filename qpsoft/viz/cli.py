"""Replay one trial of a result folder in 3D in the browser: re-run it from its seeds, recording the
plant's truth per cycle, and write a standalone page (scene, time slider, error curves).

A Table II folder (``table2.json``): the arm's segments, end-effector and goal frames and the PRA
over time (``--target``, ``--preset``). A cube folder (``cube.json``, ``python
experiments/aerial_cube.py``): the vehicle and the delta (``--arm``, ``--edge-time``). The page goes
to ``--html FILE``, else next to the result, and is opened in the default browser.
"""

from __future__ import annotations

import argparse
import webbrowser
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import InputError
from .page import page_html, write_page
from .replay import REPRODUCTION_TOL_MM


def _arguments(p: argparse.ArgumentParser) -> None:
    from ..experiments.cli_args import finite_float, non_negative_int

    p.add_argument("result", help="a result folder: Table II (table2.json) or cube (cube.json)")
    p.add_argument("--target", type=non_negative_int, default=0, help="Table II: the target index (default 0)")
    p.add_argument("--preset", default=None, help="Table II: the preset (default: the result's first)")
    p.add_argument("--arm", default=None, help="cube: the run's arm label, e.g. position (default: the first run)")
    p.add_argument("--edge-time", type=finite_float, default=None, help="cube: seconds per edge (default: the first)")
    p.add_argument("--html", default=None, help="write the page here (default: <result>/replay_<trial>.html)")
    p.add_argument("--no-open", action="store_true", help="do not open the page in a browser")


def _table2_page(args: argparse.Namespace) -> tuple[str, str, float | None]:
    from .replay import load_table2_config, record_table2_trial
    from .systems import soft_arm_scene

    preset = args.preset or load_table2_config(args.result).presets[0]
    replay = record_table2_trial(args.result, args.target, preset)
    page = page_html(replay.title, soft_arm_scene(replay).commands, replay.t, replay.curves(),
                     _notes(replay.reproduction_mm, "curves.csv"))
    return page, f"replay_{preset}_target{args.target}.html", replay.reproduction_mm


def _cube_page(args: argparse.Namespace) -> tuple[str, str, float | None]:
    from .replay_aerial import record_cube_result
    from .systems import aerial_scene

    replay = record_cube_result(args.result, args.arm, args.edge_time)
    page = page_html(replay.title, aerial_scene(replay).commands, replay.t, replay.curves(),
                     _notes(replay.reproduction_mm, "timeseries.csv"))
    return page, "replay_cube.html", replay.reproduction_mm


def _notes(reproduction_mm: float | None, source: str) -> list[str]:
    if reproduction_mm is None:
        return [f"The result folder has no {source}; the re-run is not compared with it."]
    verdict = "reproduces" if reproduction_mm <= REPRODUCTION_TOL_MM else "does NOT reproduce"
    return [(f"This re-run {verdict} the result's {source}: the end-effector position errors differ by at most "
            f"{reproduction_mm:.2g} mm.")]


def view(args: argparse.Namespace) -> int:
    """Write (and open) the replay page of ``args.result``; returns the exit status.

    Raises:
        InputError: the folder is neither a Table II nor a cube result, or the trial is not in it.
    """
    folder = Path(args.result)
    if (folder / "table2.json").is_file():
        page, name, diff = _table2_page(args)
    elif (folder / "cube.json").is_file():
        page, name, diff = _cube_page(args)
    else:
        raise InputError(f"{folder} holds neither table2.json (Table II) nor cube.json (cube runs)")
    path = write_page(args.html or folder / name, page).resolve()
    print(f"wrote {path}")
    if diff is not None and diff > REPRODUCTION_TOL_MM:
        print(f"warning: the re-run's position error differs from the result folder's by up to {diff:.3g} mm "
              "(the code or the models changed since it was written)")
    if not args.no_open and not webbrowser.open(path.as_uri()):
        print("no browser to open it here; open the file above in one")
    return 0


_MODULE_DOC = __doc__ or ""


@dataclass(frozen=True)
class ViewCommand:
    """The ``view`` command for the ``qpsoft`` parser: ``add_arguments`` then ``set_defaults(func=run)``."""

    name: str = "view"
    doc: str = _MODULE_DOC

    @property
    def help(self) -> str:
        return " ".join(self.doc.split("\n\n")[0].split())

    def add_arguments(self, p: argparse.ArgumentParser) -> None:
        _arguments(p)

    def run(self, args: Any) -> int:
        return view(args)


COMMAND = ViewCommand()
