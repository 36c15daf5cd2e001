"""Regulation metrics of seed 000, Sec. V-A (Table II), computed from error time series.

For each trial (one method on one target): overshoot = max_t e(t) − e(0), clipped at zero;
steady-state error = mean over the final 5 s; high-accuracy failure = not (e_p ≤ 5 mm and
e_R ≤ 2°) at t = 30 s. Across targets: mean ± sample standard deviation, and the joint threshold
time T_{a mm/b°} = the first time both across-target mean error curves enter and stay below a mm
and b°.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np


@dataclass(frozen=True)
class TrialMetrics:
    overshoot_mm: float
    overshoot_deg: float
    steady_mm: float
    steady_deg: float
    final_mm: float
    final_deg: float
    fail_5mm_2deg: bool
    fail_2mm_1deg: bool

    def as_dict(self) -> dict[str, float | bool]:
        return asdict(self)


def overshoot(e: np.ndarray) -> float:
    """max_t e(t) − e(0), clipped at zero (e[0] is the error at t = 0)."""
    return float(max(0.0, np.max(e) - e[0]))


def steady_state(t: np.ndarray, e: np.ndarray, window_s: float = 5.0) -> float:
    """Mean error over the final ``window_s`` seconds."""
    return float(np.mean(e[t >= t[-1] - window_s + 1e-9]))


def trial_metrics(t: np.ndarray, e_pos_mm: np.ndarray, e_rot_deg: np.ndarray, t_eval: float = 30.0) -> TrialMetrics:
    """Table II metrics of one trial; ``t[0] = 0`` holds the initial error."""
    t = np.asarray(t, float)
    k = int(np.argmin(np.abs(t - t_eval)))
    fp, fr = float(e_pos_mm[k]), float(e_rot_deg[k])
    return TrialMetrics(overshoot(e_pos_mm), overshoot(e_rot_deg), steady_state(t[: k + 1], e_pos_mm[: k + 1]),
                        steady_state(t[: k + 1], e_rot_deg[: k + 1]), fp, fr,
                        not (fp <= 5.0 and fr <= 2.0), not (fp <= 2.0 and fr <= 1.0))


def threshold_time(t: np.ndarray, mean_pos_mm: np.ndarray, mean_rot_deg: np.ndarray, a_mm: float,
                   b_deg: float) -> float:
    """First time both mean curves enter and remain below (a mm, b°); ``inf`` if they never do."""
    ok = (mean_pos_mm < a_mm) & (mean_rot_deg < b_deg)
    if not ok[-1]:
        return float("inf")
    bad = np.flatnonzero(~ok)
    k = 0 if bad.size == 0 else int(bad[-1]) + 1
    return float(t[k])


def mean_std(x: np.ndarray) -> tuple[float, float]:
    """Mean and sample standard deviation (ddof = 1; 0 for a single value)."""
    x = np.asarray(x, float)
    return float(np.mean(x)), float(np.std(x, ddof=1)) if x.size > 1 else 0.0
