"""Floating-base dynamics of the delta arm: the coupling wrench δ(q̈, q̇, q) of Eq. (9) (seed 001, II-B).

The arm is a set of rigid bodies whose pose in the base frame F_B is a function of the servo angles
q_D alone (the passive joints follow from the loop closure). Their velocities and accelerations
come from forward-mode differentiation of those poses, and the projected Newton–Euler method gives

* the wrench the arm exerts on the base, about the F_B origin, in F_B coordinates:
  δ = −Σ_k [F_k; r_k × F_k + N_k], with F_k = m_k (a_k − g) and N_k = I_k Ω̇_k + Ω_k × I_k Ω_k;
* the servo torques τ_D = Σ_k J_kᵀ [F_k; N_k] (virtual work along q̇_D).

Two body sets (Sec. II-B):

* ``complete``: proximal links, elbow blocks (turning about the proximal link axis so that the
  parallelogram plane follows the distal link), distal rod pairs (hinged on the elbow block),
  wrist blocks (turning about the platform's radial axis), platform;
* ``simplified``: elbows lumped rigidly into the proximal links, wrists into the platform, distal
  links massless: no passive joint motion is computed.

δ depends on the base motion only through its specific force s = R_Bᵀ(a_B − g) (what an
accelerometer at the F_B origin reads), its body rate ω and ω̇, so every function takes
``[s, ω, ω̇, q, q̇, q̈]`` packed into one 18-vector. Built once as CasADi functions.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from ..compiled import BACKEND_COMPILED, FastFunction
from ..errors import InputError
from ..lie import ca_rot_y, ca_rot_z, ca_vee
from ..params import ModelReader, model_path
from .delta import GAMMA, MODEL_FILE, Delta, DeltaMount

MODELS = ("complete", "simplified")


@dataclass(frozen=True)
class Body:
    """A rigid body: mass [kg], CoM in its own frame [m], inertia about the CoM in its frame [kg m²]."""

    name: str
    mass: float
    com: np.ndarray = field(default_factory=lambda: np.zeros(3))
    inertia: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))

    def merged(self, other: Body, at: np.ndarray, name: str | None = None) -> Body:
        """This body with ``other`` rigidly attached, ``other``'s frame origin at ``at`` (same axes)."""
        m = self.mass + other.mass
        c_o = np.asarray(at, dtype=float) + other.com
        c = (self.mass * self.com + other.mass * c_o) / m

        def shift(mass: float, r: np.ndarray) -> np.ndarray:  # parallel-axis theorem
            return mass * ((r @ r) * np.eye(3) - np.outer(r, r))

        inertia = self.inertia + shift(self.mass, self.com - c) + other.inertia + shift(other.mass, c_o - c)
        return Body(name or self.name, m, c, inertia)


@dataclass(frozen=True)
class ArmInertia:
    """Mass properties of the moving delta bodies (from the ``masses`` section of the model file)."""

    proximal: Body
    elbow: Body
    distal: Body
    wrist: Body
    platform: Body
    delta_base_kg: float

    @classmethod
    def from_yaml(cls, delta: Delta, path: str | os.PathLike[str] | None = None) -> ArmInertia:
        m = ModelReader(model_path(MODEL_FILE) if path is None else path)
        # masses ≤ 2 kg per link and sizes ≤ 0.5 m: a value in grams or millimetres falls outside
        kg, size = {"lo": 0.0, "hi": 2.0}, {"positive": True, "hi": 0.5}
        mp = m.scalar("masses.proximal_kg", positive=True, hi=2.0)
        w = m.scalar("masses.proximal_width_m", **size)
        fc = m.scalar("masses.proximal_com_fraction", lo=0.0, hi=1.0)
        lp = delta.l_P
        proximal = Body("proximal", mp, np.array([fc * lp, 0.0, 0.0]),
                        np.diag([mp * w * w / 6.0, mp * (lp * lp + w * w) / 12.0, mp * (lp * lp + w * w) / 12.0]))
        rh, hoff = m.scalar("masses.hinge_radius_m", **size), m.scalar("masses.hinge_com_offset_m", lo=0.0, hi=0.5)
        me, mw = m.scalar("masses.elbow_kg", **kg), m.scalar("masses.wrist_kg", **kg)
        elbow = Body("elbow", me, np.array([0.0, 0.0, hoff]), 0.4 * me * rh * rh * np.eye(3))
        wrist = Body("wrist", mw, np.array([0.0, 0.0, hoff]), 0.4 * mw * rh * rh * np.eye(3))
        md, s = m.scalar("masses.distal_kg", **kg), m.scalar("delta.rod_spacing_m", lo=0.0, hi=0.5)
        ld = delta.l_D
        distal = Body("distal", md, np.zeros(3),  # two thin rods of md/2, ±s/2 along the frame's y axis
                      np.diag([md * s * s / 4.0, md * ld * ld / 12.0, md * ld * ld / 12.0 + md * s * s / 4.0]))
        mt = m.scalar("masses.platform_kg", positive=True, hi=2.0)
        rt, ht = m.scalar("masses.platform_radius_m", **size), m.scalar("masses.platform_thickness_m", **size)
        platform = Body("platform", mt, np.zeros(3),
                        np.diag([mt * (3 * rt * rt + ht * ht) / 12.0, mt * (3 * rt * rt + ht * ht) / 12.0, 0.5 * mt * rt * rt]))
        return cls(proximal, elbow, distal, wrist, platform, m.scalar("masses.delta_base_kg", lo=0.0, hi=10.0))

    def moving_mass(self, model: str = "complete") -> float:
        """Total moving mass [kg] of a body set."""
        k = 3 * (self.proximal.mass + self.elbow.mass + self.wrist.mass) + self.platform.mass
        return k + (3 * self.distal.mass if model == "complete" else 0.0)


def _unit(v: Any) -> Any:
    return v / ca.sqrt(ca.dot(v, v))


def _frame(e1: Any, e2: Any) -> Any:
    return ca.horzcat(e1, e2, ca.cross(e1, e2))


def _symbolic_bodies(delta: Delta, inertia: ArmInertia, model: str, q: Any, p: Any) -> list[tuple[Body, Any, Any]]:
    """(body, frame origin, frame rotation) in F_D as SX functions of q and the EE point p, for one body set."""
    out: list[tuple[Body, Any, Any]] = []
    plat = inertia.platform
    for i, g in enumerate(GAMMA):
        Rz = ca_rot_z(g)
        e = Rz[:, 0]
        R_prox = ca.mtimes(Rz, ca_rot_y(-q[i]))  # positive q_i swings the link away from the base
        shoulder = delta.r_B * e
        u = R_prox[:, 0]
        elbow_pt = shoulder + delta.l_P * u
        wrist_pt = p + delta.r_T * e
        if model == "simplified":
            prox = inertia.proximal.merged(Body("elbow", inertia.elbow.mass, np.zeros(3), inertia.elbow.inertia),
                                           np.array([delta.l_P, 0.0, 0.0]), name=f"proximal{i + 1}")
            out.append((prox, shoulder, R_prox))
            plat = plat.merged(Body("wrist", inertia.wrist.mass, np.zeros(3), inertia.wrist.inertia),
                               delta.r_T * np.array([math.cos(g), math.sin(g), 0.0]))
            continue
        n = (wrist_pt - elbow_pt) / delta.l_D
        b = _unit(ca.cross(u, n))  # parallelogram hinge axis: ⊥ proximal link and ⊥ distal link
        b_w = _unit(ca.cross(e, n))
        out.append((Body(f"proximal{i + 1}", inertia.proximal.mass, inertia.proximal.com, inertia.proximal.inertia),
                    shoulder, R_prox))
        out.append((Body(f"elbow{i + 1}", inertia.elbow.mass, inertia.elbow.com, inertia.elbow.inertia),
                    elbow_pt, _frame(u, b)))
        out.append((Body(f"distal{i + 1}", inertia.distal.mass, inertia.distal.com, inertia.distal.inertia),
                    0.5 * (elbow_pt + wrist_pt), _frame(n, b)))
        out.append((Body(f"wrist{i + 1}", inertia.wrist.mass, inertia.wrist.com, inertia.wrist.inertia),
                    wrist_pt, _frame(e, b_w)))
    out.append((Body("platform", plat.mass, plat.com, plat.inertia), p, ca.SX.eye(3)))
    return out


class ArmDynamics:
    """Coupling wrench and servo torques of one body set, as CasADi functions built once.

    Args:
        delta: the arm's kinematics.
        mount: F_D in F_B (Sec. II: hanging below the base, π about x).
        inertia: the moving bodies' mass properties.
        model: ``"complete"`` or ``"simplified"``.
        compiled: compile the numeric wrench function through :func:`qpsoft.compiled.compile_function`;
            without a working C compiler, or with ``QPSOFT_COMPILE=0``, the interpreted function is
            kept (``self.compiled`` says which).
    """

    def __init__(self, delta: Delta, mount: DeltaMount, inertia: ArmInertia, model: str = "complete",
                 compiled: bool = False) -> None:
        if model not in MODELS:
            raise InputError(f"unknown arm model '{model}'; choose one of {MODELS}")
        self.delta, self.mount, self.inertia, self.model = delta, mount, inertia, model
        x = ca.SX.sym("x", 18)
        s, w, dw, q, qd, qdd = (x[3 * k:3 * k + 3] for k in range(6))
        # the EE point and its derivatives enter as symbols, so the FK is differentiated once, not per body
        P, dP, ddP = ca.SX.sym("p", 3), ca.SX.sym("dp", 3), ca.SX.sym("ddp", 3)
        _J = ca.SX.sym("J", 3, 3)
        R_D, p_D = ca.DM(mount.R_D), ca.DM(mount.p_D)
        z, dz, ddz = ca.vertcat(q, P), ca.vertcat(qd, dP), ca.vertcat(qdd, ddP)
        zz, zzd = ca.vertcat(z, dz), ca.vertcat(dz, ddz)
        f_tot, t_tot, tau = ca.SX.zeros(3), ca.SX.zeros(3), ca.SX.zeros(3)
        kin = []
        self.bodies: list[Body] = []
        for body, o_D, R_Dk in _symbolic_bodies(delta, inertia, model, q, P):
            self.bodies.append(body)
            o = p_D + ca.mtimes(R_D, o_D)  # frame origin in F_B
            R = ca.mtimes(R_D, R_Dk)
            do = ca.jtimes(o, z, dz)
            ddo = ca.jtimes(do, zz, zzd)
            dR = ca.reshape(ca.jtimes(ca.vec(R), z, dz), 3, 3)
            w_rel = ca_vee(ca.mtimes(dR, R.T))  # relative body rate, in F_B
            dw_rel = ca.jtimes(w_rel, zz, zzd)
            kin.append(ca.vertcat(o, do, ddo, ca.vec(R), w_rel, dw_rel))
            if body.mass == 0.0:
                continue
            c = ca.mtimes(R, ca.DM(body.com))  # CoM offset in F_B
            r, dr = o + c, do + ca.cross(w_rel, c)
            ddr = ddo + ca.cross(dw_rel, c) + ca.cross(w_rel, ca.cross(w_rel, c))
            a = s + ca.cross(dw, r) + ca.cross(w, ca.cross(w, r)) + 2 * ca.cross(w, dr) + ddr  # minus g, in F_B
            Om = w + w_rel
            dOm = dw + ca.cross(w, w_rel) + dw_rel
            I = ca.mtimes([R, ca.DM(body.inertia), R.T])
            F = body.mass * a
            N = ca.mtimes(I, dOm) + ca.cross(Om, ca.mtimes(I, Om))
            f_tot += F
            t_tot += ca.cross(r, F) + N
            # virtual work along q̇_D: the body rates are linear in (q̇, ṗ) and ṗ = J q̇
            Jr = ca.jacobian(dr, qd) + ca.mtimes(ca.jacobian(dr, dP), _J)
            Jw = ca.jacobian(w_rel, qd) + ca.mtimes(ca.jacobian(w_rel, dP), _J)
            tau += ca.mtimes(Jr.T, F) + ca.mtimes(Jw.T, N)
        delta_w = -ca.vertcat(f_tot, t_tot)  # Eq. (9): wrench of the arm on the base
        p_e = delta.symbolic_fk(q)
        J_e = ca.jacobian(p_e, q)
        dp_e = ca.mtimes(J_e, qd)
        ddp_e = ca.mtimes(J_e, qdd) + ca.jtimes(dp_e, q, qd)
        inner = ca.Function("inner", [x, P, dP, ddP, _J], [delta_w, tau, ca.horzcat(*kin)])
        delta_w, tau, kin_all = inner(x, p_e, dp_e, ddp_e, J_e)
        self.wrench_fun = ca.Function(f"delta_{model}", [x], [ca.vertcat(delta_w, tau)], ["x"], ["delta_tau"])
        self.kinematics_fun = ca.Function(f"bodies_{model}", [x], [kin_all], ["x"], ["kin"])
        self._symbolic_fun = self.wrench_fun
        # one packed state in, [δ; τ_D] out through preallocated buffers (compiled when asked)
        self._fast = FastFunction(self.wrench_fun, compile=compiled)
        self.wrench_fun = self._fast.function
        self.compiled = self._fast.backend == BACKEND_COMPILED

    def __repr__(self) -> str:
        return f"ArmDynamics(model={self.model!r}, bodies={len(self.bodies)}, moving mass={self.moving_mass():.4f} kg)"

    @classmethod
    def from_yaml(cls, model: str = "complete", path: str | os.PathLike[str] | None = None,
                  compiled: bool = False) -> ArmDynamics:
        delta = Delta.from_yaml(path)
        return cls(delta, DeltaMount.from_yaml(path), ArmInertia.from_yaml(delta, path), model, compiled)

    def moving_mass(self) -> float:
        return float(sum(b.mass for b in self.bodies))

    def symbolic(self, x: Any) -> tuple[Any, Any]:
        """(δ, τ_D) as expressions of an 18-element SX ``[s, ω, ω̇, q, q̇, q̈]`` (for plant builders)."""
        out = self._symbolic_fun(x)
        return out[:6], out[6:]

    def wrench(self, s: Any, omega: Any, domega: Any, q: Any, qd: Any, qdd: Any) -> tuple[np.ndarray, np.ndarray]:
        """δ (6,) [N, N m] on the base in F_B about its origin, and servo torques τ_D (3,) [N m].

        Args:
            s: base specific force R_Bᵀ(a_B − g) [m/s²] in F_B.
            omega, domega: base body rate [rad/s] and its derivative [rad/s²] in F_B.
            q, qd, qdd: servo angles [rad], rates, accelerations.
        """
        return self.wrench_packed(pack_state(s, omega, domega, q, qd, qdd))

    def wrench_packed(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`wrench` of a state already packed by :func:`pack_state` (a finite float (18,)
        array, not checked again: the control cycle's own estimates)."""
        out = self._fast(x).copy()
        return out[:6], out[6:]

    def center_of_mass(self, q: Any) -> np.ndarray:
        """CoM [m] of the moving bodies in F_B at servo angles q."""
        z = np.zeros(3)
        states = self.body_states(pack_state(z, z, z, q, z, z))
        r = sum(b.mass * (st["o"] + st["R"] @ b.com) for b, st in zip(self.bodies, states))
        return np.asarray(r) / self.moving_mass()

    def wrench_batch(self, X: Any) -> tuple[np.ndarray, np.ndarray]:
        """δ (N, 6) and τ_D (N, 3) for N packed states (rows of X, see :func:`pack_state`)."""
        X = np.asarray(X, dtype=float)
        if X.ndim != 2 or X.shape[1] != 18:
            raise InputError(f"X must have shape (N, 18), got {X.shape}")
        if not np.all(np.isfinite(X)):
            raise InputError("X contains NaN or inf")
        out = np.asarray(self._symbolic_fun.map(X.shape[0])(X.T)).T
        return out[:, :6], out[:, 6:]

    def body_states(self, x: Any) -> list[dict[str, np.ndarray]]:
        """Per body, in F_B: frame origin ``o`` and its rate and acceleration relative to the base,
        rotation ``R``, relative body rate ``w`` and its derivative ``dw``."""
        K = np.asarray(self.kinematics_fun(np.asarray(x, dtype=float)))
        return [{"o": K[0:3, k], "do": K[3:6, k], "ddo": K[6:9, k], "R": K[9:18, k].reshape(3, 3, order="F"),
                 "w": K[18:21, k], "dw": K[21:24, k]} for k in range(K.shape[1])]


_STATE_PARTS = ("s", "omega", "domega", "q", "qd", "qdd")


def pack_state(s: Any, omega: Any, domega: Any, q: Any, qd: Any, qdd: Any) -> np.ndarray:
    """Validate and pack ``[s, ω, ω̇, q, q̇, q̈]`` into the 18-vector the functions take (one shape
    check per part, one finite check of the whole; an error names the part)."""
    parts = [np.asarray(v, dtype=float) for v in (s, omega, domega, q, qd, qdd)]
    for name, a in zip(_STATE_PARTS, parts):
        if a.shape != (3,):
            raise InputError(f"{name} must have shape (3,), got {a.shape}")
    x = np.concatenate(parts)
    if not np.isfinite(x).all():
        name, a = next((n, a) for n, a in zip(_STATE_PARTS, parts) if not np.isfinite(a).all())
        raise InputError(f"{name} contains NaN or inf: {a}")
    return x


def specific_force(R_B: Any, a_B: Any, gravity: float = 9.81) -> np.ndarray:
    """s = R_Bᵀ(a_B − g) [m/s²] for a world acceleration a_B and gravity g = [0, 0, −gravity]."""
    return np.asarray(R_B, dtype=float).T @ (np.asarray(a_B, dtype=float) + [0.0, 0.0, gravity])


def static_wrench(arm: ArmDynamics, R_B: Any, q: Any, gravity: float = 9.81) -> np.ndarray:
    """Weight wrench of the arm at rest [N, N m]: f = m R_Bᵀ g, τ = r_com × f, from the bodies' CoMs."""
    x = pack_state(specific_force(R_B, np.zeros(3), gravity), np.zeros(3), np.zeros(3), q, np.zeros(3), np.zeros(3))
    f = np.asarray(R_B, dtype=float).T @ np.array([0.0, 0.0, -gravity])
    tau = np.zeros(3)
    for body, st in zip(arm.bodies, arm.body_states(x)):
        r = st["o"] + st["R"] @ body.com
        tau += np.cross(r, body.mass * f)
    return np.concatenate([arm.moving_mass() * f, tau])


# ---------------------------------------------------------------------------- Pinocchio cross-check
def _proximal_chain(body: Body) -> int | None:
    """Chain index 0..2 of a proximal link (a revolute joint of the tree), None for a free body."""
    return int(body.name[-1]) - 1 if body.name.startswith("proximal") else None


def _pinocchio_tree(arm: ArmDynamics, gravity: float) -> Any:
    """The equivalent Pinocchio tree: a massless free-flyer base carrying the proximal links on
    revolute joints about their shoulder axes, and every other body as its own free-flyer."""
    import pinocchio as pin

    model = pin.Model()
    model.gravity = pin.Motion(np.array([0.0, 0.0, -gravity]), np.zeros(3))
    base = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "base")
    model.appendBodyToJoint(base, pin.Inertia.Zero(), pin.SE3.Identity())
    m = arm.mount
    for body in arm.bodies:
        inert = pin.Inertia(body.mass, body.com, body.inertia)
        i = _proximal_chain(body)
        if i is not None:
            g = GAMMA[i]
            Rz = np.array([[math.cos(g), -math.sin(g), 0.0], [math.sin(g), math.cos(g), 0.0], [0.0, 0.0, 1.0]])
            place = pin.SE3(m.R_D @ Rz, m.p_D + m.R_D @ Rz @ np.array([arm.delta.r_B, 0.0, 0.0]))
            j = model.addJoint(base, pin.JointModelRY(), place, body.name)
        else:
            j = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), body.name)
        model.appendBodyToJoint(j, inert, pin.SE3.Identity())
    return model


def _free_flyer_motion(R_B: np.ndarray, v_B: np.ndarray, a_B: np.ndarray, w: np.ndarray, dw: np.ndarray,
                       st: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Configuration, local twist and its derivative of a free body whose frame moves relative to the
    base as ``st`` (one entry of :meth:`ArmDynamics.body_states`)."""
    import pinocchio as pin

    Rk = R_B @ st["R"]
    o_w = R_B @ st["o"]
    v_o = v_B + R_B @ (np.cross(w, st["o"]) + st["do"])
    a_o = a_B + R_B @ (np.cross(dw, st["o"]) + np.cross(w, np.cross(w, st["o"])) + 2 * np.cross(w, st["do"])
                       + st["ddo"])
    Om = R_B @ (w + st["w"])
    dOm = R_B @ (dw + np.cross(w, st["w"]) + st["dw"])
    vl, wl = Rk.T @ v_o, Rk.T @ Om
    acc = np.r_[Rk.T @ a_o - np.cross(wl, vl), Rk.T @ dOm]
    return pin.SE3ToXYZQUAT(pin.SE3(Rk, o_w)), np.r_[vl, wl], acc


def _tree_motion(arm: ArmDynamics, states: list[dict[str, np.ndarray]], R_B: np.ndarray, v_B: np.ndarray,
                 a_B: np.ndarray, w: np.ndarray, dw: np.ndarray, q: np.ndarray, qd: np.ndarray,
                 qdd: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Tree coordinates, velocities and accelerations of :func:`_pinocchio_tree` for the base motion and
    the servo motion (the joints turn by −q, as in Sec. II-A.2)."""
    import pinocchio as pin

    v_loc = R_B.T @ v_B
    a_loc = R_B.T @ a_B - np.cross(w, v_loc)  # spatial acceleration of a free-flyer: d/dt of its local twist
    cq, cv, ca_ = [pin.SE3ToXYZQUAT(pin.SE3(R_B, np.zeros(3)))], [np.r_[v_loc, w]], [np.r_[a_loc, dw]]
    for k, body in enumerate(arm.bodies):
        i = _proximal_chain(body)
        if i is not None:
            cq.append([-q[i]])
            cv.append([-qd[i]])
            ca_.append([-qdd[i]])
            continue
        xk, vk, ak = _free_flyer_motion(R_B, v_B, a_B, w, dw, states[k])
        cq.append(xk)
        cv.append(vk)
        ca_.append(ak)
    return np.concatenate(cq), np.concatenate(cv), np.concatenate(ca_)


def _project_tree_forces(arm: ArmDynamics, tq: np.ndarray, states: list[dict[str, np.ndarray]],
                         jac: list[list[dict[str, np.ndarray]]]) -> tuple[np.ndarray, np.ndarray]:
    """δ = −(f_base + Σ_k X_k* f_k) and τ_D = τ_rev + Σ_k J_kᵀ f_k from the tree's RNEA forces ``tq``
    (base [0:6], then per joint in order of addition); ``jac[c]`` the body states at q̇ = e_c."""
    import pinocchio as pin

    f_base = tq[0:6].copy()
    tau_D = np.zeros(3)
    idx = 6
    for k, body in enumerate(arm.bodies):
        i = _proximal_chain(body)
        if i is not None:
            tau_D[i] += -tq[idx]
            idx += 1
            continue
        fk = tq[idx:idx + 6]
        idx += 6
        st = states[k]
        Rk_B = st["R"]
        X = pin.SE3(Rk_B, st["o"])  # body frame in F_B (the base origin, zero base motion offsets)
        f_base += X.act(pin.Force(fk)).vector
        for c in range(3):
            Jv = Rk_B.T @ jac[c][k]["do"]
            Jw = Rk_B.T @ jac[c][k]["w"]
            tau_D[c] += fk @ np.r_[Jv, Jw]
    return -f_base, tau_D


def pinocchio_wrench(arm: ArmDynamics, R_B: Any, v_B: Any, a_B: Any, omega: Any, domega: Any, q: Any, qd: Any,
                     qdd: Any, gravity: float = 9.81) -> tuple[np.ndarray, np.ndarray]:
    """δ and τ_D from Pinocchio's RNEA on the equivalent tree (an independent Newton–Euler balance).

    The base is a massless free-flyer carrying the proximal links on revolute joints, so Pinocchio
    computes their motion itself; every other body is its own free-flyer, moved as the loop closure
    dictates. The base and servo generalized forces are the tree's RNEA forces projected along the
    constrained motion (virtual work): δ = −(f_base + Σ_k X_k* f_k), τ_D = τ_rev + Σ_k J_kᵀ f_k.

    Args:
        R_B, v_B, a_B: base attitude, world velocity [m/s] and world acceleration [m/s²] of its origin.
        omega, domega: base body rate [rad/s] and its derivative, in F_B.
    """
    import pinocchio as pin

    R_B = np.asarray(R_B, dtype=float)
    v_B, a_B, w, dw = (np.asarray(v, dtype=float) for v in (v_B, a_B, omega, domega))
    q, qd, qdd = (np.asarray(v, dtype=float) for v in (q, qd, qdd))
    x = pack_state(specific_force(R_B, a_B, gravity), w, dw, q, qd, qdd)
    states = arm.body_states(x)
    # q̇-Jacobian columns of each body's origin rate and relative rate: the rates at q̇ = e_k, q̈ = 0
    jac = [arm.body_states(np.r_[x[:12], np.eye(3)[k], np.zeros(3)]) for k in range(3)]
    model = _pinocchio_tree(arm, gravity)
    tq = pin.rnea(model, model.createData(), *_tree_motion(arm, states, R_B, v_B, a_B, w, dw, q, qd, qdd))
    return _project_tree_forces(arm, tq, states, jac)
