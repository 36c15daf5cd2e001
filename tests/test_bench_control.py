"""The control benchmark's report: the issue's ratios, units and profile, from given timings."""

from __future__ import annotations

import cProfile
import json
from pathlib import Path

import pytest
from bench_scripts import load_script

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"


@pytest.fixture(scope="module")
def bench():
    return load_script("bench_control")


def _result(bench, median_ms: float, p99_ms: float, iterations: list[list[int]]) -> dict:
    stage = {"median_ms": median_ms / 5, "p99_ms": p99_ms / 5}
    return {"median_cycle_ms": median_ms, "p99_cycle_ms": p99_ms, "p90_cycle_ms": p99_ms,
            "median_cycle_cpu_ms": median_ms, "stages": {s: dict(stage) for s in bench.STAGES},
            "cycles": len(iterations), "cycles_flagged": 0, "iterations": iterations,
            "final_error_mm_deg": [0.1, 0.01]}


def test_report_has_the_ratios_units_and_profile(bench, capsys) -> None:
    results = {
        bench.DEFAULT: _result(bench, 0.5, 2.0, [[3, 4], [2, 3]]),
        bench.PAPER_ANALYTIC: _result(bench, 4.0, 5.0, [[60, 60], [60, 59]]),
        bench.PAPER: _result(bench, 200.0, 260.0, [[60, 60], [60, 60]]),
    }
    profiler = cProfile.Profile()
    profiler.enable()
    sorted(range(20000), key=lambda i: -i)
    profiler.disable()
    top = bench.top_costs(profiler, cycles=2)
    report = bench.build_report(results, 10.0, top, {"cycles": 2})
    assert report["ratios"]["default_vs_paper_faithful"] == pytest.approx(400.0)
    assert report["ratios"]["default_p99_over_median"] == pytest.approx(4.0)
    assert report["ratios"]["paper_analytic_vs_fd"] == pytest.approx(50.0)
    assert report["targets_met"] == {"default_vs_paper_faithful": True, "default_p99_over_median": False,
                                     "paper_analytic_vs_fd": True}
    assert report["paper_analytic_vs_fd_same_iterations"] == pytest.approx(0.5)
    assert report["unit"]["fk_jc_us"] == 10.0
    assert report["configurations"][bench.DEFAULT]["median_cycle_units"] == pytest.approx(50.0)
    assert set(report["configurations"][bench.PAPER]["stages"]) == set(bench.STAGES)
    assert "iterations" not in report["configurations"][bench.PAPER]
    assert 1 <= len(report["profile_default"]) <= bench.PROFILE_TOP
    assert all(row["own_ms_per_cycle"] >= 0.0 and 0.0 <= row["share"] <= 1.0 for row in report["profile_default"])
    json.dumps(report)  # the report is plain JSON
    bench.print_table(report)
    out = capsys.readouterr().out
    assert "default_vs_paper_faithful" in out and "NOT met" in out


def test_spread_of_no_samples_is_nan(bench) -> None:
    s = bench.spread([])
    assert s["median_ms"] != s["median_ms"] and s["p99_ms"] != s["p99_ms"]
    assert bench.spread([0.001, 0.002, 0.003])["median_ms"] == pytest.approx(2.0)


def test_repeated_runs_merge_to_the_lowest_median_per_configuration(bench) -> None:
    def report(default_ms: float, paper_ms: float) -> dict:
        results = {bench.DEFAULT: _result(bench, default_ms, 2.0 * default_ms, [[3, 4]]),
                   bench.PAPER_ANALYTIC: _result(bench, 4.0, 5.0, [[60, 60]]),
                   bench.PAPER: _result(bench, paper_ms, 260.0, [[60, 60]])}
        return {**bench.build_report(results, 10.0, [], {"cycles": 1}), "tree": "old"}

    merged = bench.merge_runs([report(0.5, 300.0), report(0.4, 320.0), report(0.6, 200.0)])
    assert merged["configurations"][bench.DEFAULT]["median_cycle_ms"] == 0.4
    assert merged["configurations"][bench.PAPER]["median_cycle_ms"] == 200.0
    assert merged["ratios"]["default_vs_paper_faithful"] == pytest.approx(500.0)
    assert merged["ratios"]["default_p99_over_median"] == pytest.approx(2.0)
    assert merged["targets_met"]["default_vs_paper_faithful"] and merged["runs"] == 3
    assert merged["tree"] == "old"


def test_qp_floor_records_every_daqp_problem_and_sets_the_ceiling(capsys) -> None:
    import daqp
    import numpy as np

    floor_mod = load_script("_qp_floor")
    H, f = np.eye(3), np.array([1.0, -2.0, 0.5])
    A = np.ones((1, 3))

    class Stepper:
        def step(self, k: int) -> None:
            sense = np.zeros(4, dtype=np.int32)
            x, _, flag, _ = daqp.solve(H, f * (k + 1), A, np.array([1.0, 1.0, 1.0, 0.5]),
                                       np.array([-1.0, -1.0, -1.0, -1e30]), sense)
            assert flag == 1 and np.all(x <= 1.0 + 1e-12)

    def run() -> None:  # two "cycles", three solves inside the scope, one outside it
        for k in range(3):
            Stepper().step(k)
        daqp.solve(H, f, A, np.array([1.0]))

    solve, scope = daqp.solve, (Stepper, "step")
    floor = floor_mod.qp_floor(run, cycles=2, paper_faithful_ms=10.0, unit_us=5.0, repeat=2, scope=scope,
                               compiled=False)
    assert daqp.solve is solve  # put back
    assert floor["solves_per_cycle"] == 1.5
    assert floor["sizes"] == {"3 variables, 1 rows": 3}
    # x = -f (H = I): k = 0 gives (-1, 2, -0.5), outside x2 <= 1; the others too
    assert floor["unconstrained_step_feasible"] == {"3 variables, 1 rows": 0}
    assert floor_mod.unconstrained_feasible((H, np.array([0.1, 0.1, 0.1]), A, np.array([1.0, 1.0, 1.0, 0.5]),
                                             np.array([-1.0, -1.0, -1.0, -1e30])))
    assert 0.0 < floor["qp_ms_per_cycle"] < 10.0
    assert floor["ceiling_vs_paper_faithful"] == pytest.approx(10.0 / floor["qp_ms_per_cycle"])
    assert floor["compiled_calls_per_cycle"] == 0.0
    assert floor["qp_and_model_ms_per_cycle"] == floor["qp_ms_per_cycle"]
    recorded, calls = floor_mod.record_problems(run, scope)
    assert calls == 0 and len(recorded) == 3 and not np.any(recorded[2][5])  # sense as passed, before the solver wrote it
    np.testing.assert_array_equal(recorded[1][1], 2.0 * f)
    floor_mod.print_floor(floor, default_ms=1.0)
    assert "could reach at most" in capsys.readouterr().out


def test_qp_floor_counts_compiled_calls() -> None:
    import casadi as ca
    import numpy as np

    from qpsoft.compiled import FastFunction

    floor_mod = load_script("_qp_floor")
    x = ca.SX.sym("x", 2)
    f = FastFunction(ca.Function("twice", [x], [2 * x]), compile=False)
    evaluate = FastFunction.evaluate

    class Stepper:
        def step(self) -> None:
            f(np.ones(2))
            f.evaluate()
            f.evaluate()

    def run() -> None:
        Stepper().step()
        f.evaluate()  # outside the scope: not counted

    floor = floor_mod.qp_floor(run, cycles=3, paper_faithful_ms=1.0, unit_us=10.0, scope=(Stepper, "step"),
                               compiled=False)
    assert FastFunction.evaluate is evaluate
    assert floor["compiled_calls_per_cycle"] == 1.0 and floor["solves_per_cycle"] == 0.0
    assert floor["qp_and_model_ms_per_cycle"] == pytest.approx(0.01)
    assert floor["ceiling_with_model_calls"] == pytest.approx(100.0)


def test_compiled_qp_solves_the_recorded_problems_as_daqp_does() -> None:
    import shutil
    import tempfile

    import daqp
    import numpy as np

    qp_mod = load_script("_compiled_qp")
    rng = np.random.default_rng(3)
    problems = []
    for _ in range(4):
        M = rng.normal(size=(3, 5))
        H = M.T @ M + 1e-2 * np.eye(5)
        f, A = rng.normal(size=5), rng.normal(size=(2, 5))
        bu, bl = np.r_[np.full(5, 0.3), 0.2, 0.1], np.r_[np.full(5, -0.3), -1e30, -1e30]
        problems.append((H, f, A, bu, bl, np.zeros(7, dtype=np.int32)))
    times = qp_mod.compiled_solve_times(problems, repeat=2)
    if times is None:
        pytest.skip("no C compiler or no DAQP headers in this CasADi")
    assert times.shape == (4,) and np.all(times > 0)
    with tempfile.TemporaryDirectory() as tmp:
        qp = qp_mod.CompiledQP(5, 2, Path(tmp), shutil.which("cc") or shutil.which("gcc"))
        for p in problems:
            qp.load(p)
            qp.solve_time_s(1)
            x = daqp.solve(*p[:5], p[5].copy())[0]
            np.testing.assert_allclose(qp.x, x, atol=1e-9)


def test_paired_rounds_take_the_median_of_each_rounds_speedup(bench, capsys) -> None:
    def report(default_ms: float, paper_ms: float) -> dict:
        results = {bench.DEFAULT: _result(bench, default_ms, 2.0 * default_ms, [[3, 4]]),
                   bench.PAPER_ANALYTIC: _result(bench, 4.0, 5.0, [[60, 60]]),
                   bench.PAPER: _result(bench, paper_ms, 260.0, [[60, 60]])}
        return bench.build_report(results, 10.0, [], {"cycles": 1})

    here = [report(0.5, 300.0), report(0.4, 200.0), report(1.0, 300.0)]
    old = [report(1.0, 300.0), report(0.2, 200.0), report(1.5, 300.0)]
    p = bench.paired(here, old)
    assert p["rounds"] == 3
    assert p["speedup"][bench.DEFAULT] == {"median": pytest.approx(1.5), "faster_rounds": 2}
    assert p["speedup"][bench.PAPER]["median"] == pytest.approx(1.0) and p["speedup"][bench.PAPER]["faster_rounds"] == 0
    assert p["ratios_this"]["default_vs_paper_faithful"] == pytest.approx(500.0)  # of 600, 500, 300
    assert p["ratios_baseline"]["default_vs_paper_faithful"] == pytest.approx(300.0)  # of 300, 1000, 200
    bench.print_paired(p)
    assert "2/3" in capsys.readouterr().out


def _daqp_form_problems(n_problems: int = 6) -> list[tuple]:
    """Small QPs in the recorded DAQP form: H = MᵀM + μI, a fixed coordinate, an absent bound, rows."""
    import numpy as np

    rng = np.random.default_rng(11)
    problems = []
    for _ in range(n_problems):
        M = rng.normal(size=(3, 6))
        H = M.T @ M + 1e-3 * np.eye(6)
        f, A = rng.normal(size=6), rng.normal(size=(3, 6))
        bu = np.r_[0.0, np.full(4, 0.4), 1e30, 0.3, 0.2, 0.25]
        bl = np.r_[0.0, np.full(4, -0.4), -1e30, -1e30, -1e30, -1e30]
        problems.append((H, f, A, bu, bl, np.zeros(9, dtype=np.int32)))
    return problems


def test_every_installed_qp_solver_meets_the_recorded_problems_as_daqp_does() -> None:
    import importlib.util

    import numpy as np

    mod = load_script("bench_qp_solvers")
    for problem in _daqp_form_problems():
        p = mod.unpack(problem)
        assert p["x_l"][0] == p["x_u"][0] == 0.0 and p["x_u"][5] == np.inf and np.all(p["r_l"] == -np.inf)
        x_ref = mod.prepare("daqp", problem, 1e-6)()
        assert mod.violation(p, x_ref) <= 1e-9
        for solver in ("quadprog", "proxqp", "piqp"):  # the dense solvers (OSQP: see the next test)
            if importlib.util.find_spec(mod.MODULES[solver]) is None:
                continue
            x = mod.prepare(solver, problem, 1e-6)()
            assert mod.agrees(p, x, x_ref, 1e-6), solver
        assert not mod.agrees(p, x_ref + 1.0, x_ref, 1e-6)  # infeasible and worse: no agreement


def test_solver_comparison_reports_times_agreement_and_missing_solvers(monkeypatch, capsys) -> None:
    mod = load_script("bench_qp_solvers")
    monkeypatch.setitem(mod.MODULES, "piqp", "no_such_module_here")
    problems = _daqp_form_problems(3)
    report = {"cycles": 3, "problems": 3, "repeat": 2, "tol": 1e-6,
              "solvers": mod.compare_solvers(problems, 3, ("daqp", "osqp", "piqp"), 2, 1e-6)}
    daqp_row = report["solvers"]["daqp"]
    assert daqp_row["agree_with_daqp"] == daqp_row["solved"] == 3 and daqp_row["per_cycle_ms"] > 0.0
    assert report["solvers"]["piqp"] == {"installed": False}
    assert report["solvers"]["osqp"]["problems"] == 3
    mod.print_solvers(report)
    out = capsys.readouterr().out
    assert "piqp      not installed" in out and "fastest per cycle" in out


def test_qp_floor_prices_the_compiled_calls_at_their_own_generated_code() -> None:
    import casadi as ca
    import numpy as np

    from qpsoft.compiled import BACKEND_COMPILED, FastFunction

    floor_mod = load_script("_qp_floor")
    x = ca.SX.sym("x", 21)
    heavy = FastFunction(ca.Function("floor_test_heavy", [x], [ca.densify(ca.jacobian(ca.sin(ca.mtimes(x, x.T)), x))]))
    if heavy.backend != BACKEND_COMPILED:
        pytest.skip("no C compiler: the functions run on CasADi's virtual machine")

    class Stepper:
        def step(self) -> None:
            heavy(np.linspace(0.0, 1.0, 21))
            heavy.input[:] = 2.0
            heavy.evaluate()

    inputs: list = []
    problems, calls = floor_mod.record_problems(lambda: Stepper().step(), (Stepper, "step"), inputs)
    assert calls == 2 and len(inputs) == 2 and not problems
    np.testing.assert_array_equal(inputs[0][1], np.linspace(0.0, 1.0, 21))  # what each call read
    np.testing.assert_array_equal(inputs[1][1], np.full(21, 2.0))
    one = floor_mod.generated_code_ms(inputs * 2, cycles=1, repeat=20)
    assert one > 0.0
    assert floor_mod.generated_code_ms([], cycles=1) == 0.0
    vm = FastFunction(ca.Function("floor_test_vm", [x], [2 * x]), compile=False)
    assert np.isnan(floor_mod.generated_code_ms([(vm, np.zeros(21))], cycles=1))
