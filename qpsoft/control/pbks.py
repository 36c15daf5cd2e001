"""Progress-based kinematic synchronization (PBKS), Alg. 1 of seed 000, with phase unwrapping.

The progress coefficient κ (step 3) and mutual guidance (step 4) are implemented literally. Step 5,
``q_d = argmin ‖q − q_n‖² s.t. Φ(q) = φ_d``, read literally never moves the arm toward the rest of
its goal (the nearest point of the phase level set ignores q_g), so two readings are offered:

* ``realtime`` (the paper's, Sec. IV-A.2): small pseudoinverse steps from q_n toward the arm goal
  pose, returning the first iterate that reaches or crosses φ_d, then a min-norm correction onto
  Φ(q) = φ_d; q_g itself once φ_d = φ_g;
* ``exact``: the configuration closest to the interpolation between q_n and q_g at the current
  phase progress, subject to Φ(q) = φ_d exactly (Newton projection on the constraint, or a CasADi NLP
  with the configuration bounds).

Invariants (tested): Φ(q_d) = φ_d whenever the constraint binds; q_d → q_g as φ_d → φ_g; with PBKS
off, q_d = q_g and θ_d = θ_g.

Rotor-bounded arm progress (beyond the paper, ``progress_margin`` > 0, qpsoft algorithm only): φ_d
advances at most the rotor's measured share of its move plus a margin, and θ_d at least as far
(:meth:`PBKS.bound_progress`), so a stick-slip rotor that sticks does not leave the arm sweeping on
at k_min, and an arm held for the rotor does not in turn hold the rotor's reference back; k_min's
progress returns once the rotor has not moved for a stall timeout (counted across goals), or its
tracking error θ_d − θ_n grew over it by more than the rotor moved (a rotor held by an external
constraint that still creeps, Fig. 10's locked end), so the bound cannot deadlock.

Phase unwrapping (beyond the paper): Φ is tracked continuously across the −y branch cut of atan2,
and the goal phase is taken on the branch nearest the current phase. ``unwrap=False`` keeps the
paper's principal values so its limitation can be shown.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..compiled import FastFunction
from ..errors import InputError
from ..lie import unwrap_to
from ..robots.hpn import NQ, NQ_ARM, TORSION_IDX_ARM, HPNArm
from ..solvers import NLPSolver
from . import compiled_pbks
from .iterative import MAX_JOINT_STEP, IterativeSettings, JacobianSource, small_step_solve
from .params import PBKSSettings


def _sign(x: float) -> float:
    """np.sign of one float (±1, 0 for ±0, NaN for NaN), without its array machinery."""
    return 1.0 if x > 0.0 else -1.0 if x < 0.0 else (0.0 if x == 0.0 else x)


def kappa(delta: float, d: float, eps: float, k_min: float) -> float:
    """Alg. 1 step 3: κ(δ, d; ε) = 1 if |d| < ε else clip(δ/d, k_min, 1)."""
    if abs(d) < eps:
        return 1.0
    return float(min(max(delta / d, k_min), 1.0))  # np.clip's value, without its array machinery


@dataclass
class PBKSState:
    """What PBKS carries from one control cycle to the next (index i − 1 of Alg. 1), and, for the
    rotor-bounded arm progress (:meth:`PBKS.bound_progress`), the move's start."""

    theta_n: float  # measured PRA angle at i − 1 [rad]
    phi_n: float  # measured (unwrapped) arm phase at i − 1 [rad]
    theta_d: float  # PRA reference at i − 1
    phi_d: float  # arm phase reference at i − 1
    theta_0: float | None = None  # measured PRA angle when the goal was set [rad] (None: no bound)
    phi_0: float = 0.0  # measured arm phase when the goal was set [rad]


@dataclass
class RotorWatch:
    """Whether the rotor moves, judged across goals (:meth:`PBKS.bound_progress`): a new goal does
    not restart the evidence while the rotor stays where it was."""

    theta: float  # measured PRA angle when the rotor last moved by more than ε_θ [rad]
    still: int = 0  # cycles since then
    lag: list[tuple[float, float]] = field(default_factory=list)  # (θ_d, θ_n) of the last cycles [rad]
    behind: bool = False  # its tracking error grew over a window (more than it moved), not caught up since


@dataclass
class PBKSResult:
    q_d_arm: np.ndarray
    theta_d: float
    phi_d: float
    phi_g: float
    phi_n: float
    k_arm: float
    k_rot: float
    binding: bool  # the phase constraint was imposed on q_d
    status: str
    T_d_arm: np.ndarray | None = None  # T_arm(q_d) (4×4 [m]) when evaluated on the way (None: not)


class PBKS:
    """Alg. 1 with state. Call :meth:`reset` when a new goal is set, then :meth:`step` every cycle.

    ``weight``: the diagonal of the metric W (21,) of the real-time reading's pseudoinverse steps and
    phase correction (:func:`~qpsoft.control.iterative.pinv_metric`; ``None``: W = I, minimum norm)."""

    def __init__(self, arm: HPNArm, settings: PBKSSettings, mode: str = "realtime", unwrap: bool = True,
                 jacobian: str = "analytic", nlp_solver: str | None = None,
                 weight: np.ndarray | None = None) -> None:
        if mode not in ("realtime", "exact"):
            raise InputError(f"PBKS mode must be 'realtime' or 'exact', got {mode!r}")
        self.arm = arm
        self.s = settings
        self.mode = mode
        self.unwrap = unwrap
        self.jac = JacobianSource(arm, jacobian)
        self.weight = None if weight is None else np.asarray(weight, dtype=float)
        self.state: PBKSState | None = None
        self.moving_goal = False  # a time-indexed reference moves the goal: no rotor bound (see bound_progress)
        self.watch: RotorWatch | None = None  # the rotor's motion, kept across goals
        self._phi_track: float | None = None
        self._free = arm.torsion_mask.copy()
        self._free[0] = 0.0  # arm-frame solve: θ_rot held at 0
        self._nlp = self._build_nlp(nlp_solver) if (mode == "exact" and nlp_solver) else None
        # the real-time reading's small-step settings: thresholds far below reach, so only the
        # phase crossing (or the cap) ends it; built once, not per cycle
        self._realtime_settings = IterativeSettings(settings.step_size, 1e-9, 1e-9, settings.max_iters, 1e-6)
        self._step_mask = self._free * arm.active_mask  # the small steps' Jacobian columns
        self._projection_mask = np.ones(NQ_ARM)
        self._projection_mask[TORSION_IDX_ARM] = 0.0  # the phase correction leaves torsion alone
        self._packed = np.zeros(compiled_pbks.N_IN)  # the compiled target's input, reused every cycle:
        rs = self._realtime_settings  # its constant parts written once, the rest by pack_cycle
        compiled_pbks.pack_input(self._packed, np.zeros(NQ), np.eye(4), self._step_mask,
                                 (rs.step_size, rs.tol_pos, rs.tol_rot, rs.damping), 0.0, 0.0, 0.0, unwrap,
                                 self._projection_mask, self.weight)
        self._phase_f = compiled_pbks.phases_function(arm).own_buffers()  # step 1's evaluations, one call
        self._realtime_f: FastFunction | None = None  # step 5's compiled target (its own input), on first use

    # ------------------------------------------------------------------ phases
    def measured_phase(self, q_arm: np.ndarray, raw: float | None = None) -> float:
        """Φ(q_n) unwrapped continuously across cycles (or principal value if unwrap is off);
        ``raw``: the principal Φ(q_n) when already evaluated."""
        raw = self.arm.phase(q_arm) if raw is None else raw
        if not self.unwrap:
            return raw
        self._phi_track = raw if self._phi_track is None else unwrap_to(raw, self._phi_track)
        return self._phi_track

    def follow_moving_goal(self) -> None:
        """The goal moves with a time-indexed reference (a roll): it is tracked, not reached, so the
        rotor-bounded arm progress (a new goal's move) is off until the next :meth:`reset`."""
        self.moving_goal = True

    def reset(self, q_n_arm: np.ndarray, theta_n: float) -> None:
        """Start synchronising toward a new goal from the current measured state."""
        self._phi_track = None
        self.moving_goal = False
        phi = self.measured_phase(q_n_arm)
        self.state = PBKSState(theta_n, phi, theta_n, phi, theta_n, phi)
        if self.watch is None:  # the rotor's stillness is not restarted by a new goal (rotor_blocked)
            self.watch = RotorWatch(theta_n)

    # ------------------------------------------------------------------ Alg. 1
    def step(self, q_g_arm: np.ndarray, theta_g: float, q_n_arm: np.ndarray, theta_n: float) -> PBKSResult:
        if self.state is None:
            self.reset(q_n_arm, theta_n)
        st = self.state
        assert st is not None
        s = self.s
        (raw_n, rho_n), (raw_g, rho_g), T_g = self._phases(q_n_arm, q_g_arm)
        phi_n = self.measured_phase(q_n_arm, raw_n)  # step 1
        phi_g = unwrap_to(raw_g, phi_n) if self.unwrap else raw_g
        k_arm = kappa(phi_n - st.phi_n, phi_g - st.phi_n, s.eps_phi, s.k_min)  # step 3
        k_rot = kappa(theta_n - st.theta_n, theta_g - st.theta_n, s.eps_theta, s.k_min)
        phase_defined = min(rho_n, rho_g) >= s.rho_min
        if not phase_defined:
            k_arm = 1.0  # the phase of a near-vertical arm carries no sweep to synchronise
        theta_d = st.theta_d + k_arm * (theta_g - st.theta_d)  # step 4
        phi_d = st.phi_d + k_rot * (phi_g - st.phi_d) if phase_defined else phi_g
        nxt = PBKSState(theta_n, phi_n, theta_d, phi_d, st.theta_0, st.phi_0)
        if phase_defined and s.progress_margin > 0.0 and not self.moving_goal:
            fresh = st.theta_d == st.theta_0  # a new goal's first cycle: the reference restarted at θ_n
            theta_d, phi_d = self.bound_progress(nxt, st.phi_d, theta_g, phi_g, None if fresh else st.theta_d)
            nxt.theta_d, nxt.phi_d = theta_d, phi_d
        if not phase_defined or abs(phi_g - phi_d) < s.eps_phi:
            q_d, binding, status = q_g_arm.copy(), False, "at_goal_phase" if phase_defined else "phase_undefined"
            phi_d = phi_g if not phase_defined else phi_d
            T_d: np.ndarray | None = T_g
        else:
            q_d, status, T_d = (self._realtime_target(q_n_arm, q_g_arm, phi_n, phi_g, phi_d, T_g)
                                if self.mode == "realtime"
                                else (*self._exact_target(q_n_arm, q_g_arm, phi_n, phi_g, phi_d), None))
            binding = True
        self.state = nxt
        return PBKSResult(q_d, theta_d, phi_d, phi_g, phi_n, k_arm, k_rot, binding, status, T_d)

    def _phases(self, q_n_arm: np.ndarray, q_g_arm: np.ndarray
                ) -> tuple[tuple[float, float], tuple[float, float], np.ndarray]:
        """(Φ, ρ) of q_n^arm and of q_g^arm (20,) (principal Φ [rad], ρ = hypot(x, y) [m] of the
        arm-frame tip (x, y)) and T_arm(q_g) (4×4 [m]) from one compiled call
        (:func:`~.compiled_pbks.phases_function`); both ρ from one ``np.hypot`` (elementwise, the same
        values as two scalar calls)."""
        for name, q in (("q_n_arm", q_n_arm), ("q_g_arm", q_g_arm)):
            if (q.shape if type(q) is np.ndarray else np.shape(q)) != (NQ_ARM,):
                raise InputError(f"{name} must have shape ({NQ_ARM},), got {np.shape(q)}")
        f = self._phase_f
        buf = f.input
        buf[:NQ_ARM], buf[NQ_ARM:] = q_n_arm, q_g_arm
        if not math.isfinite(buf @ buf):  # NaN, inf, or a coordinate too large for a pose
            raise InputError(f"q_n_arm / q_g_arm contain NaN or inf: {q_n_arm}, {q_g_arm}")
        out = f.evaluate()  # Φ_n, x_n, y_n, Φ_g, x_g, y_g, vec(T_arm(q_g))
        raw_n, raw_g = out[0:4:3].tolist()
        rho_n, rho_g = np.hypot(out[1:5:3], out[2:6:3]).tolist()
        return (raw_n, rho_n), (raw_g, rho_g), out[compiled_pbks.PH_T].reshape(4, 4, order="F").copy()

    def rotor_blocked(self, theta_n: float, theta_ref: float | None = None) -> bool:
        """Whether the rotor cannot follow, judged from its measured angle θ_n [rad] of every cycle
        across goals (a blocked rotor stays blocked whatever the goal sequence: Fig. 10's discretised
        roll sets a new goal every second). Either it has not moved by more than ε_θ for
        ``stall_timeout`` cycles (it sticks), or it falls behind: with ``theta_ref`` [rad] the
        reference its PID followed this cycle (the last cycle's θ_d; ``None`` on a new goal's first
        cycle, whose reference restarted at θ_n), its tracking error e = |θ_d − θ_n| grew by more
        than ε_θ over those cycles and is more than the rotor moved over them (at its measured rate
        it would not close e within another such window: held by an external constraint such as a
        locked end, though still creeping by more than ε_θ per window). A rotor that falls behind
        counts as blocked until it comes within ε_θ of its reference. A rotor that follows a moving
        reference with a steady lag, or lags while it accelerates, moves far more than e."""
        w = self.watch
        n = self.s.stall_timeout
        if w is None:
            w = self.watch = RotorWatch(theta_n)
        if theta_ref is not None:
            w.lag.append((theta_ref, theta_n))
            del w.lag[:-(n + 1)]
            e = abs(theta_ref - theta_n)
            if e <= self.s.eps_theta:
                w.behind = False  # it caught up with its reference: it can follow
            elif (len(w.lag) > n and e - abs(w.lag[0][0] - w.lag[0][1]) > self.s.eps_theta
                  and abs(theta_n - w.lag[0][1]) < e):
                w.behind = True  # its error grew over the window, more than it moved: it falls behind
        lagging = w.behind
        if abs(theta_n - w.theta) > self.s.eps_theta:
            w.theta, w.still = theta_n, 0
            return lagging
        w.still += 1
        return w.still >= n or lagging

    def bound_progress(self, st: PBKSState, phi_prev: float, theta_g: float, phi_g: float,
                       theta_ref: float | None = None) -> tuple[float, float]:
        """Rotor-bounded progress (beyond Alg. 1, after its principle that each side advances with the
        other's measured progress), applied to step 4's θ_d and φ_d (``st.theta_d``, ``st.phi_d``):
        with the rotor's measured share s_θ = clip((θ_n − θ_0) / (θ_g − θ_0), 0, 1) of the move
        (θ_0, φ_0 measured when the goal was set) and the margin m, both references are paced by the
        rotor's measured progress,

            (φ_d − φ_0) / (φ_g − φ_0) ≤ min(s_θ + m, 1) ≤ (θ_d − θ_0) / (θ_g − θ_0).

        The ceiling keeps the arm from sweeping the tool ahead of a stuck rotor (Alg. 1's k_min alone
        moves φ_d 3 % of its remaining way every cycle the rotor sticks). The floor keeps the rotor's
        reference at least the margin ahead of the rotor: with the arm held to the rotor, step 4
        advances θ_d only by the arm's progress, which then mirrors the rotor's own, so θ_d would
        trail the rotor by less and less and both would crawl (a slow rotor without stiction). φ_d
        is never moved back behind ``phi_prev`` [rad] (the last cycle's). Once the rotor has not
        moved for ``stall_timeout`` cycles (:meth:`rotor_blocked`), neither applies: Alg. 1's k_min
        progress, no deadlock; the same once it falls behind ``theta_ref`` [rad] (the θ_d its PID
        followed; :meth:`rotor_blocked`). No bound for a move without a PRA share
        (|θ_g − θ_0| < ε_θ). Returns (θ_d, φ_d) [rad]."""
        s = self.s
        blocked = self.rotor_blocked(st.theta_n, theta_ref)
        span = theta_g - st.theta_0 if st.theta_0 is not None else 0.0
        if abs(span) < s.eps_theta:
            return st.theta_d, st.phi_d
        if blocked:
            return st.theta_d, st.phi_d  # a blocked rotor: Alg. 1's k_min progress, no deadlock
        share = min(max((st.theta_n - st.theta_0) / span, 0.0) + s.progress_margin, 1.0)
        floor = st.theta_0 + share * span
        theta_d = floor if (floor - st.theta_d) * _sign(span) > 0.0 else st.theta_d
        arc = phi_g - st.phi_0
        side = _sign(arc)
        allowed = st.phi_0 + share * arc
        if side * (st.phi_n - allowed) > 0.0:
            allowed = st.phi_n  # an arm already past the bound is held where it is, not sent back
        if side * (st.phi_d - allowed) <= 0.0:
            return theta_d, st.phi_d
        return theta_d, (allowed if side * (allowed - phi_prev) > 0.0 else phi_prev)

    # ------------------------------------------------------------------ step 5 readings
    def _phase_of(self, q_arm: np.ndarray, ref: float) -> float:
        raw = self.arm.phase(q_arm)
        return unwrap_to(raw, ref) if self.unwrap else raw

    def _project_phase(self, q_arm: np.ndarray, phi_d: float, ref: float, iters: int = 8) -> np.ndarray:
        """Min-norm Newton correction onto Φ(q) = φ_d over the actuated coordinates (in the metric W:
        Δq = W g r / gᵀ W g)."""
        q = q_arm.copy()
        w = None if self.weight is None else self.weight[1:]
        for _ in range(iters):
            raw, g = self.arm.phase_gradient(q)
            phi = unwrap_to(raw, ref) if self.unwrap else raw
            r = phi_d - phi
            if abs(r) < 1e-10:
                break
            g = g.copy()
            g[TORSION_IDX_ARM] = 0.0
            gw = g if w is None else g * w
            gg = float(g @ gw)
            if gg < 1e-12:
                break
            q = q + gw * (r / gg)
            ref = phi
        return q

    def _realtime_target(self, q_n: np.ndarray, q_g: np.ndarray, phi_n: float, phi_g: float,
                         phi_d: float, T_goal: np.ndarray | None = None) -> tuple[np.ndarray, str, np.ndarray | None]:
        """Step 5, real-time reading; ``T_goal``: the arm-frame pose of q_g when already evaluated.
        Returns (q_d, status, T_arm(q_d) where the compiled solve formed it, else None)."""
        T_goal = self.arm.fk_arm(q_g) if T_goal is None else T_goal
        side = _sign(phi_d - phi_n)
        if self.jac.kind == "analytic":
            return self._realtime_compiled_pose(q_n, q_g, T_goal, phi_n, phi_d, side)
        return (*self._realtime_loop(q_n, q_g, T_goal, phi_n, phi_d, side), None)

    def _realtime_loop(self, q_n: np.ndarray, q_g: np.ndarray, T_goal: np.ndarray, phi_n: float,
                       phi_d: float, side: float) -> tuple[np.ndarray, str]:
        """The real-time target as a Python loop, one FK + J_c per step (finite differences; the
        reference the compiled form is tested against)."""
        track = {"ref": phi_n}

        def crossed(_q_prev: np.ndarray, q: np.ndarray) -> bool:
            phi = self._phase_of(q[1:], track["ref"])
            track["ref"] = phi if self.unwrap else track["ref"]
            return side == 0 or np.sign(phi_d - phi) != side or abs(phi_d - phi) < 1e-9

        res = small_step_solve(self.jac, np.concatenate([[0.0], q_n]), T_goal, self._free, self._realtime_settings,
                               stop=crossed, weight=self.weight)
        if res.status != "stopped":
            return q_g.copy(), f"realtime:{res.status}"
        return self._project_phase(res.q[1:], phi_d, track["ref"]), "realtime:crossed"

    def _realtime_compiled(self, q_n: np.ndarray, q_g: np.ndarray, T_goal: np.ndarray, phi_n: float,
                           phi_d: float, side: float) -> tuple[np.ndarray, str]:
        """:meth:`_realtime_target` in one compiled call (:mod:`~qpsoft.control.compiled_pbks`)."""
        return self._realtime_compiled_pose(q_n, q_g, T_goal, phi_n, phi_d, side)[:2]

    def _realtime_compiled_pose(self, q_n: np.ndarray, q_g: np.ndarray, T_goal: np.ndarray, phi_n: float,
                                phi_d: float, side: float) -> tuple[np.ndarray, str, np.ndarray]:
        """:meth:`_realtime_compiled` with T_arm of its q_d (4×4 [m]), which the compiled call forms."""
        f = self._realtime_f
        if f is None:  # compiled on first use, with an input of its own that holds the constant parts
            f = self._realtime_f = compiled_pbks.realtime_function(
                self.arm, self._realtime_settings.max_iters, MAX_JOINT_STEP).own_buffers()
            f.input[:] = self._packed
        compiled_pbks.pack_cycle(f.input, q_n, T_goal, phi_d, side, phi_n, self.unwrap)
        out = f.evaluate()
        status = compiled_pbks.STATUS[float(out[NQ + 7])]
        if status != "stopped":
            return q_g.copy(), f"realtime:{status}", T_goal
        return (out[compiled_pbks.OUT_Q].copy(), "realtime:crossed",
                out[compiled_pbks.OUT_T].reshape(4, 4, order="F").copy())

    def _exact_target(self, q_n: np.ndarray, q_g: np.ndarray, phi_n: float, phi_g: float,
                      phi_d: float) -> tuple[np.ndarray, str]:
        progress = float(np.clip((phi_d - phi_n) / (phi_g - phi_n), 0.0, 1.0)) if abs(phi_g - phi_n) > 1e-12 else 1.0
        q_ref = q_n + progress * (q_g - q_n)
        if self._nlp is not None:
            sol = self._nlp.solve(q_ref, np.concatenate([q_ref, [np.cos(phi_d), np.sin(phi_d)]]),
                                  self._lbx, self._ubx, np.array([0.0, 0.0]), np.array([0.0, np.inf]),
                                  raise_on_fail=False)
            if sol.found:
                return sol.x, "exact:nlp"
        return self._project_phase(q_ref, phi_d, phi_n + progress * (phi_g - phi_n)), "exact:projection"

    def _build_nlp(self, solver: str) -> NLPSolver:
        """min ‖q − q_ref‖² s.t. x cos φ_d − y sin φ_d = 0, x sin φ_d + y cos φ_d ≥ 0 (branch-free Φ = φ_d)."""
        q = ca.SX.sym("q", self.arm.n_q_arm)
        p = ca.SX.sym("p", self.arm.n_q_arm + 2)
        q_ref, c, s = p[: self.arm.n_q_arm], p[-2], p[-1]
        T = self.arm._fk_arm(ca.vertcat(0, q))
        x, y = T[0, 3], T[1, 3]
        g = ca.vertcat(x * c - y * s, x * s + y * c)
        lim = self.arm.configuration_limits()
        free = self._free[1:] > 0
        self._lbx = np.where(free, lim.lb[1:], -np.inf)
        self._ubx = np.where(free, lim.ub[1:], np.inf)
        self._fixed = ~free
        w = np.where(free, 1.0, 1e6)  # torsion coordinates stay where q_ref has them
        return NLPSolver(q, ca.sumsqr(ca.DM(np.sqrt(w)) * (q - q_ref)), g, p, solver)
