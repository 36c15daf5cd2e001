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
# the tools beside the experiments take no seed and run no protocol: the README checker and the viewer
TOOLS = {"readme_results", "view_replay", "view_screenshot"}
SCRIPTS = sorted(p for p in (Path(__file__).resolve().parents[1] / "experiments").glob("*.py") if p.stem not in TOOLS)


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


def test_version_is_printed(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.startswith("qpsoft ")


@pytest.mark.parametrize("argv, names", [
    (["--workers", "-2"], "--workers"),
    (["--seed", "-1"], "--seed"),
    (["--targets", "0"], "--targets"),
    (["--regulation-s", "nan"], "--regulation-s"),
    (["--return-s", "inf"], "--return-s"),
])
def test_table2_rejects_bad_arguments_in_one_line(argv, names, capsys, tmp_path):
    with pytest.raises(SystemExit) as exc:
        main(["table2", *argv, "--out", str(tmp_path / "never")])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("qpsoft table2: error: argument " + names)
    assert not (tmp_path / "never").exists()


@pytest.mark.parametrize("argv, needle", [
    (["--return-s", "-1"], "return_s >= 0 s"),
    (["--regulation-s", "2"], "regulation_s >= 5 s"),
    (["--allocation", "qp:nosuch"], "nosuch"),
])
def test_table2_rejects_bad_settings_before_any_work(argv, needle, capsys, tmp_path):
    assert main(["table2", *argv, "--no-progress", "--out", str(tmp_path / "never")]) == 2
    captured = capsys.readouterr()
    err = captured.err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("qpsoft: error: ") and needle in err[0]
    assert captured.out == "" and not (tmp_path / "never").exists()


@pytest.mark.parametrize("script, argv", [
    ("aerial_chirp", ["--duration", "inf"]),
    ("fig10_blocked_torque", ["--betas", "0,nan"]),
    ("fig8", ["--workers", "-2"]),
])
def test_scripts_reject_non_finite_and_negative_numbers(script, argv, monkeypatch, capsys, tmp_path):
    path = next(p for p in SCRIPTS if p.stem == script)
    assert _run_script(path, [*argv, "--out", str(tmp_path / "never")], monkeypatch) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"{script}: error: argument {argv[0]}")


# ----------------------------------------------------------------------------- worker processes
class _Unpicklable:
    def __reduce__(self):
        raise TypeError("cannot pickle this")


def _failing_task(k: int) -> int:
    from qpsoft.errors import InputError, NoSolutionFound

    if k == 1:
        raise InputError(f"task {k} is bad")
    if k == 2:
        raise NoSolutionFound(_Unpicklable(), None, "gave up", "test")
    return k


@pytest.mark.parametrize("k, kind", [(1, "InputError"), (2, "NoSolutionFound")])
def test_typed_errors_cross_the_process_boundary_typed(k, kind):
    from qpsoft import errors
    from qpsoft.experiments.common import parallel_map

    with pytest.raises(getattr(errors, kind)) as exc:
        parallel_map(_failing_task, [0, k, 3], workers=2, progress=False)
    if kind == "NoSolutionFound":
        assert exc.value.status == "gave up" and exc.value.solver == "test" and exc.value.problem is None
    else:
        assert str(exc.value) == "task 1 is bad"
    assert parallel_map(_failing_task, [0, 3, 4], workers=2, progress=False) == [0, 3, 4]


def test_parallel_map_rejects_a_bad_worker_count():
    from qpsoft.errors import InputError
    from qpsoft.experiments.common import parallel_map

    for bad in (0, -2, 1.5, True):
        with pytest.raises(InputError, match="workers"):
            parallel_map(_failing_task, [0], workers=bad, progress=False)


# ----------------------------------------------------------------------------- success path
def test_a_small_table2_writes_what_it_reports(capsys, tmp_path):
    out = tmp_path / "t2"
    assert main(["table2", "--targets", "1", "--presets", "incremental", "--regulation-s", "5", "--return-s", "1",
                 "--workers", "1", "--no-progress", "--seed", "0", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "# Table II" in printed and "wrote" in printed
    assert sorted(p.name for p in out.iterdir()) == ["curves.csv", "fig7b.png", "table2.json", "table2.md",
                                                   "trials.csv"]
    doc = json.loads((out / "table2.json").read_text())
    assert set(doc) >= {"config", "initial_state", "ours", "paper"}
    assert doc["config"]["n_targets"] == 1 and doc["config"]["seed"] == 0
    assert doc["config"]["regulation_s"] == 5.0 and doc["config"]["return_s"] == 1.0
    assert list(doc["ours"]) == ["incremental"] and doc["ours"]["incremental"]["n"] == 1
    trials = (out / "trials.csv").read_text().strip().splitlines()
    assert len(trials) == 2 and trials[1].startswith("incremental,0,")
    curves = (out / "curves.csv").read_text().strip().splitlines()
    assert curves[0] == "preset,target,t_s,e_pos_mm,e_rot_deg"
    assert len(curves) - 1 == 1 + 5 * 10  # t = 0, then one row per 100 ms cycle of the regulation
    assert (out / "fig7b.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "incremental" in (out / "table2.md").read_text()


# ----------------------------------------------------------------------------- --algorithm
SYSTEM_S = ("table2", "fig8", "fig9_roll", "fig10_blocked_torque", "fig11_tasks")


@pytest.mark.parametrize("script", [p for p in SCRIPTS if p.stem in SYSTEM_S], ids=lambda p: p.stem)
def test_every_system_s_script_takes_the_algorithm_and_rejects_a_bad_one(script: Path, monkeypatch, capsys,
                                                                          tmp_path):
    assert _run_script(script, ["--help"], monkeypatch) == 0
    assert "--algorithm {qpsoft,paper}" in capsys.readouterr().out
    assert _run_script(script, ["--algorithm", "fastest", "--out", str(tmp_path / "never")], monkeypatch) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "argument --algorithm" in err[0] and not (tmp_path / "never").exists()


def test_system_a_scripts_have_no_algorithm_option(monkeypatch, capsys):
    path = next(p for p in SCRIPTS if p.stem == "aerial_chirp")
    assert _run_script(path, ["--help"], monkeypatch) == 0
    assert "--algorithm" not in capsys.readouterr().out


def test_the_paper_algorithm_refuses_solver_options_before_any_work(capsys, tmp_path):
    assert main(["table2", "--algorithm", "paper", "--ik", "pinv", "--no-progress",
                 "--out", str(tmp_path / "never")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "fixes every solver" in err[0] and not (tmp_path / "never").exists()


def test_a_small_paper_table2_records_its_algorithm(capsys, tmp_path):
    out = tmp_path / "t2p"
    assert main(["table2", "--algorithm", "paper", "--targets", "1", "--presets", "incremental",
                 "--regulation-s", "5", "--return-s", "1", "--workers", "1", "--no-progress", "--seed", "0", "--paper-jacobian", "analytic",
                 "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "algorithm paper" in printed and "Algorithm: `paper`" in printed
    doc = json.loads((out / "table2.json").read_text())
    assert doc["config"]["algorithm"] == "paper" and doc["model_unreachable"] in (0, 1)
    assert doc["ours"]["incremental"]["n"] == 1


def test_ctrl_c_is_one_line_and_status_130(capsys):
    from qpsoft.experiments.cli_args import INTERRUPTED_STATUS, report_errors

    def stopped() -> int:
        raise KeyboardInterrupt

    assert report_errors("qpsoft", stopped) == INTERRUPTED_STATUS == 130
    err = capsys.readouterr().err
    assert err.startswith("qpsoft: interrupted") and "Traceback" not in err and err.count("\n") == 1
