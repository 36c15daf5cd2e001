"""The qpsoft command line."""

from __future__ import annotations

import json
import subprocess
import sys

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
