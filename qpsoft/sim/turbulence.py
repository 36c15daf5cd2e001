"""Air disturbance on the flying base: mean wind plus Dryden turbulence (MIL-F-8785C, low altitude).

The gust velocity is the output of the Dryden shaping filters driven by seeded white noise, with
Taylor's frozen-turbulence hypothesis turning the spatial spectra into temporal ones at the mean
wind speed V. Per axis (u along the mean wind, v across, w vertical), one-sided in ω [rad/s]:

    Φ_u(ω) = σ_u² (2 L_u / (π V)) / (1 + (L_u ω / V)²),
    Φ_v(ω) = σ_v² (L_v / (π V)) (1 + 3 (L_v ω / V)²) / (1 + (L_v ω / V)²)²   (same form for w),

each integrating to σ². Low-altitude scales and intensities (h in ft, MIL-F-8785C):
σ_w = 0.1 W20, σ_u / σ_w = σ_v / σ_w = 1 / (0.177 + 0.000823 h)^0.4, L_w = h / 2 (h in ft,
MIL-HDBK-1797 form), L_u = L_v = h / (0.177 + 0.000823 h)^1.2, for h ≥ 10 ft.

The filters are discretised exactly (matrix exponential of the shaping filter and Van Loan's
integral for the sampled noise covariance), so the sampled gust has the stated variance and, below
the Nyquist frequency, the stated spectrum at any step. The aerodynamic force on the base is the
quadratic drag ½ ρ C_D A |v_rel| v_rel of the air velocity relative to the base.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import block_diag, expm, solve_discrete_lyapunov

from ..errors import InputError

FT = 0.3048  # [m] per foot
MIN_ALTITUDE_FT = 10.0  # the low-altitude formulas hold from 10 ft up; lower altitudes use 10 ft


@dataclass(frozen=True)
class DrydenParams:
    """Intensities σ [m/s] and scale lengths L [m] of the (u, v, w) gusts, mean wind V [m/s] along
    ``heading`` [rad] (from the x axis of F_W), and the base's drag area C_D A [m²] in air of
    density ``air_density`` [kg/m³]."""

    sigma: np.ndarray
    scale: np.ndarray
    mean_wind: float
    heading: float
    drag_area: float
    air_density: float

    def __post_init__(self) -> None:
        if not self.mean_wind > 0:
            raise InputError(f"the Dryden filters need a mean wind > 0 m/s to advect the turbulence, got {self.mean_wind}")
        for name in ("sigma", "scale"):
            a = np.asarray(getattr(self, name), dtype=float)
            if a.shape != (3,) or np.any(a < 0) or not np.all(np.isfinite(a)):
                raise InputError(f"Dryden {name} must be a finite, non-negative (3,) array, got {a}")
            object.__setattr__(self, name, a)
        if np.any(self.scale <= 0):
            raise InputError(f"Dryden scale lengths must be > 0 m, got {self.scale}")

    @classmethod
    def low_altitude(cls, altitude_m: float, w20_m_s: float, mean_wind: float, heading: float = 0.0,
                     drag_area: float = 0.0, air_density: float = 1.225) -> DrydenParams:
        """MIL-F-8785C low-altitude intensities and scales at ``altitude_m`` for the wind W20 [m/s]
        at 20 ft (light turbulence: W20 = 15 kt)."""
        h = max(altitude_m / FT, MIN_ALTITUDE_FT)
        s_w = 0.1 * w20_m_s
        s_uv = s_w / (0.177 + 0.000823 * h) ** 0.4
        L_uv = h / (0.177 + 0.000823 * h) ** 1.2 * FT
        return cls(np.array([s_uv, s_uv, s_w]), np.array([L_uv, L_uv, 0.5 * h * FT]), mean_wind, heading,
                   drag_area, air_density)

    def psd(self, axis: int, omega: np.ndarray) -> np.ndarray:
        """The one-sided Dryden spectrum of gust axis 0 (u), 1 (v) or 2 (w) [(m/s)² per rad/s]."""
        s, L, V = self.sigma[axis], self.scale[axis], self.mean_wind
        x = (L * np.asarray(omega, dtype=float) / V) ** 2
        if axis == 0:
            return s ** 2 * 2.0 * L / (math.pi * V) / (1.0 + x)
        return s ** 2 * L / (math.pi * V) * (1.0 + 3.0 * x) / (1.0 + x) ** 2


def _shaping_filter(sigma: float, L: float, V: float, first_order: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, C) of a unit-white-noise state-space filter whose output has the Dryden spectrum."""
    T = L / V
    # unit white noise (two-sided PSD 1) gives the one-sided spectrum |H(jω)|² / π
    if first_order:  # H_u(s) = σ √(2T) / (1 + T s)
        return np.array([[-1.0 / T]]), np.array([[sigma * math.sqrt(2.0 / T)]]), np.array([[1.0]])
    # H_v(s) = σ √(T) (1 + √3 T s) / (1 + T s)² in controllable form; output C x
    A = np.array([[0.0, 1.0], [-1.0 / T ** 2, -2.0 / T]])
    B = np.array([[0.0], [1.0]])
    k = sigma * math.sqrt(1.0 / T) / T
    return A, B, np.array([[k, k * math.sqrt(3.0) * T]])


def _discretise(A: np.ndarray, B: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact transition Φ and the Cholesky factor of the sampled noise covariance (Van Loan)."""
    n = A.shape[0]
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n], M[:n, n:], M[n:, n:] = -A, B @ B.T, A.T
    E = expm(M * dt)
    Phi = E[n:, n:].T
    Q = Phi @ E[:n, n:]
    return Phi, np.linalg.cholesky(0.5 * (Q + Q.T))


class DrydenTurbulence:
    """Seeded Dryden gusts sampled every ``dt`` [s]: :meth:`step` returns the gust (u, v, w) [m/s]
    in the wind frame, :meth:`wind` the total wind in F_W and :meth:`drag_force` the force on the base."""

    def __init__(self, params: DrydenParams, dt: float, rng: np.random.Generator | None = None) -> None:
        if not dt > 0:
            raise InputError(f"turbulence step must be > 0 s, got {dt}")
        self.params, self.dt = params, float(dt)
        V = params.mean_wind
        # the three axes as one block-diagonal filter of 5 states (u: 1, v: 2, w: 2): one product per step
        parts = [_shaping_filter(params.sigma[a], params.scale[a], V, a == 0) for a in range(3)]
        disc = [_discretise(A, B, self.dt) for A, B, _ in parts]
        self._Phi = block_diag(*(d[0] for d in disc))
        self._Lq = block_diag(*(d[1] for d in disc))
        self._C = block_diag(*(C for _, _, C in parts))
        ch, sh = math.cos(params.heading), math.sin(params.heading)
        self._to_world = np.array([[ch, -sh, 0.0], [sh, ch, 0.0], [0.0, 0.0, 1.0]])
        self.reset(rng)

    def reset(self, rng: np.random.Generator | None = None) -> None:
        """Fresh gust state drawn from the stationary distribution of the filters (no start-up ramp)."""
        self.rng = rng if rng is not None else np.random.default_rng(0)
        P = _stationary_covariance(self._Phi, self._Lq)
        self._x = np.linalg.cholesky(P) @ self.rng.standard_normal(P.shape[0])

    def step(self) -> np.ndarray:
        """Advance one ``dt``; the gust (u, v, w) [m/s] in the wind frame."""
        self._x = self._Phi @ self._x + self._Lq @ self.rng.standard_normal(self._x.size)
        return self._C @ self._x

    def wind(self, gust: np.ndarray) -> np.ndarray:
        """Mean wind plus ``gust`` (wind frame) as an air velocity in F_W [m/s]."""
        return self._to_world @ (np.array([self.params.mean_wind, 0.0, 0.0]) + gust)

    def drag_force(self, wind_W: np.ndarray, v_W: np.ndarray) -> np.ndarray:
        """½ ρ C_D A |v_rel| v_rel [N] (F_W) of the air moving at ``wind_W`` past a base at ``v_W``."""
        rel = wind_W - v_W
        p = self.params
        return 0.5 * p.air_density * p.drag_area * float(np.linalg.norm(rel)) * rel


def _stationary_covariance(Phi: np.ndarray, Lq: np.ndarray) -> np.ndarray:
    """P = Φ P Φᵀ + Q of the sampled filter (discrete Lyapunov equation)."""
    P = solve_discrete_lyapunov(Phi, Lq @ Lq.T)
    return 0.5 * (P + P.T)
