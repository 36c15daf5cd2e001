"""The whole-body QP of System A (:mod:`.whole_body`) on DAQP arrays formed once per row layout.

:meth:`WholeBodyQP.problem <qpsoft.control.aerial.whole_body.WholeBodyQP.problem>` stacks the
cycle's tasks and limits with :func:`~qpsoft.control.limits.build_qp`, in the order [EE, base,
posture, regularisation] for the objective and [thrust polygons, (arm lock), (tilt sectors),
workspace box] for the rows G z ≤ h, A z = b the base dynamics (Eq. 10), the servo box as bounds.
:class:`WholeBodyForms` writes the same numbers, formed by the same expressions in the same order,
straight into the :class:`~.daqp_direct.CycleDaqpForm` of the layout: the constant rows (thrust
polygons, arm lock, the zero blocks) stay as the first cycle of the layout loaded them, so a cycle
writes only what changes. DAQP therefore sees the arrays of the stacked problem and returns the same
z bit for bit (``tests/test_aerial_fast_paths.py`` checks the arrays).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ...solvers import QPProblem
from .daqp_direct import CycleDaqpForm
from .wb_limits import ARM, BaseDynamicsEquality, EmbeddedRows, ServoAccelerationBounds, WorkspaceBox

if TYPE_CHECKING:
    from .whole_body import WholeBodyQP


@dataclass(frozen=True)
class CycleTerms:
    """What changes from cycle to cycle in the whole-body QP (SI, z = [a_B, ω̇_B, q̈_D, f]).

    Attributes:
        ee_rows: M of the EE task (3, N_Z); a_E: its target [m/s²] (F_W).
        posture_target: the posture task's q̈ [rad/s²].
        d0, D: the affine coupling wrench δ = δ₀ + D z[0:9] [N, N m].
        dynamics: Eq. (10) as equality rows; servo: the servo box (or the arm lock's rows).
        sector: the tilt-rate sector rows or None; workspace: the workspace box or None.
    """

    ee_rows: np.ndarray
    a_E: np.ndarray
    posture_target: np.ndarray
    d0: np.ndarray
    D: np.ndarray
    dynamics: BaseDynamicsEquality
    servo: ServoAccelerationBounds | EmbeddedRows
    sector: EmbeddedRows | None
    workspace: WorkspaceBox | None


class WholeBodyForms:
    """One :class:`~.daqp_direct.CycleDaqpForm` per row layout (arm locked or not, tilt sector or
    not; workspace rows always: the QP without them is the rare fallback, stacked and solved in full).

    Args:
        qp: the whole-body QP whose fixed tasks and thrust polygons the forms hold.
    """

    def __init__(self, qp: WholeBodyQP) -> None:
        self._qp = qp
        self._forms: dict[tuple[bool, bool], tuple[CycleDaqpForm, np.ndarray]] = {}
        self._c_reg = qp._reg.linear(qp._reg.target)  # the regularisation's target is fixed

    def solve(self, t: CycleTerms, qdd_star: np.ndarray, template: Callable[[], QPProblem]) -> np.ndarray | None:
        """z of the cycle's QP, or None where :meth:`DaqpForm.solve` finds no acceptable solution;
        ``template``: the stacked problem, formed the first time a layout is met."""
        key = (isinstance(t.servo, EmbeddedRows), t.sector is not None)
        entry = self._forms.get(key)
        if entry is None:
            form = CycleDaqpForm(template())
            self._forms[key] = (form, form.h.copy())
        else:
            form = entry[0]
            self._load(form, entry[1], t, qdd_star)
        return form.solve()

    def _load(self, form: CycleDaqpForm, h: np.ndarray, t: CycleTerms, qdd_star: np.ndarray) -> None:
        """Write the cycle's terms into ``form`` (``h``: its right-hand side buffer, constant rows set)."""
        qp = self._qp
        w_E = qp._ee_weights
        WM = w_E[:, None] * t.ee_rows  # LeastSquaresTask.weighted_matrix
        np.add(np.dot(WM.T, WM), qp._base_task.gram, out=form.H)  # build_qp's sum, task by task
        form.H += qp._posture_task.gram
        form.H += qp._reg.gram
        c = np.dot(-WM.T, w_E * t.a_E) + qp._base_task.linear(qdd_star)
        c = c + qp._posture_task.linear(t.posture_target)
        form.f[:] = c + self._c_reg
        row = form.m_G
        if t.workspace is not None:  # its rows outside q̈_D are zero, as loaded
            block, h_ws = t.workspace.rows()
            row -= h_ws.size
            form.G[row:, ARM] = block
            h[row:] = h_ws
        if t.sector is not None:
            row -= t.sector.h.size
            form.G[row:row + t.sector.h.size] = t.sector.G
            h[row:row + t.sector.h.size] = t.sector.h
        form.set_h(h)
        form.A[:] = t.dynamics.E
        form.set_b(t.dynamics.e)
        if isinstance(t.servo, ServoAccelerationBounds):  # its bounds outside q̈_D are ±∞, as loaded
            lo, hi = t.servo.bounds()
            form.set_bounds_of(ARM, lo, hi)
