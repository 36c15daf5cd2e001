"""qpsoft.control.runner: the closed-loop runner both systems share."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from qpsoft import lie
from qpsoft.control.controller import SoftArmController
from qpsoft.control.runner import Cycle, TrackingController, run_closed_loop, run_cycles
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


@pytest.mark.parametrize("args", [(-1, 0.1, 1), (1, 0.0, 1), (1, 0.1, 0)])
def test_bad_arguments(args: tuple[int, float, int]) -> None:
    n, period, sub = args
    with pytest.raises(InputError):
        run_cycles(FakePlant(), Doubler(), n, period, substeps=sub)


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
    with pytest.raises(InputError):
        run_closed_loop(ctrl, plant, lie.transform(), -1.0)
