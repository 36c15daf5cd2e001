"""Write (or check) the README's result tables from the outputs of the commands that produce them.

Each result block in README.md is delimited by two comment lines::

    <!-- results FILE: COMMAND -->
    ...the Markdown that COMMAND wrote to FILE (its first heading dropped)...
    <!-- /results -->

``FILE`` is a Markdown output of an experiment (e.g. ``results/table2-qpsoft-s0/table2.md``) and
``COMMAND`` the command line that writes it. The README never holds a number typed by hand:

    python experiments/readme_results.py            # copy every FILE into its block
    python experiments/readme_results.py --check    # exit 1 if a block differs from its FILE
    python experiments/readme_results.py --run      # first run every COMMAND whose FILE is missing
    python experiments/readme_results.py --list     # the commands, one per line

``--check`` after a fresh run of the commands on a commit is the test that the README's tables are
what that commit prints.
"""

from __future__ import annotations

import argparse
import re
import shlex
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BEGIN = re.compile(r"^<!-- results (?P<file>\S+): (?P<command>.+?) -->$")
END = "<!-- /results -->"


class ReadmeBlockError(ValueError):
    """A malformed result block in the README (unclosed, nested or naming a missing file)."""


@dataclass(frozen=True)
class Block:
    """One result block: its delimiter lines' indices in the README, the file and the command."""

    begin: int
    end: int
    file: str
    command: str


def find_blocks(lines: list[str]) -> list[Block]:
    """Every result block of the README's ``lines``, in order."""
    blocks, open_at = [], None
    for i, line in enumerate(lines):
        m = BEGIN.match(line.strip())
        if m:
            if open_at is not None:
                raise ReadmeBlockError(f"line {i + 1}: a results block opens inside the one at line {open_at[0] + 1}")
            open_at = (i, m["file"], m["command"])
        elif line.strip() == END:
            if open_at is None:
                raise ReadmeBlockError(f"line {i + 1}: '{END}' without an opening results line")
            blocks.append(Block(open_at[0], i, open_at[1], open_at[2]))
            open_at = None
    if open_at is not None:
        raise ReadmeBlockError(f"line {open_at[0] + 1}: results block for {open_at[1]} is never closed")
    return blocks


DEMOTE = "##"  # the output's own sections sit two levels lower in the README (under its ### headings)


def block_body(markdown: str) -> list[str]:
    """The lines of an experiment's Markdown output that go into the README: its first heading and
    the blank lines around the content dropped, its other headings demoted by :data:`DEMOTE`."""
    lines = markdown.splitlines()
    if lines and lines[0].startswith("#"):
        lines = lines[1:]
    while lines and not lines[0].strip():
        lines.pop(0)
    while lines and not lines[-1].strip():
        lines.pop()
    return [DEMOTE + line if line.startswith("#") else line for line in lines]


def render(lines: list[str], root: Path) -> list[str]:
    """The README with every block's body replaced by its file's current content."""
    out, last = [], 0
    for b in find_blocks(lines):
        path = root / b.file
        if not path.is_file():
            raise ReadmeBlockError(f"{b.file} (README line {b.begin + 1}) does not exist; run: {b.command}")
        out += lines[last:b.begin + 1] + block_body(path.read_text(encoding="utf-8"))
        last = b.end
    return out + lines[last:]


def run_missing(lines: list[str], root: Path) -> None:
    """Run the command of every block whose file is missing (from the repository root)."""
    for b in find_blocks(lines):
        if not (root / b.file).is_file():
            print(f"running: {b.command}", flush=True)
            subprocess.run(shlex.split(b.command), cwd=root, check=True)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="Write or check the README's result tables from the experiments' outputs.")
    ap.add_argument("--readme", type=Path, default=ROOT / "README.md", help="the README to write or check")
    ap.add_argument("--root", type=Path, default=ROOT, help="folder the blocks' file paths are relative to")
    mode = ap.add_mutually_exclusive_group()
    mode.add_argument("--check", action="store_true", help="exit 1 if any block differs from its file")
    mode.add_argument("--list", action="store_true", help="print the commands that produce the blocks' files")
    ap.add_argument("--run", action="store_true", help="first run the commands whose files are missing")
    args = ap.parse_args(argv)
    try:
        lines = args.readme.read_text(encoding="utf-8").splitlines()
        if args.list:
            print("\n".join(b.command for b in find_blocks(lines)))
            return 0
        if args.run:
            run_missing(lines, args.root)
        new = render(lines, args.root)
    except (ReadmeBlockError, OSError, subprocess.CalledProcessError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if args.check:
        stale = [b.file for b, n in zip(find_blocks(lines), find_blocks(new))
                 if lines[b.begin + 1:b.end] != new[n.begin + 1:n.end]]
        for f in stale:
            print(f"README block differs from {f}", file=sys.stderr)
        return 1 if stale else 0
    args.readme.write_text("\n".join(new) + "\n", encoding="utf-8")
    print(f"wrote {len(find_blocks(new))} result blocks into {args.readme}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
