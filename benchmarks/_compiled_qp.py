"""The recorded QPs solved inside generated C code: what the QP solves would cost with no Python.

For each problem shape, a dense ``casadi.conic(..., "daqp", ...)`` is code-generated and compiled
against the DAQP headers and static library that the CasADi wheel ships (``casadi/include/daqp``,
``casadi/libdaqpstat.a``), loaded with ``casadi.external`` and called through preallocated buffers,
so a call is DAQP's set-up and solve plus the copies of CasADi's interface. That DAQP is CasADi's
bundled version, not the ``daqp`` package the controller calls; its primal tolerance is set to 1e-9,
at which its solutions of these problems agree with the package's (at its default of 1e-6 some came
back outside a unit-norm row). A benchmark-only measurement: the controller does not use this path.
"""

from __future__ import annotations

import os
import subprocess
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np

from qpsoft.compiled import CFLAGS, _compiler  # the package's own compile settings and compiler search

from _timing import fastest_call_s

INF = 1e30
OPTIONS = {"error_on_fail": False, "daqp": {"primal_tol": 1e-9}}


class CompiledQP:
    """One dense QP shape (n variables, m rows) as a compiled CasADi function of (H, g, A, lbx, ubx,
    lba, uba), evaluated in place in its own buffers."""

    def __init__(self, n: int, m: int, folder: Path, cc: str) -> None:
        solver = ca.conic("qp", "daqp", {"h": ca.Sparsity.dense(n, n), "a": ca.Sparsity.dense(m, n)}, OPTIONS)
        ins = [ca.MX.sym(k, *s) for k, s in (("H", (n, n)), ("g", (n, 1)), ("A", (m, n)), ("lbx", (n, 1)),
                                            ("ubx", (n, 1)), ("lba", (m, 1)), ("uba", (m, 1)))]
        x = solver(h=ins[0], g=ins[1], a=ins[2], lbx=ins[3], ubx=ins[4], lba=ins[5], uba=ins[6])["x"]
        name = f"qp_{n}_{m}"
        f = ca.Function(name, ins, [x])
        cg = ca.CodeGenerator(f"{name}.c", {"with_header": False})
        cg.add(f)
        cg.generate(str(folder) + os.sep)
        root = Path(ca.__file__).parent
        so = folder / f"{name}.so"
        subprocess.run([cc, *CFLAGS, str(folder / f"{name}.c"), "-o", str(so),
                        f"-I{root / 'include'}", str(root / "libdaqpstat.a"), "-lm"],
                       check=True, capture_output=True, timeout=600)
        self.function = ca.external(name, str(so))
        self.args = [np.zeros(n * n), np.zeros(n), np.zeros(m * n), np.zeros(n), np.zeros(n), np.zeros(m), np.zeros(m)]
        self.x = np.zeros(n)
        self._buf, self._eval = self.function.buffer()
        for k, a in enumerate(self.args):
            self._buf.set_arg(k, memoryview(a))
        self._buf.set_res(0, memoryview(self.x))
        self.n, self.m = n, m

    def load(self, problem: tuple[np.ndarray, ...]) -> None:
        """Write one recorded ``daqp.solve`` problem (H, f, A, b_upper[, b_lower[, sense]]) into the
        buffers: the first n entries of the bounds are the variables' bounds when there are n + m."""
        H, f, A, bu = problem[:4]
        bl = problem[4] if len(problem) > 4 else np.full(bu.size, -INF)
        n, m = self.n, self.m
        simple = bu.size == n + m
        self.args[0][:] = H.ravel(order="F")
        self.args[1][:] = f
        self.args[2][:] = A.ravel(order="F")
        self.args[3][:] = bl[:n] if simple else -INF
        self.args[4][:] = bu[:n] if simple else INF
        self.args[5][:] = np.maximum(bl[-m:], -INF) if m else 0.0
        self.args[6][:] = bu[-m:] if m else 0.0

    def solve_time_s(self, repeat: int) -> float:
        """The fastest of ``repeat`` evaluations at the loaded problem [s]."""
        return fastest_call_s(self._eval, repeat)


def compiled_solve_times(problems: list[tuple[np.ndarray, ...]], repeat: int) -> np.ndarray | None:
    """Each recorded problem's fastest compiled solve [s], or ``None`` where there is no C compiler
    or this CasADi lacks DAQP's headers or library."""
    cc = _compiler()
    root = Path(ca.__file__).parent
    if cc is None or not (root / "libdaqpstat.a").is_file() or not (root / "include" / "daqp" / "api.h").is_file():
        return None
    shapes: dict[tuple[int, int], CompiledQP] = {}
    times = np.zeros(len(problems))
    with tempfile.TemporaryDirectory() as tmp:
        for i, p in enumerate(problems):
            key = (p[0].shape[0], p[2].shape[0])
            if key not in shapes:
                try:
                    shapes[key] = CompiledQP(*key, Path(tmp), cc)
                except (OSError, subprocess.SubprocessError, RuntimeError):
                    return None
            qp = shapes[key]
            qp.load(p)
            times[i] = qp.solve_time_s(repeat)
    return times
