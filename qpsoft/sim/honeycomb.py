"""The honeycomb's static response to its chamber pressures, per fabricated unit (DESIGN §5).

Each segment's four airbag arrays (Sec. II-B) push on the TPU honeycomb at their azimuths φ_j with
effective areas A_j on the lever arm r. The generalized forces are::

    M = Σ_j p_j A_j r [sin φ_j, −cos φ_j],   F = Σ_j p_j A_j              (bending moment, axial force)

and the rest shape is their balance on the segment's own stiffness. The pressurised airbags
pre-tension the frame, which raises its bending and torsional stiffness (k(p̄) = k_ref (1 + c (p̄ −
p_ref)/p_ref), p̄ the area-weighted mean); the axial force is the airbags' own push, balanced on the
honeycomb's axial stiffness alone. The cell walls harden as they straighten::

    θ_b = (M_ref/k_b) tanh(a |M|/M_ref)/a · M/|M|,   ε = (F_ref/(k_a L)) tanh(a_e F/F_ref)/a_e
    θ_z = tan β · ε L / r + χ |θ_b|²                                      (helical cells: twist coupling)

with M_ref = p_max A r (one chamber full) and F_ref = 4 p_max A. The printed cells lean by the helix
angle β, so extension twists the segment, and bending twists it by χ |θ_b|². Every unit differs a
little (:func:`fabricate`): chamber azimuths, areas, stiffnesses and β scatter with the robot seed.
The TPU adds rate-independent hysteresis (a play operator) and slow creep on the rest coordinates
(:class:`RestMemory`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .chambers import ChamberPlantParams, airbag_area

N_CHAMBERS_PER_SEG = 4
REST_COORDINATES = ("theta_x", "theta_y", "elongation", "twist")  # columns of a segment rest state


@dataclass(frozen=True)
class HoneycombParams:
    """Twist coupling, fabrication scatter, hysteresis and creep of the honeycomb (SI).

    Attributes:
        helix_angle: [rad] β, mean cell lean of a printed segment.
        bend_twist_coupling: [rad/rad²] χ.
        robot_seed: seed of the simulated unit's fabrication scatter (not of the noise).
        azimuth_scatter: [rad] σ of each chamber's azimuth offset.
        area_scatter: [-] relative σ of each chamber's effective area.
        stiffness_scatter: [-] relative σ of each segment's bending, torsion and axial stiffness.
        helix_scatter: [rad] σ of each segment's β.
        play_bending: [rad] half-width of the play operator on bending and twist.
        play_elongation: [m] half-width of the play operator on the segment extension.
        creep_ratio: [-] creep strain / elastic strain after a long hold.
        creep_time_constant: [s] τ_c of the first-order creep.
    """

    helix_angle: float
    bend_twist_coupling: float
    robot_seed: int
    azimuth_scatter: float
    area_scatter: float
    stiffness_scatter: float
    helix_scatter: float
    play_bending: float
    play_elongation: float
    creep_ratio: float
    creep_time_constant: float


@dataclass(frozen=True)
class FabricatedUnit:
    """One simulated robot: the as-built chamber layout and stiffness factors.

    Attributes:
        azimuth: [rad] (n_seg, 4) chamber azimuths; area: [m²] (n_seg, 4) effective areas;
        lever_arm: [m] (n_seg,); stiffness: [-] (n_seg, 3) factors on [bending, torsion, axial];
        helix: [rad] (n_seg,) cell lean; nominal_area: [m²] (n_seg,) π s²/4 of Table I;
        load_weights: (n_seg, 4, 3) generalized force per unit chamber pressure [A r sin φ, −A r cos φ, A].
    """

    azimuth: np.ndarray
    area: np.ndarray
    lever_arm: np.ndarray
    stiffness: np.ndarray
    helix: np.ndarray
    nominal_area: np.ndarray

    load_weights: np.ndarray


def fabricate(azimuth: np.ndarray, airbag_size: np.ndarray, ch: ChamberPlantParams,
              hc: HoneycombParams) -> FabricatedUnit:
    """The unit built with ``hc.robot_seed``: nominal layout (azimuths (4,) [rad], Table I airbag
    sizes (n_seg,) [m]) plus Gaussian fabrication scatter. Same seed, same unit."""
    rng = np.random.default_rng(hc.robot_seed)
    n_seg = len(airbag_size)
    shape = (n_seg, N_CHAMBERS_PER_SEG)
    nominal = airbag_area(airbag_size)
    az = np.broadcast_to(azimuth, shape) + rng.normal(0.0, hc.azimuth_scatter, shape)
    area = nominal[:, None] * (1.0 + rng.normal(0.0, hc.area_scatter, shape))
    stiffness = 1.0 + rng.normal(0.0, hc.stiffness_scatter, (n_seg, 3))
    helix = hc.helix_angle + rng.normal(0.0, hc.helix_scatter, n_seg)
    lever_arm = np.asarray(ch.lever_arm, dtype=float)
    ar = area * lever_arm[:, None]
    weights = np.stack([ar * np.sin(az), -ar * np.cos(az), area], axis=2)
    return FabricatedUnit(az, area, lever_arm, stiffness, helix, nominal, weights)


def generalized_forces(p: np.ndarray, unit: FabricatedUnit) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(M (n_seg, 2) [N·m] about x and y, F (n_seg,) [N], p̄ (n_seg,) [Pa]) from the chamber
    pressures p (16,) [Pa], segment-major (the bending moment and axial force of the module text)."""
    loads = np.einsum("sj,sjk->sk", p.reshape(unit.area.shape), unit.load_weights)
    return loads[:, :2], loads[:, 2], loads[:, 2] / unit.area.sum(axis=1)


def hardening(u: np.ndarray, a: float) -> np.ndarray:
    """tanh(a u)/a: unit slope at 0, the secant falling to tanh(a)/a at u = 1 (cell walls straighten)."""
    return np.tanh(a * u) / a


@dataclass(frozen=True)
class RestModel:
    """The balance of the module text for one unit, with its constant factors gathered once (it is
    evaluated at every motion-capture frame).

    Attributes:
        loads: (3 n_seg, 16) generalized forces [M_x, M_y, F] per segment per unit chamber pressure;
        inv_area: [1/m²] (n_seg,) 1 / Σ_j A_j (area-weighted mean pressure);
        m_ref, f_ref: [N·m, N] (n_seg,) one chamber full, all four full;
        theta_gain: [rad] (n_seg,) M_ref/(k_b a_b) (divided by the pressure scale at run time);
        elong_gain: [-] (n_seg,) F_ref/(k_a L a_e); twist_gain: [rad] (n_seg,) tan β · L / r;
        p_ref: [Pa]; pressure_gain: c of k(p̄); a_bend, a_axial: hardening; chi: [rad/rad²].
    """

    loads: np.ndarray
    inv_area: np.ndarray
    m_ref: np.ndarray
    f_ref: np.ndarray
    theta_gain: np.ndarray
    elong_gain: np.ndarray
    twist_gain: np.ndarray
    p_ref: float
    pressure_gain: float
    a_bend: float
    a_axial: float
    chi: float
    per_segment: tuple[list[float], ...] = ()  # (inv_area, m_ref, f_ref, theta_gain, elong_gain, twist_gain)

    def __post_init__(self) -> None:
        fields = (self.inv_area, self.m_ref, self.f_ref, self.theta_gain, self.elong_gain, self.twist_gain)
        object.__setattr__(self, "per_segment", tuple(np.asarray(v, dtype=float).tolist() for v in fields))


def rest_model(unit: FabricatedUnit, k_bend: np.ndarray, k_axial: np.ndarray, length: np.ndarray, p_max: float,
               p_ref: float, pressure_gain: float, a_bend: float, a_axial: float, chi: float) -> RestModel:
    """The :class:`RestModel` of ``unit``.

    Args:
        k_bend: [N·m/rad] and k_axial: [N/m] (n_seg,) reference stiffnesses of this unit;
        length: [m] (n_seg,); p_max, p_ref: [Pa] chamber range top and stiffness reference;
        pressure_gain: c of k(p̄); a_bend, a_axial: hardening; chi: [rad/rad²] bend–twist coupling.
    """
    n_seg = unit.area.shape[0]
    loads = np.zeros((3 * n_seg, n_seg * N_CHAMBERS_PER_SEG))
    for s in range(n_seg):
        loads[3 * s:3 * s + 3, N_CHAMBERS_PER_SEG * s:N_CHAMBERS_PER_SEG * (s + 1)] = unit.load_weights[s].T
    length = np.asarray(length, dtype=float)
    m_ref = p_max * unit.nominal_area * unit.lever_arm
    f_ref = N_CHAMBERS_PER_SEG * p_max * unit.nominal_area
    return RestModel(loads=loads, inv_area=1.0 / unit.area.sum(axis=1), m_ref=m_ref, f_ref=f_ref,
                     theta_gain=m_ref / (k_bend * a_bend), elong_gain=f_ref / (k_axial * length * a_axial),
                     twist_gain=np.tan(unit.helix) * length / unit.lever_arm, p_ref=p_ref,
                     pressure_gain=pressure_gain, a_bend=a_bend, a_axial=a_axial, chi=chi)


def segment_rest(p: np.ndarray, model: RestModel) -> tuple[np.ndarray, np.ndarray]:
    """Rest state (n_seg, 4) [θx, θy [rad], ε [-], θz [rad]] and bending/torsion stiffness scale
    (n_seg,) of the chamber pressures p (16,) [Pa] (the balance of the module text)::

        k(p̄) = k_ref (1 + c (p̄ − p_ref)/p_ref),   θ_b = (M_ref/k_b) tanh(a |M|/M_ref)/a · M/|M|,
        ε = (F_ref/(k_a L)) tanh(a_e F/F_ref)/a_e,   θ_z = tan β · ε L / r + χ |θ_b|²

    It runs at every motion-capture frame on four segments, so the products and quotients are taken
    on Python floats (IEEE double, the same roundings as NumPy's element-wise operations) and only
    the generalized forces, |M| and the two tanh are NumPy calls, as they were.
    """
    loads = model.loads @ p
    mag = np.hypot(loads[0::3], loads[1::3]).tolist()
    ld = loads.tolist()
    a_bend, a_axial, p_ref, gain, chi = model.a_bend, model.a_axial, model.p_ref, model.pressure_gain, model.chi
    inv_area, m_ref, f_ref, theta_gain, elong_gain, twist_gain = model.per_segment
    n = len(mag)
    u = [a_bend * mag[s] / m_ref[s] for s in range(n)] + [a_axial * ld[3 * s + 2] / f_ref[s] for s in range(n)]
    th = np.tanh(u).tolist()
    rest, scale = [], []
    for s in range(n):
        mx, my, force = ld[3 * s], ld[3 * s + 1], ld[3 * s + 2]
        k = 1.0 + gain * (force * inv_area[s] - p_ref) / p_ref
        theta = theta_gain[s] / k * th[s]
        inv_mag = theta / (mag[s] if mag[s] > 0.0 else 1.0)  # θ_b along M/|M|
        elong = elong_gain[s] * th[n + s]
        rest += (mx * inv_mag, my * inv_mag, elong, twist_gain[s] * elong + chi * theta * theta)
        scale.append(k)
    return np.array(rest).reshape(n, 4), np.array(scale)


def play(y: np.ndarray, x: np.ndarray, width: np.ndarray) -> np.ndarray:
    """Play (backlash) operator: y follows x only once |x − y| exceeds ``width`` (rate-independent
    hysteresis, the loop's area ∝ width)."""
    return np.minimum(np.maximum(y, x - width), x + width)


class RestMemory:
    """TPU hysteresis (play operator) and creep on the segment rest states (n_seg, 4)::

        y = play(y, r, w),   ċ = (ρ y − c)/τ_c,   r_eff = y + c          (hysteresis + creep)

    Args:
        hc: widths and creep constants; length: [m] (n_seg,) converts the elongation width to strain.
    """

    def __init__(self, hc: HoneycombParams, length: np.ndarray) -> None:
        strain = hc.play_elongation / np.asarray(length, dtype=float)
        bend = np.full(len(length), hc.play_bending)
        self.width = np.column_stack([bend, bend, strain, bend])  # columns of REST_COORDINATES
        self.ratio = hc.creep_ratio
        self.tau = hc.creep_time_constant
        self.y = np.zeros_like(self.width)
        self.c = np.zeros_like(self.width)
        self._gain_dt, self._gain = math.nan, 0.0

    def reset(self, rest: np.ndarray) -> None:
        """Settled at ``rest`` after a long hold: no play offset, full creep."""
        self.y = rest.copy()
        self.c = self.ratio * rest

    def restore(self, play_state: np.ndarray, creep_state: np.ndarray) -> None:
        """Continue from a recorded memory (``y``, ``c`` of :meth:`update`, each (n_seg, 4)): the
        state a run left, so a trial reset to a settled robot starts where that robot was.

        Raises:
            InputError: a shape other than (n_seg, 4) or a non-finite entry.
        """
        y, c = np.asarray(play_state, dtype=float), np.asarray(creep_state, dtype=float)
        for name, a in (("play state", y), ("creep state", c)):
            if a.shape != self.width.shape or not np.isfinite(a).all():
                raise InputError(f"TPU memory {name}: expected finite values of shape {self.width.shape}, "
                                 f"got shape {a.shape}")
        self.y, self.c = y.copy(), c.copy()

    def update(self, rest: np.ndarray, dt: float) -> np.ndarray:
        """Advance ``dt`` [s] with the static rest state ``rest``; returns the effective rest state."""
        self.y = play(self.y, rest, self.width)
        self.c = self.c + self.creep_gain(dt) * (self.ratio * self.y - self.c)
        return self.y + self.c

    def creep_gain(self, dt: float) -> float:
        """γ = 1 − e^(−dt/τ_c) of a step of ``dt`` [s] (1 without creep lag), kept for the last dt
        (frames are regular)."""
        if dt != self._gain_dt:
            self._gain_dt, self._gain = dt, (1.0 if self.tau <= 0.0 else -math.expm1(-dt / self.tau))
        return self._gain
