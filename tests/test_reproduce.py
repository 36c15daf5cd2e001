"""`qpsoft reproduce`: every experiment through its own command into one folder and one report."""

import base64

import pytest

from qpsoft.errors import InputError
from qpsoft.experiments import reproduce as rp
from qpsoft.experiments.cli_args import ExperimentCommand
from qpsoft.experiments.output import Plot, Report

PNG = base64.b64decode("iVBORw0KGgoAAAANSUhEUgAAAAEAAAABCAYAAAAfFcSJAAAADUlEQVR42mP8z8BQDwAEhQGAhKmMIQAAAABJRU5ErkJggg==")


def _fake(name: str, value: float) -> ExperimentCommand:
    def report(cfg):
        return Report(markdown={"s.md": f"# {name}\n\n| metric | ours / paper |\n|---|---|\n| e | {cfg} / 1.0 |\n"},
                      documents={"r.json": {"value": cfg}},
                      figures={"f.png": Plot(lambda plt: plt.figure())})
    return ExperimentCommand(name, f"{name} doc.", lambda a: value * (2 if a.quick else 1), lambda c, a: c, report,
                             "s.md", parallel=False)


@pytest.fixture
def fake_commands(monkeypatch):
    monkeypatch.setattr(rp, "COMMANDS", {"one": _fake("one", 1.5), "two": _fake("two", 2.5)})
    monkeypatch.setattr(rp, "EXTRA_ARGS", {})


def test_all_runs_every_experiment_into_one_folder_and_one_report(tmp_path, fake_commands):
    md, html = rp.reproduce(["all"], tmp_path, quick=True, progress=False)
    text = md.read_text()
    assert (tmp_path / "one" / "r.json").is_file() and (tmp_path / "two" / "f.png").is_file()
    assert "## one" in text and "## two" in text and "| e | 3.0 / 1.0 |" in text and "| e | 5.0 / 1.0 |" in text
    assert "Quick smoke runs" in text and "Commit `" in text and "numpy" in text
    page = html.read_text()
    assert page.count("data:image/png;base64,") == 2 and "<table>" in page and "<td>3.0 / 1.0</td>" in page


def test_named_experiments_only(tmp_path, fake_commands):
    rp.reproduce(["two"], tmp_path, progress=False)
    assert not (tmp_path / "one").exists()
    assert "| e | 2.5 / 1.0 |" in (tmp_path / "report.md").read_text()


def test_unknown_names_fail_before_any_work(tmp_path, fake_commands):
    with pytest.raises(InputError, match="unknown experiment"):
        rp.reproduce(["one", "typo"], tmp_path)
    assert not (tmp_path / "one").exists()


def test_every_experiment_is_registered_with_its_own_command():
    assert set(rp.COMMANDS) >= {"table2", "fig8", "fig9_roll", "fig10_blocked_torque", "fig11_tasks",
                                "aerial_cube", "aerial_disturbance", "aerial_chirp", "aerial_model_validation"}
    assert "--dry-run" in rp.EXTRA_ARGS["fig5_identification"]  # reproducing never rewrites a model file


def test_provenance_names_the_commit_and_versions():
    info = rp.provenance()
    assert info["commit"] and set(rp.PACKAGES) <= set(info["versions"])


def test_markdown_to_html_tables_headings_lists():
    out = rp.markdown_to_html("# T\n\n| a | b |\n|---|---|\n| 1 | `x` |\n\n- item **bold**\n")
    assert "<h2>T</h2>" in out and "<th>a</th>" in out and "<td><code>x</code></td>" in out
    assert "<li>item <b>bold</b></li>" in out
