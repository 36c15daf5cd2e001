"""The omnidirectional tilt-rotor hexacopter base (seed 001, Sec. II-A.1 and IV-A).

Six tilt units sit at yaw ψ_k = 30° + k·60° on arms of length L in the base plane. Unit k tilts about
its arm (radial axis e_r,k); its coaxial rotor pair, both at speed ω_k, gives the thrust
T_k = 2 k_f ω_k² along d_k(α_k) = cos α_k ẑ + sin α_k e_t,k (e_t,k = ẑ × e_r,k). Written as one
force per unit with a lateral and a vertical component,

    F_k = f_lat,k e_t,k + f_ver,k ẑ,     α_k = atan2(f_lat,k, f_ver,k),   T_k = ‖(f_lat,k, f_ver,k)‖,

the body wrench is linear in the 12 unit forces: w = A_alloc f (the static allocation matrix).
Each unit adds the net drag torque of its pair, −σ_k (c_up T_up − c_low T_low) d_k, which for equal
rotor speeds is a constant multiple of F_k and so stays in the linear map.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from ..errors import InputError, ModelFileError
from ..params import ModelReader, model_path
from .delta import MODEL_FILE


@dataclass(frozen=True)
class OmavParams:
    """Parameters of the tilt-rotor base (SI)."""

    mass: float  # [kg] airframe with tilt units
    inertia: np.ndarray  # [kg m²] about the CoG, in F_B
    arm_length: float  # [m]
    yaw: np.ndarray  # [rad] azimuth of each unit
    k_f: float  # [N/(rad/s)²] thrust constant of one rotor
    rotor_speed_max: float  # [rad/s]
    motor_tau: np.ndarray  # [s] (upper, lower) motor time constants
    moment_const: np.ndarray  # [m] (upper, lower) drag torque per thrust
    spin: np.ndarray  # sign of each unit's upper rotor spin
    tilt_tau: float  # [s]
    tilt_rate_max: float  # [rad/s]
    polygon_sides: int
    regularization: float

    @classmethod
    def from_yaml(cls, path: str | os.PathLike[str] | None = None) -> OmavParams:
        m = ModelReader(model_path(MODEL_FILE) if path is None else path)
        # physical ranges of a multirotor of this class (a gram or millimetre slip falls outside)
        off = math.radians(m.scalar("vehicle.arm_yaw_offset_deg", lo=-360.0, hi=360.0))
        spin = m.array("vehicle.upper_spin_sign", shape=(6,))
        if not np.all(np.abs(spin) == 1):
            raise ModelFileError(m.path, "vehicle.upper_spin_sign", "entries must be +1 or -1")
        sides = m.integer("vehicle.thrust_polygon_sides", lo=4, hi=256)
        return cls(
            mass=m.scalar("vehicle.mass_kg", positive=True, hi=100.0),
            inertia=np.diag(m.array("vehicle.inertia_kgm2", shape=(3,), positive=True, hi=10.0)),
            arm_length=m.scalar("vehicle.arm_length_m", positive=True, hi=2.0),
            yaw=off + np.arange(6) * math.pi / 3.0,
            k_f=m.scalar("vehicle.thrust_constant", positive=True, hi=1e-3),  # N/(rad/s)²
            rotor_speed_max=m.scalar("vehicle.rotor_speed_max_rad_s", positive=True, hi=1e4),
            motor_tau=m.array("vehicle.motor_time_constant_s", shape=(2,), positive=True, hi=1.0),
            moment_const=m.array("vehicle.moment_constant_m", shape=(2,), lo=0.0, hi=0.1),
            spin=spin,
            tilt_tau=m.scalar("vehicle.tilt_time_constant_s", positive=True, hi=1.0),
            tilt_rate_max=m.scalar("vehicle.tilt_rate_max_rad_s", positive=True, hi=100.0),
            polygon_sides=sides,
            regularization=m.scalar("vehicle.allocation_regularization", positive=True, hi=1.0),
        )

    @property
    def unit_thrust_max(self) -> float:
        """Largest thrust [N] of one unit (both rotors at full speed)."""
        return 2.0 * self.k_f * self.rotor_speed_max ** 2


@dataclass(frozen=True)
class Allocation:
    """Actuator set-points realising a body wrench.

    Attributes:
        forces: (6, 2) per-unit (lateral, vertical) forces [N].
        tilt: (6,) tilt angles [rad].
        rotor_speed: (6,) speed of both rotors of each unit [rad/s].
        wrench: (6,) the wrench [N, N m] these set-points produce.
        residual: ‖wrench − requested‖ (0 when the request was feasible).
        status: ``"exact"`` or ``"saturated"`` (best effort under the limits).
        method: ``"pinv"`` or ``"qp:<solver>"``.
    """

    forces: np.ndarray
    tilt: np.ndarray
    rotor_speed: np.ndarray
    wrench: np.ndarray
    residual: float
    status: str
    method: str

    @property
    def saturated(self) -> bool:
        return self.status != "exact"


def check_wrench(w: Any) -> np.ndarray:
    """A body wrench (6,) [N, N m] as a float array; InputError if misshapen or not finite."""
    a = np.asarray(w, dtype=float)
    if a.shape != (6,):
        raise InputError(f"wrench must have shape (6,), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InputError(f"wrench contains NaN or inf: {a}")
    return a


class Omav:
    """The tilt-rotor base: allocation matrix, thrust polygon, pseudoinverse allocation, forward model.

    The bounded (QP) allocation is :func:`qpsoft.control.base_allocation.allocate_base_qp`.
    """

    def __init__(self, params: OmavParams) -> None:
        self.params = params
        p = params
        c, s = np.cos(p.yaw), np.sin(p.yaw)
        self.positions = p.arm_length * np.column_stack([c, s, np.zeros(6)])  # r_k in F_B [m]
        self.e_t = np.column_stack([-s, c, np.zeros(6)])  # lateral direction of each unit
        # net drag torque per unit force for equal rotor speeds: −σ (c_up − c_low) / 2
        self.drag = -p.spin * 0.5 * (p.moment_const[0] - p.moment_const[1])
        z = np.array([0.0, 0.0, 1.0])
        A = np.zeros((6, 12))
        for k in range(6):
            for j, d in enumerate((self.e_t[k], z)):
                A[:3, 2 * k + j] = d
                A[3:, 2 * k + j] = np.cross(self.positions[k], d) + self.drag[k] * d
        self.A = A
        self.A_pinv = np.linalg.pinv(A)
        n = p.polygon_sides
        ang = 2.0 * np.pi * np.arange(n) / n
        self.polygon_normals = np.column_stack([np.sin(ang), np.cos(ang)])  # (lat, vert) per side
        self.polygon_offsets = p.unit_thrust_max * math.cos(math.pi / n) * np.ones(n)  # [N] inscribed n-gon
        tilt, wu, wl = ca.SX.sym("tilt", 6), ca.SX.sym("wu", 6), ca.SX.sym("wl", 6)
        self._wrench_fun = ca.Function("omav_wrench", [tilt, wu, wl], [self.symbolic_wrench(tilt, wu, wl)])

    def __repr__(self) -> str:
        return f"Omav(mass={self.params.mass} kg, units=6, unit thrust max={self.params.unit_thrust_max:.1f} N)"

    @classmethod
    def from_yaml(cls, path: str | os.PathLike[str] | None = None) -> Omav:
        return cls(OmavParams.from_yaml(path))

    # ------------------------------------------------------------------ forces ↔ actuators
    def actuators(self, forces: Any) -> tuple[np.ndarray, np.ndarray]:
        """Tilt angles [rad] and rotor speeds [rad/s] from (6, 2) unit forces (lateral, vertical)."""
        f = np.asarray(forces, dtype=float).reshape(6, 2)
        tilt = np.arctan2(f[:, 0], f[:, 1])
        speed = np.sqrt(np.hypot(f[:, 0], f[:, 1]) / (2.0 * self.params.k_f))
        return tilt, speed

    def symbolic_wrench(self, tilt: Any, speed_upper: Any, speed_lower: Any) -> Any:
        """Body wrench [N, N m] of actuator states as a CasADi expression (6-vectors in, 6-vector out):
        thrust k_f ω² per rotor along d_k(α_k), arm moments, and each pair's net drag torque."""
        p = self.params
        f, t = ca.SX.zeros(3), ca.SX.zeros(3)
        for k in range(6):
            Tu, Tl = p.k_f * speed_upper[k] ** 2, p.k_f * speed_lower[k] ** 2
            d = ca.cos(tilt[k]) * ca.DM([0.0, 0.0, 1.0]) + ca.sin(tilt[k]) * ca.DM(self.e_t[k])
            F = (Tu + Tl) * d
            f += F
            t += ca.cross(ca.DM(self.positions[k]), F) - p.spin[k] * (p.moment_const[0] * Tu - p.moment_const[1] * Tl) * d
        return ca.vertcat(f, t)

    def wrench(self, tilt: Any, speed_upper: Any, speed_lower: Any | None = None) -> np.ndarray:
        """Body wrench [N, N m] of actuator states (forward model; the rotors of a pair may differ)."""
        wl = speed_upper if speed_lower is None else speed_lower
        args = [np.asarray(v, dtype=float) for v in (tilt, speed_upper, wl)]
        if any(a.shape != (6,) or not np.all(np.isfinite(a)) for a in args):
            raise InputError("tilt and rotor speeds must be finite (6,) arrays")
        return np.asarray(self._wrench_fun(*args)).ravel()

    def allocation_from_forces(self, x: np.ndarray, w: np.ndarray, status: str, method: str,
                               tilt_prev: np.ndarray | None = None) -> Allocation:
        """Set-points for unit forces x (12,) [N] meant to realise the wrench w; an idle unit keeps
        ``tilt_prev`` [rad] (or 0)."""
        f = x.reshape(6, 2)
        lat, vert = f[:, 0], f[:, 1]
        thrust = np.hypot(lat, vert)  # [N] per unit; the tilts and speeds of :meth:`actuators`
        tilt, speed = np.arctan2(lat, vert), np.sqrt(thrust / (2.0 * self.params.k_f))
        idle = thrust < 1e-6 * self.params.unit_thrust_max
        if idle.any():
            tilt[idle] = 0.0 if tilt_prev is None else tilt_prev[idle]  # no thrust: the tilt is free, keep it
        real = np.dot(self.A, x)  # `@`'s BLAS call without the ufunc dispatch
        r = real - w
        return Allocation(f, tilt, speed, real, math.sqrt(r.dot(r)), status, method)  # ‖r‖ as numpy.linalg.norm

    def _unit_limits_ok(self, x: np.ndarray, tol: float = 1e-9) -> bool:
        T = np.hypot(x[0::2], x[1::2])
        return bool(np.all(T <= self.params.unit_thrust_max * (1.0 + tol)))

    # ------------------------------------------------------------------ allocation
    def allocate_pinv(self, wrench: Any) -> Allocation:
        """Minimum-norm unit forces f = A⁺ w; ``saturated`` if a unit would exceed its thrust limit."""
        w = check_wrench(wrench)
        x = self.A_pinv @ w
        ok = self._unit_limits_ok(x)
        if not ok:  # scale to the limit: the direction of w is kept, its size is not
            T = np.hypot(x[0::2], x[1::2]).max()
            x = x * (self.params.unit_thrust_max / T)
        return self.allocation_from_forces(x, w, "exact" if ok else "saturated", "pinv")

    # ------------------------------------------------------------------ omnidirectionality (Sec. II-A.1)
    def hover_wrench(self, gravity_body: Any, mass: float, com: Any) -> np.ndarray:
        """Wrench [N, N m] that holds a body of ``mass`` [kg] with CoM ``com`` [m] (F_B) against
        gravity ``gravity_body`` [m/s²] expressed in F_B."""
        f = -mass * np.asarray(gravity_body, dtype=float)
        return np.concatenate([f, np.cross(np.asarray(com, dtype=float), f)])

    def hover_utilisation(self, mass: float, com: Any, n: int = 400, gravity: float = 9.81) -> tuple[float, np.ndarray]:
        """Worst unit thrust / limit over n gravity directions (a Fibonacci sphere) when hovering in
        every orientation with CoM ``com``; < 1 means omnidirectional. Returns (worst, its direction)."""
        k = np.arange(n) + 0.5
        phi = np.arccos(1.0 - 2.0 * k / n)
        th = math.pi * (1.0 + 5 ** 0.5) * k
        dirs = np.column_stack([np.cos(th) * np.sin(phi), np.sin(th) * np.sin(phi), np.cos(phi)])
        worst, wdir = -1.0, dirs[0]
        for d in dirs:
            x = self.A_pinv @ self.hover_wrench(gravity * d, mass, com)
            u = float(np.hypot(x[0::2], x[1::2]).max() / self.params.unit_thrust_max)
            if u > worst:
                worst, wdir = u, d
        return worst, wdir
