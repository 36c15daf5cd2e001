"""System S actuation (seed 000, Sec. III-C): chamber pressures, equivalent inputs, J_a and limits.

Each segment has four airbag arrays at azimuths 0/90/180/270°. The equivalent inputs
``Pⁱ = [Px, Py, Pz]`` are the differentials ``Px = p(90°) − p(270°)``, ``Py = p(180°) − p(0°)`` and
the common mode ``Pz = mean(p)``. Pressurising a chamber lengthens that side, so Px > 0 gives
θx > 0 (tip toward −y) and Py > 0 gives θy > 0 (tip toward +x). The sparse actuation Jacobian J_a
(Eq. 8) maps ΔP to Δq; through it the chamber-pressure box becomes the configuration limits of
bounded IK (:class:`ConfigLimits`). :class:`~qpsoft.robots.hpn.HPNArm` exposes all of this as methods.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from ..errors import InputError
from .hpn_params import BAR, N_SEG, NQ, NQ_ARM, Q_PER_SEG, TORSION_IDX, ActuationSlopes, HPNParams

_POLYTOPE_ROW_NAMES = (
    "+Px at full differential", "+Py at full differential",
    "+Px+Py needs common pressure", "+Px+Py at high common pressure",
    "+Px-Py needs common pressure", "+Px-Py at high common pressure",
    "-Px at full differential", "-Py at full differential",
    "-Px+Py needs common pressure", "-Px+Py at high common pressure",
    "-Px-Py needs common pressure", "-Px-Py at high common pressure",
)


@dataclass(frozen=True)
class ConfigLimits:
    """Configuration limits in q-space: ``lb ≤ q ≤ ub`` and ``G q ≤ h`` (from the pressure polytope)."""

    lb: np.ndarray
    ub: np.ndarray
    G: np.ndarray
    h: np.ndarray
    names: list[str] = field(default_factory=list)  # one per row of G, for reporting binding constraints

    def violation(self, q: np.ndarray) -> float:
        """Largest violation [SI units of the row] of any bound or inequality (0 if feasible)."""
        v = max(float(np.max(self.lb - q, initial=0.0)), float(np.max(q - self.ub, initial=0.0)))
        if self.G.size:
            v = max(v, float(np.max(self.G @ q - self.h, initial=0.0)))
        return v


# ----------------------------------------------------------------------------- pressures ↔ inputs
def actuation_jacobian(slopes: ActuationSlopes) -> np.ndarray:
    """J_a (20, 12) of Eq. (8), Δq_arm = J_a ΔP: Pz drives d1 and d2 [m/Pa], Px θx and Py θy [rad/Pa]."""
    s = slopes
    J = np.zeros((NQ_ARM, 3 * N_SEG))
    for i in range(N_SEG):
        r, c = Q_PER_SEG * i, 3 * i
        J[r + 0, c + 2] = s.dd1_dPz[i]
        J[r + 1, c + 0] = s.dtheta_x_dPx[i]
        J[r + 2, c + 1] = s.dtheta_y_dPy[i]
        J[r + 4, c + 2] = s.dd2_dPz[i]
    return J


def check_inputs(P: Any) -> np.ndarray:
    """Validate equivalent inputs P [Pa]: 12 finite entries [Px, Py, Pz]×4, returned flat."""
    if not (type(P) is np.ndarray and P.dtype == np.float64 and P.shape == (3 * N_SEG,)):  # else: convert
        P = np.asarray(P, dtype=float).ravel()
        if P.shape != (3 * N_SEG,):
            raise InputError(f"equivalent inputs must have {3 * N_SEG} entries [Px, Py, Pz]×4, got {P.shape}")
    # a finite sum of the entries (plain floats: no overflow warning) says every entry is finite; only
    # where it is not (NaN, inf, or a sum that overflows) is each entry tested
    if not math.isfinite(sum(P.tolist())) and not np.all(np.isfinite(P)):
        raise InputError("equivalent inputs contain NaN or inf")
    return P


def pressures_to_inputs(p: Any) -> np.ndarray:
    """Chamber pressures (16,) [Pa], segment-major, azimuths [0, 90, 180, 270]°
    → equivalent inputs P (12,) = [Px, Py, Pz]×4 [Pa]."""
    try:
        p = np.asarray(p, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f"arm pressures must be numbers [Pa], got {type(p).__name__}: {exc}") from exc
    if p.shape != (4 * N_SEG,):
        raise InputError(f"arm pressures must have shape ({4 * N_SEG},), got {p.shape}")
    if not math.isfinite(float(p @ p)):  # NaN, inf, or values whose differences would overflow
        raise InputError(f"arm pressures contain NaN, inf or values too large to represent [Pa]: {p}")
    c = p.reshape(N_SEG, 4)
    return np.stack([c[:, 1] - c[:, 3], c[:, 2] - c[:, 0], c.mean(axis=1)], axis=1).ravel()


def inputs_to_pressures(P: Any, p_min: float, p_max: float, tol: float = 1.0,
                        strict: bool = True) -> np.ndarray:
    """Equivalent inputs P (12,) → chamber pressures (16,) [Pa] within [p_min, p_max] [Pa].

    Four chambers and three inputs leave one null mode λ·[1, −1, 1, −1]; λ is set to the middle
    of its feasible interval, which keeps every chamber as far from its limits as possible.
    Raises InputError if P lies outside the feasible polytope by more than ``tol`` Pa, unless
    ``strict`` is False: then each chamber is clipped to its range (what a valve does with an
    out-of-range command), and :func:`pressures_to_inputs` of the result tells what was applied.
    """
    P = check_inputs(P).reshape(N_SEG, 3)
    lo, hi = p_min, p_max
    px, py, pz = P[:, 0:1], P[:, 1:2], P[:, 2:3]
    base = np.hstack([pz - py / 2, pz + px / 2, pz + py / 2, pz - px / 2])  # (4 seg, 4 chambers)
    sgn = np.array([1.0, -1.0, 1.0, -1.0])
    lam_lo = np.max(np.where(sgn > 0, lo - base, base - hi), axis=1)
    lam_hi = np.min(np.where(sgn > 0, hi - base, base - lo), axis=1)
    bad = np.flatnonzero(lam_lo > lam_hi + tol)
    if strict and bad.size:
        i = int(bad[0])
        raise InputError(
            f"segment {i + 1}: equivalent inputs [Px, Py, Pz] = {P[i] / BAR} bar "
            "lie outside the chamber-pressure polytope"
        )
    lam = 0.5 * (lam_lo + lam_hi)
    out = np.clip(base + sgn * lam[:, None], lo, hi).ravel()
    return out


def build_pressures_function(p_min: float, p_max: float) -> ca.Function:
    """:func:`inputs_to_pressures` as one SX function of (P (12,) [Pa] | tol [Pa]): the chamber
    pressures (16,) [Pa] | 1 where a segment lies outside the polytope by more than tol | 1 where P is
    finite. The same operations on the same values (the null mode's sign ±1 as a sum or a
    difference, the clip as fmax then fmin), so the pressures are those of the numpy form bit for bit."""
    z = ca.SX.sym("z", 3 * N_SEG + 1)
    P, tol = z[:3 * N_SEG], z[3 * N_SEG]
    out, bad = [], []
    for i in range(N_SEG):
        px, py, pz = P[3 * i], P[3 * i + 1], P[3 * i + 2]
        base = (pz - py / 2, pz + px / 2, pz + py / 2, pz - px / 2)  # azimuths 0, 90, 180, 270°
        lam_lo = ca.fmax(ca.fmax(p_min - base[0], base[1] - p_max), ca.fmax(p_min - base[2], base[3] - p_max))
        lam_hi = ca.fmin(ca.fmin(p_max - base[0], base[1] - p_min), ca.fmin(p_max - base[2], base[3] - p_min))
        bad.append(lam_lo > lam_hi + tol)
        lam = 0.5 * (lam_lo + lam_hi)
        out += [ca.fmin(ca.fmax(b + lam if k % 2 == 0 else b - lam, p_min), p_max) for k, b in enumerate(base)]
    finite = ca.fabs(P) < np.inf  # false for NaN as for ±inf
    flags = ca.vertcat(ca.mmax(ca.vertcat(*bad)), ca.mmin(ca.if_else(finite, 1.0, 0.0)))
    return ca.Function("hpn_inputs_to_pressures", [z], [ca.densify(ca.vertcat(*out, flags))])


def input_polytope(p_min: float, p_max: float) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Feasible equivalent inputs {P : G P ≤ h} [Pa]: the projection of the chamber box onto P.

    Per segment, with Δ = p_max − p_min: |Px| ≤ Δ, |Py| ≤ Δ,
    |Px| + |Py| ≤ 4 (Pz − p_min) and |Px| + |Py| ≤ 4 (p_max − Pz). Returns (G, h, one name per row).
    """
    lo, hi = p_min, p_max
    rows, rhs = [], []
    names: list[str] = []
    for i in range(N_SEG):
        names += [f"seg{i + 1}: {n}" for n in _POLYTOPE_ROW_NAMES]

        def row(px: float, py: float, pz: float) -> np.ndarray:
            r = np.zeros(3 * N_SEG)
            r[3 * i: 3 * i + 3] = [px, py, pz]
            return r
        for sx in (1.0, -1.0):
            rows.append(row(sx, 0, 0)); rhs.append(hi - lo)
            rows.append(row(0, sx, 0)); rhs.append(hi - lo)
            for sy in (1.0, -1.0):
                rows.append(row(sx, sy, -4.0)); rhs.append(-4.0 * lo)
                rows.append(row(sx, sy, 4.0)); rhs.append(4.0 * hi)
    return np.array(rows), np.array(rhs), names


# ----------------------------------------------------------------------------- limits in q-space
def configuration_limits(params: HPNParams, torsion: bool, torsion_limit: float = np.pi / 2) -> ConfigLimits:
    """Configuration limits for bounded IK, from the pressure polytope mapped through J_a, the
    Table I bending limits and the PRA stroke.

    Per segment (s = J_a slopes): |θx|/s_x + |θy|/s_y ≤ 4 (d_k − d_k0)/s_k and
    ≤ 4 (Δ − (d_k − d_k0)/s_k) for k = 1, 2 (the polytope of :func:`input_polytope` with p_min = 0
    at the vertical rest), |θx|, |θy| ≤ min(Table I max bending, s Δ), and the octagon
    |θx| + |θy| ≤ √2 θ_max that bounds the bending magnitude. ``torsion=False`` pins the torsion
    coordinates at zero, otherwise they stay within ±``torsion_limit`` [rad].
    """
    p = params
    dP = p.p_max - p.p_min
    s = p.slopes
    lb = np.full(NQ, -np.inf)
    ub = np.full(NQ, np.inf)
    lb[0], ub[0] = p.pra.stroke
    rows, rhs, names = [], [], []
    for i in range(N_SEG):
        b = 1 + Q_PER_SEG * i
        th_max = min(p.max_bending[i], s.dtheta_x_dPx[i] * dP, s.dtheta_y_dPy[i] * dP)
        lb[b + 1], ub[b + 1] = -th_max, th_max
        lb[b + 2], ub[b + 2] = -th_max, th_max
        lb[b + 3], ub[b + 3] = -torsion_limit, torsion_limit
        lb[b], ub[b] = p.d1_rest[i], p.d1_rest[i] + s.dd1_dPz[i] * dP
        lb[b + 4], ub[b + 4] = p.d2_rest[i], p.d2_rest[i] + s.dd2_dPz[i] * dP
        seg_rows, seg_rhs, seg_names = _segment_rows(p, i)
        rows += seg_rows
        rhs += seg_rhs
        names += seg_names
    if not torsion:
        lb[TORSION_IDX] = 0.0
        ub[TORSION_IDX] = 0.0
    return ConfigLimits(lb, ub, np.array(rows), np.array(rhs), names)


def _segment_rows(p: HPNParams, i: int) -> tuple[list[np.ndarray], list[float], list[str]]:
    """The inequality rows of segment i in :func:`configuration_limits`, in the order they are listed."""
    dP = p.p_max - p.p_min
    s = p.slopes
    b = 1 + Q_PER_SEG * i
    rows, rhs, names = [], [], []
    for k, (d0, sd) in enumerate(((p.d1_rest[i], s.dd1_dPz[i]), (p.d2_rest[i], s.dd2_dPz[i]))):
        col = b + (0 if k == 0 else 4)
        for sx in (1.0, -1.0):
            for sy in (1.0, -1.0):
                r = np.zeros(NQ)
                r[b + 1] = sx / s.dtheta_x_dPx[i]
                r[b + 2] = sy / s.dtheta_y_dPy[i]
                r_lo = r.copy()
                r_lo[col] = -4.0 / sd
                rows.append(r_lo); rhs.append(-4.0 * d0 / sd)
                names.append(f"seg{i + 1} d{k + 1}: bending needs common pressure")
                r_hi = r.copy()
                r_hi[col] = 4.0 / sd
                rows.append(r_hi); rhs.append(4.0 * dP + 4.0 * d0 / sd)
                names.append(f"seg{i + 1} d{k + 1}: bending at high common pressure")
    # d1 and d2 are both driven by Pz (Eq. 8): (d1 − d1₀)/s₁ = (d2 − d2₀)/s₂, as two rows
    tie = np.zeros(NQ)
    tie[b], tie[b + 4] = 1.0 / s.dd1_dPz[i], -1.0 / s.dd2_dPz[i]
    off = p.d1_rest[i] / s.dd1_dPz[i] - p.d2_rest[i] / s.dd2_dPz[i]
    rows.extend([tie, -tie]); rhs.extend([off, -off])
    names.extend([f"seg{i + 1}: d1/d2 tied by Pz (Eq. 8)"] * 2)
    for sx in (1.0, -1.0):
        for sy in (1.0, -1.0):
            r = np.zeros(NQ)
            r[b + 1], r[b + 2] = sx, sy
            rows.append(r); rhs.append(np.sqrt(2.0) * p.max_bending[i])
            names.append(f"seg{i + 1}: bending magnitude (Table I)")
    return rows, rhs, names


@dataclass(frozen=True)
class ReachableLimits:
    """The constant parts of the limits relative to the current state (:func:`reachable_limits`).

    ``G_q = [0 | G_P J_a⁺]`` is the input polytope through the pseudoinverse of J_a in q-space and
    ``ties`` the d1/d2 rows tied by Pz; :meth:`at` adds the right-hand side of one state.
    """

    G: np.ndarray  # (rows, 21): G_q stacked on ties
    G_q: np.ndarray
    G_P: np.ndarray
    h_P: np.ndarray  # [Pa]
    ties: np.ndarray
    lb: np.ndarray
    ub: np.ndarray
    names: list[str]

    def at(self, q_n: np.ndarray, P: np.ndarray) -> ConfigLimits:
        """The limits around configuration ``q_n`` (21,) with equivalent inputs ``P`` (12,) [Pa] applied;
        the bounds and G are the constant (read-only) arrays, shared, only h is new."""
        k = self.h_P.size
        h = np.empty(k + self.ties.shape[0])
        head = np.subtract(self.h_P, self.G_P @ P, out=h[:k])  # h_P − G_P P + G_q q_n, then ties q_n
        head += self.G_q @ q_n
        np.matmul(self.ties, q_n, out=h[k:])
        return ConfigLimits(self.lb, self.ub, self.G, h, self.names)


def reachable_limits(params: HPNParams, torsion: bool, J_a: np.ndarray,
                     polytope: tuple[np.ndarray, np.ndarray], polytope_names: list[str],
                     torsion_limit: float = np.pi / 2) -> ReachableLimits:
    """Limits of configurations reachable from a state, for bounded IK (built once per arm).

    A configuration q is reachable from (q_n, P) when q_arm − q_n,arm = J_a ΔP (Eq. 8) with P + ΔP
    inside the chamber-pressure polytope (G_P, h_P) = ``polytope``. Rows: the polytope through J_a⁺,
    and d1/d2 tied by Pz relative to q_n (as two inequalities); bounds: the PRA stroke, and the
    torsion coordinates within ±``torsion_limit`` [rad] (pinned at zero when ``torsion`` is False).
    """
    G_P, h_P = polytope
    Jp = np.linalg.pinv(J_a)  # (12, 20)
    G = np.zeros((G_P.shape[0], NQ))
    G[:, 1:] = G_P @ Jp
    s = params.slopes
    ties = np.zeros((2 * N_SEG, NQ))
    for i in range(N_SEG):
        b = 1 + Q_PER_SEG * i
        ties[2 * i, b], ties[2 * i, b + 4] = 1.0 / s.dd1_dPz[i], -1.0 / s.dd2_dPz[i]
        ties[2 * i + 1] = -ties[2 * i]
    names = list(polytope_names) + [f"seg{i + 1}: d1/d2 tied by Pz (Eq. 8)"
                                    for i in range(N_SEG) for _ in range(2)]
    lb = np.full(NQ, -np.inf)
    ub = np.full(NQ, np.inf)
    lb[0], ub[0] = params.pra.stroke
    lb[TORSION_IDX], ub[TORSION_IDX] = -torsion_limit, torsion_limit
    if not torsion:
        lb[TORSION_IDX] = ub[TORSION_IDX] = 0.0
    lb.flags.writeable = ub.flags.writeable = False  # shared by every ConfigLimits that at() forms
    return ReachableLimits(np.vstack([G, ties]), G, G_P, h_P, ties, lb, ub, names)
