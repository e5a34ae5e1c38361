"""The scene's artificial potential field, built symbolically in CasADi: the sum of every obstacle's term.

For an axis-aligned box the term is the paper's equation 1,

    U_box(p) = beta * prod_k sigma(gamma (p_k - lo_k)) * sigma(gamma (hi_k - p_k)),   sigma(s) = 1 / (1 + e^-s);

the other types give a sigmoid of a smooth distance. Each type writes its own terms (``apf/obstacles/<type>.py``,
``field_terms``); this module adds them up and builds the named functions once.

Every consumer (planners, smoother, plots) uses the same named :class:`casadi.Function` objects built here:
``U``, ``gradU``, ``hessU`` and the fused ``U_gradU``. They accept CasADi symbols (SX or MX), so the smoother
puts the very same expression into its nonlinear program, and numpy arrays at the boundary.
"""

from __future__ import annotations

import functools
import hashlib
import logging
import os
import platform
import shutil
import subprocess
import tempfile
import threading
from collections.abc import Sequence
from pathlib import Path
from typing import overload

import casadi as ca
import numpy as np

from apf.errors import ArgumentError, FieldError
from apf.obstacles import Obstacle
from apf.scene import Scene

__all__ = ["Field"]

log = logging.getLogger(__name__)


_MAX_BUFFERS = 256
"""Function buffers a field keeps (:meth:`Field.buffered`) before it forgets them all."""


class Buffered:
    """A CasADi function evaluated through its :class:`casadi.FunctionBuffer`: numpy arrays bound once to its
    inputs and outputs, so a call costs about a microsecond instead of the 20-60 us of ``Function.__call__``
    (argument checks and numpy <-> DM conversions). Inputs are written into :attr:`arg` in place; a matrix
    argument ``(d, n)`` is bound as a C-ordered ``(n, d)`` array (the same memory as CasADi's column-major)."""

    def __init__(self, fn: ca.Function, n: int, d: int):
        self.fn = fn
        self.arg = np.zeros((n, d))
        self.res = [np.zeros((n, fn.size1_out(k) * fn.size2_out(k) // n)) for k in range(fn.n_out())]
        self._buf, self._eval = fn.buffer()
        # ignored: casadi's stub asks for the byte size its wrapper takes from the buffer itself, and numpy types an
        # array as a buffer for Python >= 3.12 only (mypy checks for 3.11)
        self._buf.set_arg(0, memoryview(self.arg))  # type: ignore[call-arg, arg-type]
        for k, r in enumerate(self.res):
            self._buf.set_res(k, memoryview(r))  # type: ignore[call-arg, arg-type]

    def __call__(self) -> list[np.ndarray]:
        """Evaluate on :attr:`arg`; the outputs are :attr:`res` (overwritten by the next call)."""
        self._eval()
        if self._buf.ret() != 0:
            raise FieldError(f"{self.fn.name()} returned {self._buf.ret()}")
        return self.res


class Field:
    """The field of a set of obstacles, with its exact derivatives as CasADi functions.

    Parameters
    ----------
    obstacles : sequence of apf.obstacles.Obstacle
        The obstacles (each with its own ``beta`` and ``gamma``).
    dimension : int
        2 or 3.

    Attributes
    ----------
    U : casadi.Function
        ``p (d x 1) -> U (1 x 1)``.
    gradU : casadi.Function
        ``p -> dU/dp (d x 1)``, by automatic differentiation.
    hessU : casadi.Function
        ``p -> d2U/dp2 (d x d)``, by automatic differentiation.
    U_gradU : casadi.Function
        ``p -> (U, dU/dp)`` in one call (what a gradient-descent step needs).
    """

    def __init__(self, obstacles: Sequence[Obstacle], dimension: int):
        self.obstacles = tuple(obstacles)
        self.dimension = d = int(dimension)
        p = ca.SX.sym("p", d)
        u = self._expression(p)
        g = ca.gradient(u, p)
        self._p, self._g = p, g
        self.U = ca.Function("U", [p], [u], ["p"], ["U"])
        self.gradU = ca.Function("gradU", [p], [g], ["p"], ["gradU"])
        self.U_gradU = ca.Function("U_gradU", [p], [u, g], ["p"], ["U", "gradU"])
        self._maps: dict[tuple[str, int], ca.Function] = {}
        self._buffers: dict[tuple[str, int, int], Buffered] = {}
        self._buffers_lock = threading.Lock()

    @functools.cached_property
    def hessU(self) -> ca.Function:
        """``p -> d2U/dp2 (d x d)``, by automatic differentiation (built on first use: the planners need only
        ``U`` and its gradient, and with many obstacles the Hessian's graph costs as much as the rest)."""
        return ca.Function("hessU", [self._p], [ca.jacobian(self._g, self._p)], ["p"], ["hessU"])

    @classmethod
    def from_scene(cls, scene: Scene, inflation: float = 0.0) -> Field:
        """The field of a scene's obstacles, each grown by ``inflation`` metres on every side."""
        return cls([o.inflated(inflation) for o in scene.obstacles], scene.dimension)

    @property
    def boxes(self) -> tuple[Obstacle, ...]:
        """The box obstacles (the fast paths that lay box terms onto grids use them)."""
        return tuple(o for o in self.obstacles if o.kind == "box")

    def _expression(self, p: ca.SX) -> ca.SX:
        groups: dict[type[Obstacle], list[Obstacle]] = {}
        for o in self.obstacles:
            groups.setdefault(type(o), []).append(o)
        u = ca.SX(0)
        for cls, items in groups.items():
            u = u + cls.field_terms(tuple(items), p)
        return u

    # -- symbolic use ---------------------------------------------------------------------------------------
    @overload
    def expr(self, p: ca.SX) -> ca.SX: ...

    @overload
    def expr(self, p: ca.MX) -> ca.MX: ...

    def expr(self, p: ca.SX | ca.MX) -> ca.SX | ca.MX:
        """``U`` at a symbolic point (d x 1) or matrix of points (d x N, one value per column), of the point's own
        symbolic type."""
        if p.shape[1] == 1:
            return self.U(p)
        return self.mapped("U", p.shape[1])(p)

    # -- numeric use (numpy in, numpy out) ------------------------------------------------------------------
    def values(self, points: np.ndarray) -> np.ndarray:
        """``U`` at each point, points shape ``(n, d)`` -> ``(n,)``."""
        X = self._columns(points)
        return np.asarray(self.mapped("U", X.shape[1])(X)).reshape(-1)

    def gradients(self, points: np.ndarray) -> np.ndarray:
        """``grad U`` at each point, ``(n, d)`` -> ``(n, d)``."""
        X = self._columns(points)
        return np.asarray(self.mapped("gradU", X.shape[1])(X)).T

    def hessians(self, points: np.ndarray) -> np.ndarray:
        """Hessian of ``U`` at each point, ``(n, d)`` -> ``(n, d, d)``."""
        X = self._columns(points)
        H = np.asarray(self.mapped("hessU", X.shape[1])(X))      # (d, n*d)
        d = self.dimension
        return H.reshape(d, -1, d).transpose(1, 0, 2)

    def value_and_gradient(self, p: np.ndarray) -> tuple[float, np.ndarray]:
        """``U`` and ``grad U`` at one point (one CasADi call)."""
        u, g = self.U_gradU(np.asarray(p, dtype=float))
        return float(u), np.asarray(g).reshape(-1)

    def _columns(self, points: np.ndarray) -> np.ndarray:
        X = np.atleast_2d(np.asarray(points, dtype=float))
        if X.shape[1] != self.dimension:
            raise ArgumentError(f"points must have shape (n, {self.dimension}), got {X.shape}")
        return X.T

    def mapped(self, name: str, n: int) -> ca.Function:
        """The named function (``"U"``, ``"gradU"``, ``"hessU"``, ``"U_gradU"``) mapped over ``n`` points
        (``Function.map``), built once per ``(name, n)`` and reused; ``(d, n)`` in, one column per point out."""
        key = (name, n)
        if key not in self._maps:
            self._maps[key] = getattr(self, name).map(n)
        return self._maps[key]

    def buffered(self, name: str, n: int) -> Buffered:
        """The named function over ``n`` points (mapped for ``n > 1``, :meth:`mapped`) behind a CasADi function
        buffer bound to numpy arrays (:class:`Buffered`), one per thread (a buffer's arrays are its own), kept by
        the field and reused."""
        key = (name, n, threading.get_ident())
        with self._buffers_lock:
            fb = self._buffers.get(key)
        if fb is None:
            fb = Buffered(getattr(self, name) if n == 1 else self.mapped(name, n), n, self.dimension)
            with self._buffers_lock:
                if len(self._buffers) > _MAX_BUFFERS:            # bounded: moving-point counts vary
                    self._buffers.clear()
                self._buffers[key] = fb
        return fb

    # -- generated C ----------------------------------------------------------------------------------------
    def compiled(self, name: str, n: int, cache_dir: str | Path | None = None) -> ca.Function:
        """The batched function ``name`` over ``n`` points as generated, compiled C (loaded with
        :func:`casadi.external`), or the plain CasADi map when no C compiler is found.

        Input and output are CasADi's layout: ``(d, n)`` points in, one column per point out. Compiled
        libraries are cached by the hash of their source in ``cache_dir`` (default
        ``$OPTPLAN_CACHE`` or ``~/.cache/optplan``).
        """
        fm = self.mapped(name, n)
        cc = shutil.which(os.environ.get("CC", "cc")) or shutil.which("gcc")
        if cc is None:
            log.warning("no C compiler found: %s over %d points runs as a plain CasADi map", name, n)
            return fm
        cache = Path(cache_dir or os.environ.get("OPTPLAN_CACHE") or Path.home() / ".cache" / "optplan")
        cache.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory() as tmp:
            gen = ca.CodeGenerator("field.c", {"with_header": False})
            gen.add(fm)
            gen.generate(tmp + os.sep)
            source = Path(tmp, "field.c").read_bytes()
            flags = ["-O3", "-march=native", "-shared", "-fPIC"]
            # -march=native: the library is for this CPU only, so the CPU is part of the cache key
            digest = hashlib.sha256(source + " ".join(flags + [_cpu_id()]).encode()).hexdigest()[:16]
            lib = cache / f"{fm.name()}_{digest}.so"
            if not lib.exists():
                partial = lib.with_suffix(f".{os.getpid()}.tmp")
                try:
                    subprocess.run([cc, *flags, str(Path(tmp, "field.c")), "-o", str(partial)], check=True,
                                   capture_output=True)
                except (subprocess.CalledProcessError, OSError) as e:
                    log.warning("compiling %s failed (%s): using the plain CasADi map", fm.name(), e)
                    return fm
                partial.replace(lib)
        return ca.external(fm.name(), str(lib))


def _cpu_id() -> str:
    """What ``-march=native`` compiles for: the machine, CPU model and feature flags."""
    info = ""
    try:
        lines = Path("/proc/cpuinfo").read_text().splitlines()
        info = " ".join(sorted({ln for ln in lines if ln.startswith(("model name", "flags", "Features"))}))
    except OSError:
        pass
    return f"{platform.machine()} {platform.processor()} {info}"
