"""The pneumatic rotary actuator (Festo DRVS-32-270-P, seed 000 Sec. II-B) as a dynamic plant.

A vane rotor with displacement D [m³/rad] between two chambers::

    τ_p = D (p_r − p_l)                                        (torque, k_τ = D)
    V_r = V_0 + D (θ − θ_min),   V_l = V_0 + D (θ_max − θ)      (chamber volumes)
    ṗ_j = (p_valve,j − p_j)/τ_f ∓ n (p_j + p_atm) D ω / V_j     (fill + polytropic compression)
    J ω̇ = τ_p + τ_load(θ) − τ_friction(ω)                       (rotor + arm about the axis)

The valve regulates each chamber only through its fill time constant, so a fast external torque
meets the pneumatic spring k = n D² Σ (p_j + p_atm)/V_j, which grows with the bias pressure: the axis
is back-drivable and the bias sets its stiffness (Sec. II-B, IV-C). Friction is Karnopp's
stick-slip model: viscous + Coulomb while moving, stuck until the net torque exceeds breakaway.
End stops at the stroke limits are rigid (the rotor stops dead and stays while pushed).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from .array_ops import NUMPY, ArrayOps


@dataclass(frozen=True)
class PRAPlantParams:
    """Physical parameters of the PRA (SI).

    Attributes:
        displacement: [m³/rad] D = k_τ (7.5 N·m / 0.45 MPa).
        stroke: [rad] (θ_min, θ_max) end stops.
        p_max: [Pa] supply (valve) limit.
        rotor_inertia: [kg·m²] rotor + bearing ring + mounting plate.
        dead_volume: [m³] per chamber at its end stop.
        polytropic_index: [-] n.
        fill_time_constant: [s] τ_f (0: chamber pressure = valve output).
        coulomb_friction: [N·m] τ_c.
        breakaway_friction: [N·m] τ_s ≥ τ_c.
        viscous_friction: [N·m·s/rad] b.
        stick_velocity: [rad/s] below this the rotor may stick.
        p_atm: [Pa] atmospheric pressure.
    """

    displacement: float
    stroke: tuple[float, float]
    p_max: float
    rotor_inertia: float
    dead_volume: float
    polytropic_index: float
    fill_time_constant: float
    coulomb_friction: float
    breakaway_friction: float
    viscous_friction: float
    stick_velocity: float
    p_atm: float


def pneumatic_stiffness(params: PRAPlantParams, theta: float, p_r: float, p_l: float) -> float:
    """Small-motion stiffness of the trapped air, k = n D² ((p_r+p_atm)/V_r + (p_l+p_atm)/V_l) [N·m/rad]."""
    D, n = params.displacement, params.polytropic_index
    v_r = params.dead_volume + D * (theta - params.stroke[0])
    v_l = params.dead_volume + D * (params.stroke[1] - theta)
    return n * D * D * ((p_r + params.p_atm) / v_r + (p_l + params.p_atm) / v_l)


class PRA:
    """State and integrator of the rotary actuator (plain floats: it runs at the integration rate)."""

    def __init__(self, params: PRAPlantParams, theta: float = 0.0, p_r: float = 0.0, p_l: float = 0.0) -> None:
        self.params = params
        self.reset(theta, p_r, p_l)

    def reset(self, theta: float, p_r: float, p_l: float) -> None:
        """At rest at ``theta`` [rad] with settled chamber pressures [Pa]."""
        lo, hi = self.params.stroke
        self.theta = min(max(float(theta), lo), hi)
        self.omega = 0.0
        self.p_r = float(p_r)
        self.p_l = float(p_l)
        self.friction = 0.0
        self.at_stop = self.theta in (lo, hi)

    @property
    def torque(self) -> float:
        """Pneumatic torque τ_p = D (p_r − p_l) [N·m]."""
        return self.params.displacement * (self.p_r - self.p_l)

    def step(self, dt: float, pv_r: float, pv_l: float, inertia: float, tau_load: float) -> None:
        """Advance by ``dt`` [s] with valve outputs ``pv_r, pv_l`` [Pa], total inertia about the axis
        [kg·m²] and external (arm-side) torque on the rotor ``tau_load`` [N·m]."""
        state = pra_update((self.theta, self.omega, self.p_r, self.p_l), pv_r, pv_l, inertia, tau_load,
                           dt, self.params, NUMPY)
        self.set_state(*(float(v) for v in state[:5]), bool(state[5]))

    def set_state(self, theta: float, omega: float, p_r: float, p_l: float, friction: float,
                  at_stop: bool) -> None:
        """The state after a step (:func:`pra_update`'s outputs)."""
        self.theta, self.omega, self.p_r, self.p_l, self.friction, self.at_stop = (
            theta, omega, p_r, p_l, friction, at_stop)


def pra_update(state: tuple[Any, Any, Any, Any], pv_r: Any, pv_l: Any, inertia: Any, tau_load: Any,
               dt: float, pr: PRAPlantParams, ops: ArrayOps) -> tuple[Any, Any, Any, Any, Any, Any]:
    """One step of the rotor and its chambers (module text); ``state`` = (θ [rad], ω [rad/s], p_r,
    p_l [Pa]). Returns (θ, ω, p_r, p_l, friction torque [N·m], at an end stop and pushed into it).

    The chambers fill toward the valves and are compressed by the vane; the rotor follows Karnopp's
    stick-slip friction (stuck while the drive is below breakaway, a moving rotor whose friction
    reverses it within the step sticks); the end stops are rigid.
    """
    theta, omega, p_r, p_l = state
    D = pr.displacement
    lo, hi = pr.stroke
    fill = 1.0 if pr.fill_time_constant <= 0.0 else -math.expm1(-dt / pr.fill_time_constant)
    dv = D * omega * dt
    v_r = pr.dead_volume + D * (theta - lo)
    v_l = pr.dead_volume + D * (hi - theta)
    floor = -0.9 * pr.p_atm  # vacuum bound (gauge)
    p_r = ops.fmax(p_r + fill * (pv_r - p_r) - pr.polytropic_index * (p_r + pr.p_atm) * dv / v_r, floor)
    p_l = ops.fmax(p_l + fill * (pv_l - p_l) + pr.polytropic_index * (p_l + pr.p_atm) * dv / v_l, floor)

    drive = D * (p_r - p_l) + tau_load
    b, tau_c = pr.viscous_friction, pr.coulomb_friction
    slow = ops.fabs(omega) < pr.stick_velocity
    stuck = ops.logic_and(slow, ops.fabs(drive) <= pr.breakaway_friction)  # friction balances the drive
    w_start = dt * (drive - ops.copysign(tau_c, drive)) / (inertia + dt * b)
    w_move = (inertia * omega + dt * (drive - ops.copysign(tau_c, omega))) / (inertia + dt * b)
    w_move = ops.if_else(w_move * omega < 0.0, 0.0, w_move)  # friction reversed the motion: stick
    w_new = ops.if_else(stuck, 0.0, ops.if_else(slow, w_start, w_move))
    moving = -(ops.copysign(tau_c, w_new) + b * w_new)
    friction = ops.if_else(stuck, -drive, ops.if_else(w_new != 0.0, moving, 0.0))
    theta = theta + w_new * dt

    at_hi, at_lo = theta >= hi, theta <= lo  # rigid stops: the rotor stops dead and stays while pushed
    theta = ops.if_else(at_hi, hi, ops.if_else(at_lo, lo, theta))
    w_new = ops.if_else(at_hi, ops.fmin(w_new, 0.0), ops.if_else(at_lo, ops.fmax(w_new, 0.0), w_new))
    at_stop = ops.logic_or(ops.logic_and(at_hi, drive >= 0.0), ops.logic_and(at_lo, drive <= 0.0))
    return theta, w_new, p_r, p_l, friction, at_stop
