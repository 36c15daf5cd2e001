"""The README's result blocks are copied from, and checked against, the experiments' Markdown outputs."""

import importlib.util
import sys
from pathlib import Path

import pytest

_SPEC = importlib.util.spec_from_file_location("readme_results", Path(__file__).parents[1] / "experiments" / "readme_results.py")
rr = importlib.util.module_from_spec(_SPEC)
sys.modules["readme_results"] = rr  # dataclasses look their module up there
_SPEC.loader.exec_module(rr)

README = """# demo
text before
<!-- results out/a.md: qpsoft table2 --out out -->
| stale | table |
<!-- /results -->
text after
"""


def _setup(tmp_path: Path, body: str = "# Table II\n\n| a | b |\n|---|---|\n| 1 | 2 |\n") -> Path:
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "a.md").write_text(body)
    readme = tmp_path / "README.md"
    readme.write_text(README)
    return readme


def test_write_replaces_the_block_with_the_file_and_keeps_the_rest(tmp_path):
    readme = _setup(tmp_path)
    assert rr.main(["--readme", str(readme), "--root", str(tmp_path)]) == 0
    text = readme.read_text().splitlines()
    assert text[0:3] == ["# demo", "text before", "<!-- results out/a.md: qpsoft table2 --out out -->"]
    assert text[3:6] == ["| a | b |", "|---|---|", "| 1 | 2 |"]
    assert text[6:] == ["<!-- /results -->", "text after"]


def test_check_fails_on_a_stale_block_and_passes_once_written(tmp_path, capsys):
    readme = _setup(tmp_path)
    assert rr.main(["--check", "--readme", str(readme), "--root", str(tmp_path)]) == 1
    assert "out/a.md" in capsys.readouterr().err
    rr.main(["--readme", str(readme), "--root", str(tmp_path)])
    assert rr.main(["--check", "--readme", str(readme), "--root", str(tmp_path)]) == 0
    (tmp_path / "out" / "a.md").write_text("| a | b |\n|---|---|\n| 1 | 3 |\n")  # a new run prints another number
    assert rr.main(["--check", "--readme", str(readme), "--root", str(tmp_path)]) == 1


def test_missing_file_names_the_command_that_makes_it(tmp_path, capsys):
    readme = tmp_path / "README.md"
    readme.write_text(README)
    assert rr.main(["--check", "--readme", str(readme), "--root", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "out/a.md" in err and "qpsoft table2 --out out" in err


@pytest.mark.parametrize("text, where", [
    ("<!-- results a.md: x -->\nbody\n", "never closed"),
    ("body\n<!-- /results -->\n", "without an opening"),
    ("<!-- results a.md: x -->\n<!-- results b.md: y -->\n<!-- /results -->\n", "opens inside"),
])
def test_malformed_blocks_are_typed_errors(text, where):
    with pytest.raises(rr.ReadmeBlockError, match=where):
        rr.find_blocks(text.splitlines())


def test_the_repository_readme_blocks_name_a_command_each():
    lines = (Path(__file__).parents[1] / "README.md").read_text().splitlines()
    for b in rr.find_blocks(lines):
        assert b.command.split()[0] in ("qpsoft", "python"), b


def test_the_outputs_own_sections_are_demoted_under_the_readme_headings():
    body = rr.block_body("# Fig. 10\n\n## (a) posture sweep\n\n| a |\n|---|\n| 1 |\n")
    assert body == ["#### (a) posture sweep", "", "| a |", "|---|", "| 1 |"]
