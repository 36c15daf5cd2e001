"""System S plant: the simulated HPN arm on the PRA, with valves and motion capture (DESIGN §5).

The **default** plant is the truth the controllers face, deliberately not their model:

* **Arm** — each segment is m sub-elements (bending about y and x, passive torsion, extension),
  built as a Pinocchio chain ``RZ(θ_rot) · Πᵢ [PZ(h/2) · Π_k (RY RX RZ PZ(h or h/2))]``: the rotations
  sit at the sub-element midpoints, so a segment is a polygon inscribed in a curve instead of the
  controller's single spherical joint. The rest shape is the balance of the chamber forces on the
  honeycomb (:mod:`.honeycomb`): bending moments and axial force from each airbag's area, azimuth and
  lever arm, on this unit's stiffness (Table I with fabrication scatter, series split over
  sub-elements, raised by the mean chamber pressure), with bending/extension–twist coupling of the
  helical cells, TPU hysteresis and creep. It never goes through the controller's input map.
  Masses are assumed (``models/hpn_plant.yaml``). The arm is quasi-static: each motion-capture frame solves

      ∇U(q) = K(P) (q − q_rest(P)) + g(q) − Jᵀ f_ext = 0                       (DESIGN §5)

  by warm-started simplified Newton (H = K + ∂g/∂q from Pinocchio, its LU reused between frames
  while it contracts; :mod:`.arm_statics`; g(q), the residual and the end's Jacobian and pose of
  each iterate from one compiled function of the same chain, :mod:`.arm_gravity`). With the end locked,
  the end-effector pose is held by a constraint and the multiplier is the reaction wrench.
* **PRA** — a dynamic rotor (:mod:`.pra`) with air compliance, stick-slip friction and end stops,
  carrying the arm's inertia about the axis (from its current shape, the CRBA's M₀₀; the arm rides
  on the rotor as a rigid body between frames, its torsion is quasi-static). The slewing bearing
  takes the radial loads, so only the gravity torque about the axis (zero when it is vertical)
  and the arm's reaction reach the rotor.
* **Valves and chambers** — 16 + 2 proportional valves (:mod:`.valves`); each arm chamber fills from
  its valve through the hose (:mod:`.chambers`), so the arm reconfigures at the rate the air allows;
  integrated with the PRA at 600 Hz, one compiled function per frame (:mod:`.air_frame`); the rest
  shape of each frame from the chamber pressures is one compiled function too (:mod:`.rest_frame`).
* **Motion capture** — 60 Hz frames with noise, latency, dropouts (:mod:`.mocap`).

The **nominal** plant (:class:`~.nominal_plant.NominalHPNPlant`) is exactly the controller's model,
for tests. :func:`make_plant` builds either from the parameters of :mod:`.hpn_params`; both follow
:class:`qpsoft.interface.SoftArmPlant`.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from ..interface import (
    N_ARM_CHAMBERS,
    N_PRA_CHAMBERS,
    Measurement,
    PlantTruth,
    check_pressures,
    pressure_arrays,
)
from ..params import Bound, checked_field
from .air_frame import N_VALVES, AirFrameIntegrator
from .arm_statics import ArmStatics, Equilibrium, EquilibriumError, follower_wrench_stiffness
from .chambers import ChamberFill, chamber_volumes
from .honeycomb import RestMemory
from .hpn_params import ArmPlantParams, HPNPlantParams, load_plant_params, with_overrides
from .mocap import MotionCapture
from .nominal_plant import MAX_ADVANCE_S, NominalHPNPlant, check_advance
from .pra import PRA
from .rest_frame import RestFrame
from .valves import ValveBank

__all__ = ["MAX_ADVANCE_S", "ArmPlantParams", "ArmStatics", "Equilibrium", "EquilibriumError", "HPNPlant",
           "HPNPlantParams", "NominalHPNPlant", "follower_wrench_stiffness", "load_plant_params", "make_plant",
           "with_overrides"]

_CONTINUATION_STEPS = (4, 16)  # sub-steps of the inputs when Newton fails from the last equilibrium
PAYLOAD_BOUND = Bound(0.0, 5.0)  # [kg] the arm lifts 0.5 kg in Fig. 8; 5 kg would crush it


# ----------------------------------------------------------------------------- the default plant
class HPNPlant:
    """The default System S plant: quasi-static arm, dynamic PRA, valves, motion capture.

    Args:
        params: plant parameters (:func:`load_plant_params`, :func:`with_overrides`).
        rng: the generator every random number of the run comes from (noise, dropouts); the unit's
            fabrication scatter comes from ``params.honeycomb.robot_seed`` instead.

    Time advances on the integration grid (1/600 s by default): :attr:`t` is the requested time and
    the state is integrated to the last grid step at or before it. Each motion-capture frame (60 Hz)
    re-solves the arm equilibrium with the chamber pressures and PRA angle of that instant.
    """

    def __init__(self, params: HPNPlantParams, rng: np.random.Generator) -> None:
        self.params = params
        self.rng = rng
        self.statics = ArmStatics(params.hpn, params.arm, params.chambers, params.honeycomb)
        hpn, v = params.hpn, params.valves
        v0, dv = chamber_volumes(self.statics.unit.area, hpn.length, params.chambers)
        self.chambers = ChamberFill(v0, dv, params.chambers, hpn.p_max, params.pra.p_atm, np.zeros(N_ARM_CHAMBERS))
        self.memory = RestMemory(params.honeycomb, hpn.length)
        self.rest_frame = RestFrame(self.statics, self.memory)
        self.dt = 1.0 / v.integration_rate
        self.steps_per_frame = round(v.integration_rate / params.mocap.frame_rate)
        lo = np.r_[np.full(N_ARM_CHAMBERS, hpn.p_min), np.full(N_PRA_CHAMBERS, hpn.pra.p_min)]
        hi = np.r_[np.full(N_ARM_CHAMBERS, hpn.p_max), np.full(N_PRA_CHAMBERS, hpn.pra.p_max)]
        rate = np.r_[np.full(N_ARM_CHAMBERS, v.arm_rate_limit), np.full(N_PRA_CHAMBERS, v.pra_rate_limit)]
        self.valves = ValveBank(lo, hi, rate, v.valve_time_constant, lo)
        self.pra = PRA(params.pra)
        self.air = AirFrameIntegrator(self.dt, self.steps_per_frame, v.valve_time_constant, rate, lo, hi,
                                      self.chambers.constants, params.pra)
        self.mocap = MotionCapture(params.mocap, rng)
        self.wrench_local: np.ndarray | None = None
        self.T_lock: np.ndarray | None = None
        self.newton_log: list[int] = []
        self.reset()

    # ------------------------------------------------------------------ setup
    def reset(self, arm_pressures_Pa: Any = None, pra_pressures_Pa: Any = None, theta_rot: float = 0.0,
              rest_memory: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        """Start at rest at t = 0 with settled pressures (default: arm vented, PRA at the bias).

        ``rest_memory``: the TPU memory (play and creep states, :meth:`rest_memory`) a run left, to
        continue from; default: settled after a long hold at these pressures (no play offset, full
        creep). Releases a locked end and removes an external wrench; the payload stays.

        Raises:
            InputError: pressures outside their ranges, an angle outside the stroke, a malformed memory.
        """
        hpn = self.params.hpn
        p_arm = np.zeros(N_ARM_CHAMBERS) if arm_pressures_Pa is None else arm_pressures_Pa
        p_pra = np.full(N_PRA_CHAMBERS, hpn.pra.bias) if pra_pressures_Pa is None else pra_pressures_Pa
        p_arm = check_pressures(p_arm, N_ARM_CHAMBERS, hpn.p_min, hpn.p_max, "arm pressures")
        p_pra = check_pressures(p_pra, N_PRA_CHAMBERS, hpn.pra.p_min, hpn.pra.p_max, "PRA pressures")
        theta = float(theta_rot)
        lo, hi = hpn.pra.stroke
        if not np.isfinite(theta) or not lo <= theta <= hi:
            raise InputError(f"theta_rot = {theta_rot} rad outside the stroke [{lo:.4f}, {hi:.4f}] rad")
        self.valves.reset(np.r_[p_arm, p_pra])
        self.chambers.reset(p_arm)
        if rest_memory is None:
            self.memory.reset(self.statics.segment_rest_state(p_arm)[0])
        else:
            self.memory.restore(*rest_memory)
        self.pra.reset(theta, p_pra[0], p_pra[1])
        self.t = 0.0
        self._k = 0
        self._t_rest = 0.0
        self.T_lock = None
        self.wrench_local = None
        self.newton_log = []
        self._eq: Equilibrium | None = None
        self._solved: tuple[float, np.ndarray, np.ndarray] | None = None  # (θ, q_rest, K) of self._eq
        self._solve_arm()
        self.mocap.reset()
        self._capture(available_now=True)

    def set_payload(self, mass_kg: float) -> None:
        """Point mass [kg] at the end effector (0 / 0.2 / 0.5 kg in Fig. 8); re-solves the arm."""
        self.statics.set_payload(mass_kg)
        self._solve_arm()

    def set_external_wrench(self, wrench_local: Any = None) -> None:
        """A wrench [f; τ] (6,) [N, N·m] applied at the end effector in its own frame (None: off)."""
        if wrench_local is None:
            self.wrench_local = None
        else:
            w = np.asarray(wrench_local, dtype=float)
            if w.shape != (6,) or not np.all(np.isfinite(w)):
                raise InputError(f"wrench must be a finite (6,) vector [f; τ], got {w}")
            self.wrench_local = w.copy()
        self._solve_arm()

    def lock_end(self, locked: bool = True) -> None:
        """Fix the end effector to the ground at its current pose (or release it).

        While locked, :meth:`truth` reports the reaction wrench (Lagrange multiplier) and the PRA
        works against the arm's torsional stiffness (blocked-output torque tests, Fig. 10).
        """
        if locked:
            self.T_lock = self.statics.tool_pose(self.pra.theta, self._eq.x)
        else:
            self.T_lock = None
        self._solve_arm()

    # ------------------------------------------------------------------ interface
    def command(self, arm_pressures_Pa: Any, pra_pressures_Pa: Any = None) -> None:
        """Valve commands (16,) and [p_r, p_l] (2,) [Pa], or one command carrying both (a
        :class:`~qpsoft.interface.PressureCommand`); typed InputError and no effect when invalid."""
        arm_pressures_Pa, pra_pressures_Pa = pressure_arrays(arm_pressures_Pa, pra_pressures_Pa)
        hpn = self.params.hpn
        p_arm = check_pressures(arm_pressures_Pa, N_ARM_CHAMBERS, hpn.p_min, hpn.p_max, "arm pressures")
        p_pra = check_pressures(pra_pressures_Pa, N_PRA_CHAMBERS, hpn.pra.p_min, hpn.pra.p_max, "PRA pressures")
        self.valves.set_command(np.concatenate((p_arm, p_pra)))

    def advance(self, duration_s: float) -> None:
        """Integrate ``duration_s`` [s] (≤ :data:`MAX_ADVANCE_S`): valves, chamber fill and PRA every
        step, arm equilibrium (with hysteresis and creep) + mocap every frame.

        :attr:`t` moves with every integration step, so an interrupted call (an exception, Ctrl-C)
        leaves the clock at the state's time, not at the requested end.
        """
        t_end = self.t + check_advance(duration_s)
        k_end = math.floor(t_end / self.dt + 1e-9)
        air, spf = self.air, self.steps_per_frame
        air.state[:N_VALVES] = self.valves.output
        air.state[N_VALVES:N_VALVES + N_ARM_CHAMBERS] = self.chambers.p
        pra = self.pra
        air.state[N_VALVES + N_ARM_CHAMBERS:] = (pra.theta, pra.omega, pra.p_r, pra.p_l)
        air.command[:] = self.valves.command
        while self._k < k_end:
            n = min(spf - self._k % spf, k_end - self._k)  # up to the next frame
            air.load[:] = (self._inertia, self._tau0, self._k_load, self._theta0)
            friction, at_stop = air.run(n)
            self._k += n
            self.t = min(max(self.t, self._k * self.dt), t_end)
            self._unpack_air(friction, at_stop)
            if self._k % spf == 0:
                self._solve_arm()
                self._capture()
        self.t = t_end

    def _unpack_air(self, friction: float, at_stop: bool) -> None:
        """Valve outputs, chamber pressures and rotor state from the integrator's packed state."""
        x = self.air.state
        self.valves.output = x[:N_VALVES].copy()
        self.chambers.p = x[N_VALVES:N_VALVES + N_ARM_CHAMBERS].copy()
        theta, omega, p_r, p_l = x[N_VALVES + N_ARM_CHAMBERS:].tolist()
        self.pra.set_state(theta, omega, p_r, p_l, friction, at_stop)

    def measure(self) -> Measurement:
        """The newest motion-capture frame delivered by now."""
        return self.mocap.latest(self.t)

    def rest_memory(self) -> tuple[np.ndarray, np.ndarray]:
        """The TPU memory now: play and creep states of the segment rest states, (n_seg, 4) each
        (copies; :meth:`reset` continues from them)."""
        return self.memory.y.copy(), self.memory.c.copy()

    def truth(self) -> PlantTruth:
        """Ground truth at the current time (metrics and tests)."""
        eq = self._eq
        T, segs = self.statics.poses(self.pra.theta, eq.x)
        if self.T_lock is not None:
            R = T[:3, :3]
            reaction = -np.r_[R @ eq.lam[:3], R @ eq.lam[3:]]
        else:
            reaction = np.full(6, np.nan)
        return PlantTruth(
            t=self.t, T_world_ee=T, theta_rot=self.pra.theta, omega_rot=self.pra.omega,
            arm_pressures_Pa=self.chambers.p.copy(), pra_pressures_Pa=np.array([self.pra.p_r, self.pra.p_l]),
            arm_commands_Pa=self.valves.command[:16].copy(), pra_commands_Pa=self.valves.command[16:].copy(),
            q=self.statics.full_q(self.pra.theta, eq.x), equilibrium_residual=eq.residual,
            newton_iterations=eq.iterations, reaction_wrench=reaction, pra_torque_Nm=self.pra.torque,
            at_end_stop=self.pra.at_stop, T_world_segments=segs,
        )

    @property
    def pra_inertia(self) -> float:
        """Inertia the PRA drives [kg·m²]: rotor + arm about the axis at its current shape
        (a third of the arm's when the end is locked)."""
        return self._inertia

    # ------------------------------------------------------------------ internals
    def _solve_arm(self) -> None:
        st = self.statics
        t_now = self._k * self.dt
        # segment_rest_state → memory.update → expand, compiled in one call (rest_frame)
        x_rest, k = self.rest_frame(self.chambers.p, t_now - self._t_rest)
        self._t_rest = t_now
        theta = self.pra.theta
        inputs = self._equilibrium_inputs(x_rest, k, theta)
        if self._eq is not None and inputs == self._eq_inputs:
            # the same inputs bit for bit: Newton warm-started at the last solution stops before its
            # first step, so the solve's result is the last one with zero iterations
            eq = self._eq
            self._eq = replace(eq, x=eq.x.copy(), lam=eq.lam.copy(), iterations=0)
            self.newton_log.append(0)
            return
        eq = self._equilibrium(theta, x_rest, k)
        self._eq_inputs = inputs
        self.newton_log.append(eq.iterations)
        inertia, self._T_tool = st.inertia_and_pose(theta, eq.x)
        self._k_load = 0.0
        if self.T_lock is not None:
            # the locked arm is a torsion spring on the rotor: linearize its torque between frames
            # (its exact slope at the equilibrium); a rod driven at one end and fixed at the other
            # moves a third of its inertia
            self._k_load = st.locked_torque_slope(theta, eq, k, self.wrench_local, self.T_lock)
            inertia /= 3.0
        self._eq = eq
        self._solved = (theta, x_rest, k)
        self._tau0, self._theta0 = eq.tau_load, theta
        self._inertia = self.params.pra.rotor_inertia + inertia

    def _equilibrium(self, theta: float, x_rest: np.ndarray, k: np.ndarray) -> Equilibrium:
        """The arm equilibrium at (θ, q_rest, K), warm-started at the last one.

        When Newton does not converge from there (a large change within one frame, e.g. the PRA
        twisting a locked arm), the inputs are walked from the last solved ones in 4, then 16 equal
        steps, each solve warm-started at the one before (continuation); the iterations of all of
        them are counted. EquilibriumError when even that fails.
        """
        st, w, lock = self.statics, self.wrench_local, self.T_lock
        x0 = None if self._eq is None else self._eq.x
        lam0 = None if self._eq is None else self._eq.lam
        try:
            return st.solve(theta, x_rest, k, x0, w, lock, lam0)
        except EquilibriumError:
            if self._solved is None:
                raise
            error = None
        theta_0, x_rest_0, k_0 = self._solved
        for n in _CONTINUATION_STEPS:
            x, lam, its = x0, lam0, 0
            try:
                for i in range(1, n + 1):
                    s = i / n
                    eq = st.solve(theta_0 + s * (theta - theta_0), x_rest_0 + s * (x_rest - x_rest_0),
                                  k_0 + s * (k - k_0), x, w, lock, lam)
                    x, lam, its = eq.x, eq.lam, its + eq.iterations
                return replace(eq, iterations=its)
            except EquilibriumError as exc:
                error = exc
        raise EquilibriumError(f"arm equilibrium not found even by continuation in {_CONTINUATION_STEPS[-1]} steps "
                               f"from the last one (θ {theta_0:.4f} → {theta:.4f} rad): {error}") from error

    def _equilibrium_inputs(self, x_rest: np.ndarray, k: np.ndarray, theta: float) -> tuple:
        """Everything the arm equilibrium depends on, as exact bits (float.hex keeps −0.0 apart)."""
        wrench = None if self.wrench_local is None else self.wrench_local.tobytes()
        lock = None if self.T_lock is None else self.T_lock.tobytes()
        return x_rest.tobytes(), k.tobytes(), float(theta).hex(), self.statics.load_key, wrench, lock

    def _capture(self, available_now: bool = False) -> None:
        # the pose of the last solved equilibrium (its θ is the PRA angle of this frame)
        self.mocap.capture(self._k * self.dt, self._T_tool, self.pra.theta, available_now)

    def __repr__(self) -> str:
        return (f"HPNPlant(t={self.t:.3f} s, sub_elements={self.statics.m}, nq={self.statics.nq}, "
                f"payload={self.statics.payload:g} kg, locked={self.T_lock is not None})")


# ----------------------------------------------------------------------------- factory
def make_plant(kind: str = "default", seed: int | np.random.Generator = 0, path: str | Path | None = None,
               **overrides: Any) -> HPNPlant | NominalHPNPlant:
    """Build a System S plant.

    Args:
        kind: ``"default"`` (the physical simulator) or ``"nominal"`` (the controller's model).
        seed: seed (or generator) of every random number of the plant.
        path: plant model file (default ``models/hpn_plant.yaml``).
        **overrides: parameter fields by name, see :func:`with_overrides`; ``payload_kg`` sets a payload.
    """
    payload = overrides.pop("payload_kg", None)
    if payload is not None:
        checked_field("payload_kg", payload, PAYLOAD_BOUND)
    params = with_overrides(load_plant_params(path), **overrides)
    if kind == "nominal":
        if payload:
            raise InputError("the nominal plant has no gravity, so no payload")
        return NominalHPNPlant(params)
    if kind != "default":
        raise InputError(f"unknown plant kind '{kind}'; choose 'default' or 'nominal'")
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    plant = HPNPlant(params, rng)
    if payload:
        plant.set_payload(payload)
    return plant
