"""The simulated aerial manipulator (System A truth): tilt-rotor base + delta arm, fully coupled.

Generalized accelerations [a_B (base origin, in F_B), ω̇_B, q̈_D] solve the 9-DoF Newton–Euler
balance of the whole machine each RK4 stage:

* base (vehicle + rigid delta base, CoM c off the F_B origin):
  m (s + ω̇×c + ω×(ω×c)) = f_act + δ_f + f_ext,   I_o ω̇ + ω×I_o ω + m c×s = τ_act + δ_τ + τ_ext,
  with s = a_B − R_Bᵀ g the specific force and δ the *complete* arm model's coupling wrench (Eq. 9);
* servos: J_m q̈ + τ_D = τ_motor − b q̇, τ_D the torques the arm bodies demand.

Actuators: each rotor a first-order lag to its clipped speed command; each tilt unit a first-order,
rate-limited servo; each delta servo an internal PID with the XM430 torque–speed envelope
(:mod:`qpsoft.sim.servo`). The vehicle's imperfections (:mod:`qpsoft.sim.imperfections`: wind and
Dryden gusts, estimate latency and IMU drift, thrust-coefficient scatter, rotor vibration at the IMU,
tilt backlash) are on in :meth:`AerialPlant.from_yaml` and off in the bare constructor. Gyroscopic and reaction effects of the rotors and tilt units on the
airframe are not modelled, nor the servo rotors' own reaction (J_rotor·N ≈ 4e-6 kg m² per servo).
The whole step is one CasADi function (compiled to C when a compiler is
available, cached on disk), so one step costs tens of microseconds.

The plant follows :class:`qpsoft.interface.Plant`: :meth:`AerialPlant.command` takes an
:class:`~qpsoft.interface.AerialCommand`, :meth:`~AerialPlant.advance` integrates (optionally under an
external force), :meth:`~AerialPlant.measure` draws the noisy estimate from the plant's own
generator and :meth:`~AerialPlant.truth` gives the true state.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from .. import lie
from ..compiled import compile_function
from ..errors import InputError, UnreachableError
from ..interface import AerialCommand, AerialMeasurement, AerialTruth, check_duration
from ..params import ModelReader, model_path
from ..robots.aerial_dynamics import ArmDynamics, pack_state
from ..robots.omav import Omav
from .estimator import DelayLine, FrameVibration, ImuBias
from .imperfections import Imperfections
from .servo import ServoParams, servo_torque
from .turbulence import DrydenTurbulence

MODEL_FILE = "delta_omav.yaml"
MAX_ADVANCE_S = 3600.0  # [s] longest advance(): 1.44 M steps at 400 Hz; longer runs are a loop of calls

# state layout (TILT: servo horn angles; TILT_OUT: the tilt units' output angles behind the backlash)
P, QUAT, V, W, Q, QD, INT, WU, WL, TILT, TILT_OUT = (slice(0, 3), slice(3, 7), slice(7, 10), slice(10, 13), slice(13, 16),
                                                     slice(16, 19), slice(19, 22), slice(22, 28), slice(28, 34),
                                                     slice(34, 40), slice(40, 46))
NX = 46
# input layout: q_ref, upper / lower rotor speed commands, tilt refs, world force, body torque, gravity,
# per-rotor thrust-coefficient factors (upper, lower), tilt backlash dead band [rad]
U_QREF, U_WU, U_WL, U_TILT, U_F, U_TAU, U_G, U_KF, U_BL = (slice(0, 3), slice(3, 9), slice(9, 15), slice(15, 21),
                                                           slice(21, 24), slice(24, 27), slice(27, 28), slice(28, 40),
                                                           slice(40, 41))
NU = 41


def _state_part(part: slice, doc: str) -> property:
    """A read-only property returning a copy of one part of the plant state ``x``."""
    return property(lambda plant: plant.x[part].copy(), doc=doc)


@dataclass(frozen=True)
class SensorNoise:
    """Standard deviations of the estimate (SI)."""

    position: float = 0.0
    attitude: float = 0.0
    velocity: float = 0.0
    gyro: float = 0.0
    accel: float = 0.0
    servo: float = 0.0
    servo_velocity: float = 0.0

    @classmethod
    def from_yaml(cls, path: str | os.PathLike[str] | None = None) -> SensorNoise:
        m = ModelReader(model_path(MODEL_FILE) if path is None else path)
        # the largest standard deviation a usable sensor of each kind has (SI; a unit slip falls outside)
        return cls(*(m.scalar(f"sensing.{k}", lo=0.0, hi=hi) for k, hi in (
            ("position_noise_m", 0.1), ("attitude_noise_rad", 0.5), ("velocity_noise_m_s", 1.0),
            ("gyro_noise_rad_s", 1.0), ("accel_noise_m_s2", 10.0), ("servo_position_noise_rad", 0.5),
            ("servo_velocity_noise_rad_s", 5.0))))


class AerialPlant:
    """Tilt-rotor hexacopter with the delta arm: the simulated truth for System A.

    Args:
        arm: the arm's dynamics (the ``complete`` body set is the truth).
        omav: the base (geometry, rotor and tilt constants, inertia).
        servo: delta servo constants.
        delta_base_kg: mass of the delta's mounting base, rigid on the airframe at B_p_D.
        dt: step [s] (default 1/400 s).
        noise: standard deviations of :meth:`measure`.
        rng: the generator every measurement noise sample comes from (default: seed 0);
            :meth:`reset` can replace it for a fresh seeded trial (and reseeds the gusts and drift from it).
        imperfections: the vehicle's imperfections (default: none).
        compiled: generate C and compile the step (falls back to the interpreter without a compiler).
        gravity: [m/s²].
    """

    def __init__(self, arm: ArmDynamics, omav: Omav, servo: ServoParams, delta_base_kg: float, dt: float = 1 / 400,
                 noise: SensorNoise | None = None, compiled: bool = True, gravity: float = 9.81,
                 rng: np.random.Generator | None = None, imperfections: Imperfections | None = None) -> None:
        if not dt > 0:
            raise InputError(f"dt must be > 0, got {dt}")
        self.arm, self.omav, self.servo, self.dt, self.gravity = arm, omav, servo, float(dt), float(gravity)
        self.noise = noise or SensorNoise()
        self.rng = rng if rng is not None else np.random.default_rng(0)
        op = omav.params
        m_db = float(delta_base_kg)
        p_D = arm.mount.p_D
        self.base_mass = op.mass + m_db
        self.base_com = m_db * p_D / self.base_mass  # [m] in F_B
        self.base_inertia = op.inertia + m_db * ((p_D @ p_D) * np.eye(3) - np.outer(p_D, p_D))  # about F_B origin
        self._build()
        self.rhs_fun, self.step_fun, self.acc_fun, self.momentum_fun = self._funs
        if compiled:
            self.step_fun, self.compiled = compile_function(self.step_fun)
        else:
            self.compiled = False
        self.t = 0.0
        self.x = np.zeros(NX)
        self.x[QUAT] = [1.0, 0.0, 0.0, 0.0]
        self._u = np.zeros(NU)
        self._u[U_G] = self.gravity
        self._setup_imperfections(imperfections or Imperfections.none())
        self._cmd = AerialCommand(np.zeros(3), np.zeros(6), np.zeros(6))

    def __repr__(self) -> str:
        return (f"AerialPlant(dt={self.dt} s, base {self.base_mass:.3f} kg, arm {self.arm.moving_mass():.3f} kg "
                f"[{self.arm.model}], compiled={self.compiled})")

    @classmethod
    def from_yaml(cls, path: str | os.PathLike[str] | None = None, **kwargs: Any) -> AerialPlant:
        m = ModelReader(model_path(MODEL_FILE) if path is None else path)
        kwargs.setdefault("dt", 1.0 / m.scalar("control.plant_rate_hz", lo=10.0, hi=1e5))
        kwargs.setdefault("noise", SensorNoise.from_yaml(path))
        kwargs.setdefault("gravity", m.scalar("environment.gravity_m_s2", lo=0.0, hi=30.0))
        kwargs.setdefault("imperfections", Imperfections.from_yaml(path))
        return cls(ArmDynamics.from_yaml("complete", path), Omav.from_yaml(path), ServoParams.from_yaml(path),
                   m.scalar("masses.delta_base_kg", lo=0.0, hi=10.0), **kwargs)

    def _setup_imperfections(self, imp: Imperfections) -> None:
        """Fix the vehicle's draws (thrust scatter, vibration) and build the gust and estimate models."""
        self.imperfections = imp
        self.thrust_scale = imp.thrust_scale()
        self._u[U_KF] = self.thrust_scale
        self._u[U_BL] = imp.backlash
        self.turbulence = None if imp.turbulence is None else DrydenTurbulence(imp.turbulence, self.dt)
        hover = math.sqrt(self.total_mass() * self.gravity / (12.0 * self.omav.params.k_f)) if self.gravity > 0 else 1.0
        self.vibration = FrameVibration(imp.vibration_accel, imp.vibration_gyro, hover, imp.vibration_rng())
        self.imu_bias = ImuBias(imp.drift)
        self._lag = imp.latency.steps(self.dt)
        self._history = DelayLine(max(self._lag))
        self._history.clear((self.x.copy(), self._u.copy()))
        self.f_air = np.zeros(3)

    def total_mass(self) -> float:
        """Mass of the whole machine [kg]: base, delta mounting base and the arm's moving bodies."""
        return self.base_mass + self.arm.moving_mass()

    # ------------------------------------------------------------------ symbolic model
    def _build(self) -> None:
        op, sv = self.omav.params, self.servo
        x, u = ca.SX.sym("x", NX), ca.SX.sym("u", NU)
        R = lie.ca_quat_to_rot(x[QUAT])
        w, q, qd = x[W], x[Q], x[QD]
        g_B = ca.mtimes(R.T, ca.vertcat(0, 0, -u[U_G]))
        # actuator wrench (forward model of the tilt units, Sec. IV-A)
        tilt, wu, wl = x[TILT], x[WU], x[WL]
        tilt_out = _play(tilt, x[TILT_OUT], 0.5 * u[U_BL])
        # thrust k_f,i ω² = k_f (√s_i ω)²: the scatter factor s_i enters as a speed factor √s_i
        kf = ca.sqrt(u[U_KF])
        w_act = self.omav.symbolic_wrench(tilt_out, wu * kf[0:6], wl * kf[6:12])
        f_act, t_act = w_act[0:3], w_act[3:6]
        tau_m, dint = servo_torque(sv, u[U_QREF], q, qd, x[INT])
        # 9-DoF balance, affine in the accelerations
        acc = ca.SX.sym("acc", 9)
        aB, dw, qdd = acc[0:3], acc[3:6], acc[6:9]
        s = aB - g_B
        dl, tau_D = self.arm.symbolic(ca.vertcat(s, w, dw, q, qd, qdd))
        m, c, I = self.base_mass, ca.DM(self.base_com), ca.DM(self.base_inertia)
        f_ext_B = ca.mtimes(R.T, u[U_F])
        res = ca.vertcat(
            m * (s + ca.cross(dw, c) + ca.cross(w, ca.cross(w, c))) - f_act - dl[0:3] - f_ext_B,
            ca.mtimes(I, dw) + ca.cross(w, ca.mtimes(I, w)) + m * ca.cross(c, s) - t_act - dl[3:6] - u[U_TAU],
            sv.rotor_inertia * qdd + tau_D + sv.viscous * qd - tau_m)
        M = ca.jacobian(res, acc)
        h = ca.substitute(res, acc, ca.SX.zeros(9))
        sol = -ca.solve(M, h)
        aB, dw, qdd = sol[0:3], sol[3:6], sol[6:9]
        qt = x[QUAT]
        dquat = 0.5 * lie.ca_quat_multiply(qt, [0, w[0], w[1], w[2]])  # q̇ = ½ q ⊗ (0, ω)
        clip = lambda v: ca.fmin(op.rotor_speed_max, ca.fmax(0.0, v))
        dtilt = ca.fmin(op.tilt_rate_max, ca.fmax(-op.tilt_rate_max, (u[U_TILT] - tilt) / op.tilt_tau))
        xdot = ca.vertcat(x[V], dquat, ca.mtimes(R, aB), dw, qd, qdd, dint,
                          (clip(u[U_WU]) - wu) / op.motor_tau[0], (clip(u[U_WL]) - wl) / op.motor_tau[1], dtilt,
                          ca.SX.zeros(6))
        rhs = ca.Function("aerial_rhs", [x, u], [xdot])
        # RK4 in one function of z = [x; u; dt]
        z = ca.MX.sym("z", NX + NU + 1)
        xm, um, dt = z[:NX], z[NX:NX + NU], z[NX + NU]
        k1 = rhs(xm, um)
        k2 = rhs(xm + 0.5 * dt * k1, um)
        k3 = rhs(xm + 0.5 * dt * k2, um)
        k4 = rhs(xm + dt * k3, um)
        xn = xm + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        qn = xn[QUAT] / ca.norm_2(xn[QUAT])
        out = _play(xn[TILT], xm[TILT_OUT], 0.5 * um[U_BL])
        xn = ca.vertcat(xn[0:3], qn, xn[7:TILT_OUT.start], out)
        step = ca.Function("aerial_step", [z], [xn])
        accf = ca.Function("aerial_acc", [x, u], [ca.vertcat(aB, dw, qdd, aB - g_B)])
        # total momentum of the machine in F_W (linear; angular about the world origin)
        p_W, v_W = x[P], x[V]
        kin = self.arm.kinematics_fun(ca.vertcat(ca.SX.zeros(9), q, qd, ca.SX.zeros(3)))
        rc = p_W + ca.mtimes(R, c)
        vc = v_W + ca.mtimes(R, ca.cross(w, c))
        I_c = I - m * (ca.dot(c, c) * ca.DM.eye(3) - ca.mtimes(c, c.T))
        Pm = m * vc
        L = ca.cross(rc, m * vc) + ca.mtimes([R, I_c, w])
        for k, body in enumerate(self.arm.bodies):
            o, do, Rk, wr = kin[0:3, k], kin[3:6, k], ca.reshape(kin[9:18, k], 3, 3), kin[18:21, k]
            cb = ca.mtimes(Rk, ca.DM(body.com))
            r, dr = o + cb, do + ca.cross(wr, cb)
            vk = v_W + ca.mtimes(R, ca.cross(w, r) + dr)
            Ik = ca.mtimes([Rk, ca.DM(body.inertia), Rk.T])
            Pm += body.mass * vk
            L += ca.cross(p_W + ca.mtimes(R, r), body.mass * vk) + ca.mtimes([R, Ik, w + wr])
        mom = ca.Function("aerial_momentum", [x], [ca.vertcat(Pm, L)])
        self._funs = (rhs, step, accf, mom)

    # ------------------------------------------------------------------ state
    p = _state_part(P, "Base position in F_W [m].")
    v = _state_part(V, "Base velocity in F_W [m/s].")
    omega = _state_part(W, "Base body rate in F_B [rad/s].")
    q = _state_part(Q, "Servo angles [rad].")
    qd = _state_part(QD, "Servo rates [rad/s].")
    tilt = _state_part(TILT, "Tilt angles [rad].")

    @property
    def R(self) -> np.ndarray:
        """Base attitude W_R_B."""
        return lie.quat_to_rot(self.x[QUAT])

    @property
    def rotor_speed(self) -> np.ndarray:
        """(6, 2) upper and lower rotor speeds [rad/s]."""
        return np.column_stack([self.x[WU], self.x[WL]])

    def ee_position(self) -> np.ndarray:
        """World end-effector point [m] (Eq. 3)."""
        return self.arm.mount.ee_position(self.arm.delta, self.p, self.R, self.q)

    def momentum(self) -> tuple[np.ndarray, np.ndarray]:
        """Total linear momentum [kg m/s] and angular momentum about the world origin [kg m²/s], in F_W."""
        h = np.asarray(self.momentum_fun(self.x)).ravel()
        return h[:3], h[3:]

    def static_loads(self, R: Any, q: Any) -> tuple[np.ndarray, np.ndarray]:
        """At rest in attitude R with the arm at q: body wrench the rotors must give, and servo torques."""
        R = np.asarray(R, dtype=float)
        g_B = R.T @ [0.0, 0.0, -self.gravity]
        d, tau = self.arm.wrench(-g_B, np.zeros(3), np.zeros(3), q, np.zeros(3), np.zeros(3))
        f = -self.base_mass * g_B - d[:3]
        t = -self.base_mass * np.cross(self.base_com, g_B) - d[3:]
        return np.concatenate([f, t]), tau

    def reset(self, p: Any, R: Any, q: Any, v: Any | None = None, omega: Any | None = None,
              hover: bool = True, rng: np.random.Generator | None = None) -> AerialCommand:
        """Place the machine at rest (or with the given twist), apply the command that holds it and
        return that command.

        With ``hover`` the rotors and tilts start at the allocation of the static load and the servo
        integrators at the gravity torques, so the open-loop hover command is an equilibrium.
        ``rng`` replaces the measurement-noise generator (a fresh seeded trial on the same plant) and
        seeds a fresh gust realisation and IMU drift from it; the vehicle's own draws stay.
        """
        R = lie.as_rotation(R)
        q = np.asarray(q, dtype=float)
        self.arm.delta.fk(q)  # validates q
        if rng is not None:
            self.rng = rng
        self.t = 0.0
        self.x = np.zeros(NX)
        self.x[P] = np.asarray(p, dtype=float)
        self.x[QUAT] = lie.rot_to_quat(R)
        self.x[V] = np.zeros(3) if v is None else np.asarray(v, dtype=float)
        self.x[W] = np.zeros(3) if omega is None else np.asarray(omega, dtype=float)
        self.x[Q] = q
        cmd = AerialCommand(q.copy(), np.zeros(6), np.zeros(6))
        if hover:
            wrench, tau = self.static_loads(R, q)
            alloc = self.omav.allocate_pinv(wrench)
            if alloc.saturated:
                raise UnreachableError(f"the rotors cannot hold this attitude and arm pose (needs {wrench.round(2)})")
            self.x[INT] = tau / self.servo.ki if self.servo.ki > 0 else 0.0
            self.x[WU] = self.x[WL] = alloc.rotor_speed
            self.x[TILT] = self.x[TILT_OUT] = alloc.tilt
            cmd = AerialCommand(q.copy(), alloc.rotor_speed.copy(), alloc.tilt.copy())
        self.command(cmd)
        if self.turbulence is not None:
            self.turbulence.reset(np.random.default_rng(self.rng.integers(2 ** 63)))
        self.vibration.reset()
        self.imu_bias.reset()
        self._history.clear((self.x.copy(), self._u.copy()))
        return cmd

    # ------------------------------------------------------------------ interface
    def command(self, cmd: AerialCommand) -> None:
        """Set the actuator commands; InputError (and no effect) on a wrong shape or a non-finite entry.
        Rotor commands are clipped to [0, ω_max] by the motors themselves."""
        self._pack_command(self._u, cmd)
        self._cmd = cmd

    def advance(self, duration_s: float, f_ext: Any | None = None, tau_ext: Any | None = None) -> None:
        """Integrate ``duration_s`` [s] (a multiple of :attr:`dt`) under the current command, an
        external force f_ext [N] (F_W, at the F_B origin) and torque tau_ext [N m] (F_B); at most
        :data:`MAX_ADVANCE_S` per call. :attr:`t` moves with every step (an interrupt leaves it at the state's time)."""
        d = check_duration(duration_s)
        if d > MAX_ADVANCE_S:
            raise InputError(f"duration {d:g} s exceeds the {MAX_ADVANCE_S:g} s one advance() may cover; "
                             "advance in shorter calls")
        n = round(d / self.dt)
        if abs(n * self.dt - d) > 1e-9:
            raise InputError(f"duration {d} s must be a multiple of the plant step {self.dt} s")
        u = self._u
        f = np.zeros(3) if f_ext is None else _external(f_ext, "f_ext")
        u[U_TAU] = 0.0 if tau_ext is None else _external(tau_ext, "tau_ext")
        for _ in range(n):
            if self.turbulence is not None:
                self.f_air = self.turbulence.drag_force(self.turbulence.wind(self.turbulence.step()), self.x[V])
            u[U_F] = f + self.f_air
            z = np.concatenate([self.x, u, [self.dt]])
            self.x = np.asarray(self.step_fun(z)).ravel()
            self.t += self.dt
            self.vibration.advance(np.concatenate([self.x[WU], self.x[WL]]), self.dt)
            self.imu_bias.advance(self.dt, self.rng)
            self._history.push((self.x.copy(), u.copy()))

    def measure(self) -> AerialMeasurement:
        """The state estimate at :attr:`t`: each channel the truth of its latency ago plus the configured
        noise; the IMU reads the specific force at the F_B origin (under the command and the external and
        air forces of that step) plus its drifting bias and the rotors' vibration."""
        n, rng = self.noise, self.rng
        k_pose, k_imu, k_servo = self._lag
        xp, _ = self._history.ago(k_pose)
        xi, ui = self._history.ago(k_imu)
        xs, _ = self._history.ago(k_servo)
        sf = np.asarray(self.acc_fun(xi, ui)).ravel()[9:12]
        vib_a, vib_g = self.vibration.readings(np.concatenate([self.x[WU], self.x[WL]]))
        return AerialMeasurement(
            t=self.t,
            p=xp[P] + rng.normal(0.0, n.position, 3),
            R=lie.quat_to_rot(xp[QUAT]) @ lie.exp_so3(rng.normal(0.0, n.attitude, 3)),
            v=xp[V] + rng.normal(0.0, n.velocity, 3),
            gyro=xi[W] + self.imu_bias.gyro + vib_g + rng.normal(0.0, n.gyro, 3),
            accel=sf + self.imu_bias.accel + vib_a + rng.normal(0.0, n.accel, 3),
            q=xs[Q] + rng.normal(0.0, n.servo, 3),
            qd=xs[QD] + rng.normal(0.0, n.servo_velocity, 3),
        )

    def truth(self) -> AerialTruth:
        """The true state at the current time."""
        R = self.R
        return AerialTruth(t=self.t, p=self.p, R=R, v=self.v, omega=self.omega, q=self.q, qd=self.qd,
                           tilt=self.tilt, rotor_speed=self.rotor_speed,
                           p_E=self.arm.mount.ee_position(self.arm.delta, self.p, R, self.q))

    # ------------------------------------------------------------------ internals
    @staticmethod
    def _pack_command(u: np.ndarray, cmd: AerialCommand) -> None:
        qr = np.asarray(cmd.q_ref, dtype=float)
        ws = np.asarray(cmd.rotor_speed, dtype=float)
        tl = np.asarray(cmd.tilt, dtype=float)
        if qr.shape != (3,) or tl.shape != (6,) or ws.shape not in ((6,), (6, 2)):
            raise InputError(f"command shapes: q_ref (3,), tilt (6,), rotor_speed (6,) or (6, 2); got "
                             f"{qr.shape}, {tl.shape}, {ws.shape}")
        if not (np.all(np.isfinite(qr)) and np.all(np.isfinite(ws)) and np.all(np.isfinite(tl))):
            raise InputError("command contains NaN or inf")
        u[U_QREF] = qr
        if ws.ndim == 1:
            u[U_WU] = u[U_WL] = ws
        else:
            u[U_WU], u[U_WL] = ws[:, 0], ws[:, 1]
        u[U_TILT] = tl

    def set_gravity(self, gravity: float) -> None:
        """Change gravity [m/s²] (0 for free-floating tests)."""
        self.gravity = float(gravity)
        self._u[U_G] = self.gravity

    def accelerations(self, cmd: AerialCommand | None = None) -> dict[str, np.ndarray]:
        """Base (F_B) and servo accelerations and the specific force at the current state under ``cmd``
        (default: the current command), without external loads."""
        u = self._u.copy()
        u[U_F] = u[U_TAU] = 0.0
        if cmd is not None:
            self._pack_command(u, cmd)
        a = np.asarray(self.acc_fun(self.x, u)).ravel()
        return {"a_B": a[0:3], "domega": a[3:6], "qdd": a[6:9], "specific_force": a[9:12]}


def _play(horn: Any, out: Any, half_band: Any) -> Any:
    """Backlash (play operator): the output follows the horn only once it is more than the half dead
    band away, staying where it was inside the band."""
    return ca.fmin(horn + half_band, ca.fmax(horn - half_band, out))


def _external(value: Any, name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise InputError(f"{name} must be a finite (3,) vector, got {value!r}")
    return arr


def pack_arm_state(plant: AerialPlant, cmd: AerialCommand | None = None) -> np.ndarray:
    """The 18-vector ``[s, ω, ω̇, q, q̇, q̈]`` of the plant's current motion under ``cmd`` (default: the
    current command), for the arm models."""
    a = plant.accelerations(cmd)
    return pack_state(a["specific_force"], plant.omega, a["domega"], plant.q, plant.qd, a["qdd"])
