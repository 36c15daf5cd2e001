"""Desired motion of System A (seed 001): the reference at one instant and the helpers that build it.

Frames and units: world F_W (z up), base F_B, delta F_D; SI throughout (m, rad, s).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ...errors import InputError
from ...lie import as_rotation
from ...robots.delta import DeltaMount


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b for 3-vectors (np.cross costs tens of microseconds per call; this loop runs at 200 Hz)."""
    a0, a1, a2 = a.tolist()
    b0, b1, b2 = b.tolist()
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


@dataclass(frozen=True)
class AerialReference:
    """Desired motion at one instant (SI): EE point in F_W and the base pose and its derivatives.

    Attributes:
        p_E, v_E, a_E: EE position [m], velocity [m/s], acceleration [m/s²] in F_W.
        p_B, v_B, a_B: base position, velocity, acceleration in F_W.
        R_B: base attitude W_R_B^d.
        omega_B, domega_B: base body rate [rad/s] and its derivative [rad/s²], in F_B^d.
    """

    p_E: np.ndarray
    v_E: np.ndarray
    a_E: np.ndarray
    p_B: np.ndarray
    v_B: np.ndarray
    a_B: np.ndarray
    R_B: np.ndarray
    omega_B: np.ndarray
    domega_B: np.ndarray

    def __post_init__(self) -> None:
        for name in ("p_E", "v_E", "a_E", "p_B", "v_B", "a_B", "omega_B", "domega_B"):
            a = np.asarray(getattr(self, name), dtype=float)
            if a.shape != (3,):
                raise InputError(f"reference {name} must have shape (3,), got {a.shape}")
            if not np.all(np.isfinite(a)):
                raise InputError(f"reference {name} contains NaN or inf: {a}")
            object.__setattr__(self, name, a)
        object.__setattr__(self, "R_B", as_rotation(self.R_B, "reference R_B"))

    @classmethod
    def hover(cls, p_B: Any, R_B: Any, p_E: Any) -> AerialReference:
        """A base at rest at (p_B, R_B) with the EE held at p_E."""
        z = np.zeros(3)
        return cls(np.asarray(p_E, float), z, z, np.asarray(p_B, float), z, z, np.asarray(R_B, float), z, z)


def relative_ee_motion(mount: DeltaMount, ref: AerialReference) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Planned EE position, velocity and acceleration in F_D [m, m/s, m/s²] from the reference.

    With d = R_Bᵀ(p_E − p_B) (Eq. 3 solved for B_p_E) and Ṙ_B = R_B [ω]×:
    ḋ = R_Bᵀ Δv − ω × d,  d̈ = R_Bᵀ Δa − 2 ω × R_Bᵀ Δv − ω̇ × d + ω × (ω × d).
    """
    R, w, dw = ref.R_B, ref.omega_B, ref.domega_B
    d = np.dot(R.T, ref.p_E - ref.p_B)
    dv = np.dot(R.T, ref.v_E - ref.v_B)
    d_dot = dv - cross3(w, d)
    d_ddot = np.dot(R.T, ref.a_E - ref.a_B) - 2.0 * cross3(w, dv) - cross3(dw, d) + cross3(w, cross3(w, d))
    RD = mount.R_D.T
    return np.dot(RD, d - mount.p_D), np.dot(RD, d_dot), np.dot(RD, d_ddot)


def base_reference_for_ee(mount: DeltaMount, nominal_point: Any, p_E: Any, v_E: Any, a_E: Any, R_B: Any,
                          omega_B: Any, domega_B: Any) -> AerialReference:
    """Base trajectory that keeps the EE reference at the nominal point of the arm's workspace
    (Sec. V, footnote 6): p_B = p_E − R_B r with r = B_p_D + B_R_D p_nom, differentiated exactly."""
    R = as_rotation(R_B, "R_B")
    w, dw = np.asarray(omega_B, float), np.asarray(domega_B, float)
    r = mount.p_D + mount.R_D @ np.asarray(nominal_point, float)
    p_E, v_E, a_E = (np.asarray(x, float) for x in (p_E, v_E, a_E))
    p_B = p_E - R @ r
    v_B = v_E - R @ cross3(w, r)
    a_B = a_E - R @ (cross3(dw, r) + cross3(w, cross3(w, r)))
    return AerialReference(p_E, v_E, a_E, p_B, v_B, a_B, R, w, dw)
