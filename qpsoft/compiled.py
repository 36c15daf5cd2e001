"""Compiled CasADi functions with a low-overhead numpy call path.

A CasADi ``Function`` called from numpy costs ~10–20 µs per call in argument conversion alone, more
than the arithmetic of a whole FK + Jacobian. :class:`FastFunction` removes that overhead: it packs
one dense input and one dense output into preallocated numpy buffers (``Function.buffer``) and, when
a C compiler is available, generates C code once, compiles it to a shared library kept in a cache
folder keyed by the code's hash, and loads it with ``casadi.external``. Without a compiler it falls
back to CasADi's virtual machine (same results, slower) and says so in :attr:`FastFunction.backend`.

:func:`compile_function` is the one compile path of the package: every CasADi function that runs
compiled (kinematics, arm dynamics, the aerial plant's step) goes through it.

Environment: ``QPSOFT_COMPILE=0`` disables compilation; ``QPSOFT_CACHE`` sets the cache folder
(default ``~/.cache/qpsoft``); ``CC`` picks the C compiler.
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

from .errors import InputError

log = logging.getLogger(__name__)

BACKEND_COMPILED = "compiled-c"
BACKEND_VM = "casadi-vm"
# -O2 without -ffast-math: the generated code keeps IEEE evaluation order, so compiled results equal
# the virtual machine's bit for bit
CFLAGS = ("-O2", "-fPIC", "-shared")


def cache_dir() -> Path:
    """Folder of the compiled shared libraries: ``$QPSOFT_CACHE`` or ``~/.cache/qpsoft``."""
    return Path(os.environ.get("QPSOFT_CACHE", Path.home() / ".cache" / "qpsoft"))


def _compiler() -> str | None:
    for cc in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if cc and shutil.which(cc):
            return cc
    return None


def _shared_library(f: ca.Function, cc: str) -> Path:
    """Generate C for ``f`` and compile it into the cache, once per code hash and CasADi version."""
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
            # built beside its final name and renamed: another process never loads a half-written file
            tmp_so = out_dir / f"{so.stem}.{os.getpid()}.so"
            subprocess.run([cc, *CFLAGS, str(Path(tmp, cname)), "-o", str(tmp_so), "-lm"],
                           check=True, capture_output=True, timeout=600)
            os.replace(tmp_so, so)
    return so


def compile_function(f: ca.Function) -> tuple[ca.Function, bool]:
    """``f`` compiled to C and loaded (cached by code hash), or ``f`` itself when compilation is off
    (``QPSOFT_COMPILE=0``) or no C compiler works. Returns (function, compiled?); the results are the same."""
    if os.environ.get("QPSOFT_COMPILE", "1") == "0":
        return f, False
    cc = _compiler()
    if cc is None:
        log.warning("no C compiler found; %s runs on the CasADi virtual machine", f.name())
        return f, False
    try:
        return ca.external(f.name(), str(_shared_library(f, cc))), True
    except (OSError, subprocess.SubprocessError, RuntimeError) as exc:
        log.warning("compiling %s failed (%s); using the CasADi virtual machine", f.name(), exc)
        return f, False


class FastFunction:
    """One dense vector in, one dense vector out, through preallocated buffers.

    Not thread-safe (one buffer per instance); use one instance per thread or process.
    """

    def __init__(self, f: ca.Function, compile: bool = True) -> None:
        if f.n_in() != 1 or f.n_out() != 1:
            raise InputError(f"{f.name()}: FastFunction wraps functions with exactly one input and one "
                             f"output, got {f.n_in()} and {f.n_out()}")
        if not (f.sparsity_in(0).is_dense() and f.sparsity_out(0).is_dense()):
            raise InputError(f"{f.name()}: input and output must be dense (wrap them in casadi.densify)")
        self.n_in = f.numel_in(0)
        self.n_out = f.numel_out(0)
        self.function, compiled = compile_function(f) if compile else (f, False)
        self.backend = BACKEND_COMPILED if compiled else BACKEND_VM
        self._bind()

    def _bind(self) -> None:
        """Fresh input and output buffers bound to the function."""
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

    def own_buffers(self) -> FastFunction:
        """The same compiled function with buffers of its own: a caller that writes its input in place
        (:attr:`input`, then :meth:`evaluate`) gets a copy that no other caller shares."""
        twin = object.__new__(FastFunction)
        twin.n_in, twin.n_out, twin.function, twin.backend = self.n_in, self.n_out, self.function, self.backend
        twin._bind()
        return twin

    @property
    def input(self) -> np.ndarray:
        """The input buffer (n_in,): written in place, it is what :meth:`evaluate` reads."""
        return self._in

    @property
    def output(self) -> np.ndarray:
        """The output buffer (n_out,) that every evaluation overwrites."""
        return self._out

    def evaluate(self) -> np.ndarray:
        """Evaluate at the input buffer as it is (no copy); returns the output buffer."""
        self._eval()
        return self._out
