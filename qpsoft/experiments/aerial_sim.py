"""The System A closed loop (seed 001, Sec. V): :func:`simulate` runs the aerial plant and
controller against a reference and logs a :class:`SimResult` at the control rate."""

from __future__ import annotations

import argparse
import math
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..control.aerial import SCHEMES, AerialController, AerialReference, AerialStepStatus
from ..errors import InputError
from ..lie import log_so3
from ..control.runner import Cycle, TrackingController, run_cycles
from ..interface import AerialCommand, AerialMeasurement
from ..sim.aerial_plant import AerialPlant
from .progress import progress_bar


def add_scheme_argument(p: argparse.ArgumentParser) -> None:
    """The ``--scheme`` option of the System A experiment commands."""
    p.add_argument("--scheme", choices=SCHEMES, default=None,
                   help="control scheme: decoupled (the paper's, default) or whole_body (one QP over base and arm)")


@dataclass
class SimResult:
    """Logged closed-loop run at the control rate (arrays with one row per control step, SI).

    ``rejected``: the gate's reason per step ("" for a frame used); ``safe_state``: the step ran in the
    safe state; ``cycle_time_s`` and ``overrun``: the step's wall time [s] and whether it exceeded the
    control period (machine-dependent, unlike every other field).
    """

    t: np.ndarray
    p_B: np.ndarray
    p_B_ref: np.ndarray
    att_err_deg: np.ndarray
    v_B: np.ndarray
    p_E: np.ndarray
    p_E_ref: np.ndarray
    q: np.ndarray
    pid: np.ndarray
    delta: np.ndarray
    saturated: np.ndarray
    reachable: np.ndarray
    unstable: bool
    unstable_at: float | None
    extra: dict[str, np.ndarray]
    rejected: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=str))
    safe_state: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    cycle_time_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    overrun: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))

    @property
    def ee_error(self) -> np.ndarray:
        """‖p_E − p_E^d‖ [m] per step."""
        return np.linalg.norm(self.p_E - self.p_E_ref, axis=1)

    @property
    def base_error(self) -> np.ndarray:
        return np.linalg.norm(self.p_B - self.p_B_ref, axis=1)

    def base_acceleration(self) -> np.ndarray:
        """True world acceleration of the base origin [m/s²] (central differences of its velocity)."""
        if len(self.t) < 3:
            return np.zeros_like(self.v_B)
        return np.gradient(self.v_B, self.t, axis=0)

    def window(self, t0: float, t1: float) -> np.ndarray:
        return (self.t >= t0) & (self.t <= t1)

    def gate_counts(self) -> dict[str, Any]:
        """Frames not used (in all and by the gate's reason; ``recovering`` counts the consistent frames
        held while the safe state lasts), safe-state steps, deadline overruns and the longest step [ms]
        of the run: what its JSON and CSV record (the last two are wall-time figures)."""
        by_reason = Counter(str(r) for r in self.rejected if r)
        return {"frames_rejected": int(sum(by_reason.values())), "rejected_by_reason": dict(sorted(by_reason.items())),
                "safe_state_steps": int(np.count_nonzero(self.safe_state)),
                "deadline_overruns": int(np.count_nonzero(self.overrun)),
                "cycle_time_max_ms": float(self.cycle_time_s.max() * 1e3) if self.cycle_time_s.size else 0.0}


#: The per-run counts a row of an experiment's CSV and JSON carries (the last two are wall-time figures).
RUN_COUNT_KEYS = ("frames_rejected", "safe_state_steps", "deadline_overruns", "cycle_time_max_ms")


def run_counts(r: SimResult) -> dict[str, Any]:
    """The scalar :meth:`SimResult.gate_counts` of one run, for a CSV row."""
    counts = r.gate_counts()
    return {k: counts[k] for k in RUN_COUNT_KEYS}


def gate_note(rows: list[dict[str, Any]]) -> str:
    """One Markdown line on the runs' rejected frames (``rows`` carry :data:`RUN_COUNT_KEYS`). The
    deadline overruns and step times are wall-time figures of the machine: they go to the JSON and
    CSV only, so that the report is the same on every machine."""
    rej, safe = (sum(int(r[k]) for r in rows) for k in RUN_COUNT_KEYS[:2])
    return (f"Measurement gate: {rej} frames rejected, {safe} steps in the safe state (deadline overruns "
            f"and step times, which depend on the machine, are in the JSON and CSV).")


def simulate(plant: AerialPlant, controller: AerialController, reference: Callable[[float], AerialReference],
             duration: float, rng: np.random.Generator, f_ext: Callable[[float], np.ndarray] | None = None,
             on_step: Callable[[AerialPlant, AerialCommand, AerialMeasurement, AerialStepStatus], dict] | None = None,
             progress: bool = False, desc: str = "simulate", max_base_error: float = 0.5,
             max_attitude_error_deg: float = 60.0) -> SimResult:
    """Run the closed loop from a hover at the reference's start for ``duration`` [s].

    The plant steps at its own rate (400 Hz), the controller at its rate (200 Hz) on noisy estimates
    drawn from ``rng``. The run stops early, flagged ``unstable``, when the base leaves its reference
    by more than ``max_base_error`` [m] or ``max_attitude_error_deg``, or the state stops being finite.
    """
    dt = controller.params.dt
    n_sub = round(dt / plant.dt)
    if n_sub < 1 or abs(n_sub * plant.dt - dt) > 1e-9:
        raise InputError(f"the control period {dt} s must be a multiple of the plant step {plant.dt} s")
    n = round(duration / dt)
    ref = reference(0.0)
    plant.reset(ref.p_B, ref.R_B, controller.q_nominal, rng=rng)
    controller.reset(plant.measure())
    tracker = TrackingController(controller, reference, dt)
    logs: dict[str, list] = {k: [] for k in ("t", "p_B", "p_B_ref", "att", "v_B", "p_E", "p_E_ref", "q", "pid",
                                             "delta", "sat", "reach", "rejected", "safe", "cycle", "overrun")}
    extra: dict[str, list] = {}
    unstable_at = []
    bar = progress_bar(n, progress, desc, "step", mininterval=0.5, leave=False)

    def record(c: Cycle) -> None:
        ref, st, tr = tracker.reference, tracker.status, plant.truth()
        att = math.degrees(float(np.linalg.norm(log_so3(ref.R_B.T @ tr.R))))
        for key, val in (("t", c.t), ("p_B", tr.p), ("p_B_ref", ref.p_B), ("att", att), ("v_B", tr.v),
                         ("p_E", tr.p_E), ("p_E_ref", ref.p_E), ("q", tr.q), ("pid", st.pid), ("delta", st.delta),
                         ("sat", st.saturated), ("reach", st.arm_reachable), ("rejected", st.measurement_rejected),
                         ("safe", st.safe_state), ("cycle", st.cycle_time_s), ("overrun", st.deadline_overrun)):
            logs[key].append(val)
        if on_step is not None:
            for key, val in on_step(plant, c.command, c.measurement, st).items():
                extra.setdefault(key, []).append(val)

    def diverged(c: Cycle) -> bool:
        bar.update(1)
        bad = (not np.all(np.isfinite(plant.x)) or np.linalg.norm(plant.p - tracker.reference.p_B) > max_base_error
               or logs["att"][-1] > max_attitude_error_deg)
        if bad:
            unstable_at.append(c.t)
        return bad

    run_cycles(plant, tracker, n, dt, n_sub, f_ext, on_command=record, on_cycle=diverged)
    bar.close()
    arr = {k: np.asarray(v) for k, v in logs.items()}
    return SimResult(arr["t"], arr["p_B"], arr["p_B_ref"], arr["att"], arr["v_B"], arr["p_E"], arr["p_E_ref"],
                     arr["q"], arr["pid"], arr["delta"], arr["sat"].astype(bool), arr["reach"].astype(bool),
                     bool(unstable_at), unstable_at[0] if unstable_at else None,
                     {k: np.asarray(v) for k, v in extra.items()}, rejected=np.asarray(logs["rejected"], dtype=str),
                     safe_state=arr["safe"].astype(bool), cycle_time_s=arr["cycle"].astype(float),
                     overrun=arr["overrun"].astype(bool))
