"""The qpsoft command line."""

from __future__ import annotations

import json
import runpy
import subprocess
import sys
from pathlib import Path

import pytest

from qpsoft.cli import main


def test_help_lists_the_commands(capsys):
    assert main([]) == 0
    out = capsys.readouterr().out
    for cmd in ("info", "demo", "table2"):
        assert cmd in out


def test_info_reports_solvers_and_models(capsys):
    assert main(["info", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert "daqp" in info["qp_solvers"] and "ipopt" in info["nlp_solvers"]
    assert "hpn_arm.yaml" in info["models"]


def test_demo_prints_fk_and_timing(capsys):
    assert main(["demo"]) == 0
    out = capsys.readouterr().out
    assert "FK at the vertical configuration" in out and "µs/call" in out


def test_bad_solver_name_is_a_clear_error(capsys, tmp_path):
    code = main(["table2", "--targets", "1", "--ik", "qp:nosuch", "--out", str(tmp_path), "--no-progress"])
    assert code == 2
    assert "nosuch" in capsys.readouterr().err


def test_module_entry_point():
    r = subprocess.run([sys.executable, "-m", "qpsoft", "--help"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and "table2" in r.stdout


# ----------------------------------------------------------------------------- experiment scripts
SCRIPTS = sorted((Path(__file__).resolve().parents[1] / "experiments").glob("*.py"))


def _run_script(path: Path, argv: list[str], monkeypatch) -> int:
    monkeypatch.setattr(sys, "argv", [str(path), *argv])
    with pytest.raises(SystemExit) as exc:
        runpy.run_path(str(path), run_name="__main__")
    return exc.value.code


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: p.stem)
def test_every_script_rejects_a_bad_seed_in_one_line(script: Path, monkeypatch, capsys):
    assert _run_script(script, ["--seed", "-1", "--no-progress"], monkeypatch) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "error" in err[0] and "--seed" in err[0]


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: p.stem)
def test_every_script_checks_its_output_folder_before_any_work(script: Path, monkeypatch, capsys, tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    assert _run_script(script, ["--quick", "--out", str(blocker), "--no-progress"], monkeypatch) == 2
    captured = capsys.readouterr()
    assert captured.err.strip() == f"{script.stem}: error: output folder '{blocker}' is an existing file"
    assert captured.out == ""  # nothing ran


def test_bad_settings_are_one_line_errors_before_any_work(capsys, tmp_path):
    from qpsoft.experiments import aerial_chirp, fig10_blocked_torque, fig11_tasks
    from qpsoft.experiments.cli_args import run_command

    assert run_command(fig11_tasks.COMMAND, ["--tasks", "juggling", "--out", str(tmp_path)]) == 2
    assert "juggling" in capsys.readouterr().err
    assert run_command(fig10_blocked_torque.COMMAND, ["--parts", "c", "--out", str(tmp_path)]) == 2
    assert "--parts" in capsys.readouterr().err
    assert run_command(aerial_chirp.COMMAND, ["--duration", "-1", "--out", str(tmp_path)]) == 2
    assert capsys.readouterr().err.strip() == "aerial_chirp: error: duration_s must be > 0 s, got -1.0"


def test_table2_usage_error_is_one_line_with_status_2(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["table2", "--targets", "zero"])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["qpsoft table2: error: argument --targets: 'zero' is not an integer"]


def test_a_quick_run_writes_every_output_and_prints_the_summary(capsys, tmp_path):
    from qpsoft.experiments import aerial_design
    from qpsoft.experiments.cli_args import run_command

    assert run_command(aerial_design.COMMAND, ["--quick", "--no-progress", "--seed", "1", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "# Delta design optimization" in out and "wrote" in out
    assert sorted(p.name for p in tmp_path.iterdir()) == ["design.json", "design.md", "design.png"]
    assert json.loads((tmp_path / "design.json").read_text())["seed"] == 1
