"""Compiled CasADi functions with a low-overhead numpy call path.

A CasADi ``Function`` called from numpy costs ~10–20 µs per call in argument conversion alone, more
than the arithmetic of a whole FK + Jacobian. :class:`FastFunction` removes that overhead: it packs
one dense input and one dense output into preallocated numpy buffers (``Function.buffer``) and, when
a C compiler is available, generates C code once, compiles it to a shared library kept in a cache
folder keyed by the code's hash, and loads it with ``casadi.external``. Without a compiler it falls
back to CasADi's virtual machine (same results, slower) and says so in :attr:`FastFunction.backend`.

Environment: ``QPSOFT_COMPILE=0`` disables compilation; ``QPSOFT_CACHE`` sets the cache folder
(default ``~/.cache/qpsoft``).
"""

from __future__ import annotations

import hashlib
import logging
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np

log = logging.getLogger(__name__)


def cache_dir() -> Path:
    return Path(os.environ.get("QPSOFT_CACHE", Path.home() / ".cache" / "qpsoft"))


def _compiler() -> str | None:
    for cc in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if cc and shutil.which(cc):
            return cc
    return None


def compile_function(f: ca.Function) -> tuple[ca.Function, str]:
    """Compile ``f`` to C (cached by code hash) and load it; returns (function, backend name)."""
    if os.environ.get("QPSOFT_COMPILE", "1") == "0":
        return f, "casadi-vm"
    cc = _compiler()
    if cc is None:
        log.warning("no C compiler found; %s runs on the CasADi virtual machine", f.name())
        return f, "casadi-vm"
    try:
        with tempfile.TemporaryDirectory() as tmp:
            cname = f"{f.name()}.c"
            cg = ca.CodeGenerator(cname, {"with_header": False})
            cg.add(f)
            cg.generate(tmp + os.sep)
            code = Path(tmp, cname).read_bytes()
            digest = hashlib.sha1(code + ca.__version__.encode()).hexdigest()[:16]
            out_dir = cache_dir()
            out_dir.mkdir(parents=True, exist_ok=True)
            so = out_dir / f"{f.name()}_{digest}.so"
            if not so.is_file():
                tmp_so = Path(tmp, so.name)
                subprocess.run(
                    [cc, "-O2", "-fPIC", "-shared", str(Path(tmp, cname)), "-o", str(tmp_so), "-lm"],
                    check=True, capture_output=True, timeout=300,
                )
                shutil.move(str(tmp_so), so)  # atomic within one file system after the copy
        return ca.external(f.name(), str(so)), "compiled-c"
    except (OSError, subprocess.SubprocessError, RuntimeError) as exc:
        log.warning("compiling %s failed (%s); using the CasADi virtual machine", f.name(), exc)
        return f, "casadi-vm"


class FastFunction:
    """One dense vector in, one dense vector out, through preallocated buffers.

    Not thread-safe (one buffer per instance); use one instance per thread or process.
    """

    def __init__(self, f: ca.Function, compile: bool = True) -> None:
        if f.n_in() != 1 or f.n_out() != 1:
            raise ValueError("FastFunction wraps functions with exactly one input and one output")
        if not (f.sparsity_in(0).is_dense() and f.sparsity_out(0).is_dense()):
            raise ValueError(f"{f.name()}: input and output must be dense (wrap them in casadi.densify)")
        self.n_in = f.numel_in(0)
        self.n_out = f.numel_out(0)
        self.function, self.backend = compile_function(f) if compile else (f, "casadi-vm")
        self._in = np.zeros(self.n_in)
        self._out = np.zeros(self.n_out)
        buf, self._eval = self.function.buffer()
        buf.set_arg(0, memoryview(self._in))
        buf.set_res(0, memoryview(self._out))
        self._buf = buf  # keeps the buffer alive

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """Evaluate at x (n_in,); returns a view of the output buffer (copy it to keep it)."""
        self._in[:] = x
        self._eval()
        return self._out
