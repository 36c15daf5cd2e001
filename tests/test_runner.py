"""qpsoft.control.runner: the closed-loop runner both systems share."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from qpsoft import lie
from qpsoft.control.controller import SoftArmController
from qpsoft.control.runner import MAX_CYCLES, MIN_PERIOD_S, Cycle, TrackingController, run_closed_loop, run_cycles
from qpsoft.errors import InputError
from qpsoft.sim.hpn_plant import make_plant


class FakePlant:
    """Records every call; its measurement is its time."""

    def __init__(self) -> None:
        self.t = 0.0
        self.calls: list[tuple[Any, ...]] = []

    def command(self, cmd: Any) -> None:
        self.calls.append(("command", cmd))

    def advance(self, duration_s: float, f_ext: Any = None) -> None:
        self.t += duration_s
        self.calls.append(("advance", duration_s, f_ext))

    def measure(self) -> float:
        self.calls.append(("measure",))
        return self.t

    def truth(self) -> float:
        return self.t


class Doubler:
    def step(self, measurement: float) -> float:
        return 2.0 * measurement


def test_one_cycle_measures_steps_commands_then_advances_in_substeps() -> None:
    plant = FakePlant()
    log = run_cycles(plant, Doubler(), 2, 0.5, substeps=2)
    assert [c.k for c in log] == [0, 1] and [c.t for c in log] == [0.0, 0.5]
    assert plant.calls == [("measure",), ("command", 0.0), ("advance", 0.25, None), ("advance", 0.25, None),
                           ("measure",), ("command", 1.0), ("advance", 0.25, None), ("advance", 0.25, None)]
    assert log[1].measurement == 0.5 and log[1].command == 1.0 and log[1].compute_s >= 0.0


def test_disturbance_is_sampled_at_the_cycle_start_and_held() -> None:
    plant = FakePlant()
    run_cycles(plant, Doubler(), 2, 0.5, substeps=2, disturbance=lambda t: 10.0 * t)
    forces = [c[2] for c in plant.calls if c[0] == "advance"]
    assert forces == [0.0, 0.0, 5.0, 5.0]


def test_hooks_see_the_cycle_before_and_after_the_plant_advances_and_can_stop() -> None:
    plant = FakePlant()
    before: list[float] = []
    after: list[float] = []

    def on_command(c: Cycle) -> None:
        before.append(plant.t)

    def on_cycle(c: Cycle) -> bool:
        after.append(plant.t)
        return c.k == 2

    log = run_cycles(plant, Doubler(), 10, 0.1, on_command=on_command, on_cycle=on_cycle)
    assert len(log) == 3
    assert before == pytest.approx([0.0, 0.1, 0.2]) and after == pytest.approx([0.1, 0.2, 0.3])


@pytest.mark.parametrize("args,name", [
    ((-1, 0.1, 1), "n_cycles"), ((MAX_CYCLES + 1, 0.1, 1), "n_cycles"), ((2.5, 0.1, 1), "n_cycles"),
    ((True, 0.1, 1), "n_cycles"), ((1, 0.0, 1), "period_s"), ((1, 1e-12, 1), "period_s"),
    ((1, 0.5 * MIN_PERIOD_S, 1), "period_s"), ((1, float("nan"), 1), "period_s"), ((1, float("inf"), 1), "period_s"),
    ((1, "0.1", 1), "period_s"), ((1, 0.1, 0), "substeps"), ((1, 0.1, 1.5), "substeps")])
def test_bad_arguments_name_the_argument(args: tuple[Any, Any, Any], name: str) -> None:
    n, period, sub = args
    plant = FakePlant()
    with pytest.raises(InputError, match=name):
        run_cycles(plant, Doubler(), n, period, substeps=sub)
    assert plant.calls == []  # rejected before any work


def test_the_smallest_period_runs() -> None:
    assert len(run_cycles(FakePlant(), Doubler(), 3, MIN_PERIOD_S)) == 3


def test_tracking_controller_follows_the_reference_at_the_cycle_times() -> None:
    class Follower:
        def step(self, meas: float, ref: float) -> tuple[float, str]:
            return ref - meas, f"ref {ref}"

    tracker = TrackingController(Follower(), lambda t: 100.0 * t, 0.25)
    log = run_cycles(FakePlant(), tracker, 3, 0.25)
    assert [c.command for c in log] == [0.0, 25.0 - 0.25, 50.0 - 0.5]
    assert tracker.reference == 50.0 and tracker.status == "ref 50.0"


def test_run_closed_loop_logs_one_row_per_cycle() -> None:
    plant = make_plant("nominal")
    ctrl = SoftArmController()
    ctrl.reset()
    T_goal = plant.truth().T_world_ee
    seen: list[tuple[int, float]] = []
    tr = run_closed_loop(ctrl, plant, T_goal, 3 * ctrl.params.period, on_cycle=lambda k, e: seen.append((k, e)))
    assert tr.t.shape == (3,) and tr.arm_pressures.shape == (3, 16) and len(tr.flags) == 3
    np.testing.assert_allclose(tr.t, ctrl.params.period * np.arange(1, 4))
    assert [k for k, _ in seen] == [0, 1, 2] and [e for _, e in seen] == list(tr.err_pos_mm)
    assert tr.err_pos_mm[-1] < 1.0
    assert tr.deadline_overrun.shape == (3,) and tr.deadline_overrun.dtype == bool
    with pytest.raises(InputError):
        run_closed_loop(ctrl, plant, lie.transform(), -1.0)


@pytest.mark.parametrize("kwargs,name", [
    ({"duration_s": float("nan")}, "duration_s"), ({"duration_s": float("inf")}, "duration_s"),
    ({"duration_s": 0.0}, "duration_s"), ({"duration_s": "1"}, "duration_s"),
    ({"duration_s": 1.0, "period_s": 1e-12}, "period_s"), ({"duration_s": 1.0, "period_s": float("nan")}, "period_s"),
    ({"duration_s": 1e9, "period_s": 1e-3}, "duration_s")])
def test_run_closed_loop_rejects_absurd_durations_and_periods(kwargs: dict[str, Any], name: str) -> None:
    plant = make_plant("nominal")
    ctrl = SoftArmController()
    ctrl.reset()
    t0 = plant.t
    with pytest.raises(InputError, match=name):
        run_closed_loop(ctrl, plant, plant.truth().T_world_ee, **kwargs)
    assert plant.t == t0 and ctrl.T_goal is None  # nothing ran, not even set_goal


def test_trace_csv_has_the_overrun_column(tmp_path) -> None:
    plant = make_plant("nominal")
    ctrl = SoftArmController()
    ctrl.reset()
    tr = run_closed_loop(ctrl, plant, plant.truth().T_world_ee, 2 * ctrl.params.period)
    tr.deadline_overrun[:] = [True, False]
    tr.to_csv(tmp_path / "trace.csv")
    rows = (tmp_path / "trace.csv").read_text().splitlines()
    col = rows[0].split(",").index("deadline_overrun")
    assert [r.split(",")[col] for r in rows[1:]] == ["1", "0"] and tr.overruns == 1
