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
        pr = self.params
        D = pr.displacement
        lo, hi = pr.stroke
        # chamber air: fill toward the valve, polytropic compression by the vane
        fill = 1.0 if pr.fill_time_constant <= 0.0 else -math.expm1(-dt / pr.fill_time_constant)
        dv = D * self.omega * dt
        v_r = pr.dead_volume + D * (self.theta - lo)
        v_l = pr.dead_volume + D * (hi - self.theta)
        p_r = self.p_r + fill * (pv_r - self.p_r) - pr.polytropic_index * (self.p_r + pr.p_atm) * dv / v_r
        p_l = self.p_l + fill * (pv_l - self.p_l) + pr.polytropic_index * (self.p_l + pr.p_atm) * dv / v_l
        floor = -0.9 * pr.p_atm  # vacuum bound (gauge)
        self.p_r, self.p_l = max(p_r, floor), max(p_l, floor)

        drive = D * (self.p_r - self.p_l) + tau_load
        J, b = inertia, pr.viscous_friction
        w = self.omega
        if abs(w) < pr.stick_velocity:
            if abs(drive) <= pr.breakaway_friction:  # stuck: friction balances the drive
                self.omega, self.friction = 0.0, -drive
                self._hold_stops(drive)
                return
            w_new = dt * (drive - math.copysign(pr.coulomb_friction, drive)) / (J + dt * b)
        else:
            w_new = (J * w + dt * (drive - math.copysign(pr.coulomb_friction, w))) / (J + dt * b)
            if w_new * w < 0.0:  # friction reversed the motion within the step: stick
                w_new = 0.0
        self.friction = -(math.copysign(pr.coulomb_friction, w_new) + b * w_new) if w_new else 0.0
        self.omega = w_new
        self.theta += w_new * dt
        self._hold_stops(drive)

    def _hold_stops(self, drive: float) -> None:
        lo, hi = self.params.stroke
        if self.theta >= hi:
            self.theta = hi
            self.omega = min(self.omega, 0.0)
        elif self.theta <= lo:
            self.theta = lo
            self.omega = max(self.omega, 0.0)
        self.at_stop = (self.theta >= hi and drive >= 0.0) or (self.theta <= lo and drive <= 0.0)
