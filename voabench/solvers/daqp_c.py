"""DAQP's C entry points for compiled code: the wheel's own library, its structs, their checks.

The ``daqp`` wheel is one Cython extension that also exports DAQP's C API (``setup_daqp``,
``daqp_update_ldp``, ``daqp_solve``, ...). Its library is loaded into numba's symbol table and
the functions are declared as external functions, so compiled code calls them directly and
stays cacheable (a symbol is resolved by name when cached code is loaded, not baked in as an
address). Binding the wheel, rather than building DAQP's C sources into this package, keeps one
DAQP in the process: the compiled loop and :class:`~voabench.solvers.daqp_.DAQPAdapter` run the
same solver, bit for bit, which is what lets the Python loop be the compiled one's reference.

The wheel ships no headers, so the three structs the calls take are laid out here by hand
(x86-64, LP64) and checked against the installed library before first use
(:func:`binding_problem`): the settings defaults must land where :data:`SETTINGS` says, the
workspace must keep its settings pointer at :data:`WORKSPACE_SETTINGS`, and probe QPs solved
through the binding must equal ``daqp.Model``'s solutions bit for bit (exit flag, iterations,
``x``, multipliers), one of them with a ``primal_tol`` that changes the answer. A library that
fails any check is not used; the control loop then runs in Python.

:mod:`voabench.solvers.daqp_compiled` builds the native adapter's compiled twin on these calls.
"""

from __future__ import annotations

import ctypes
import functools
import hashlib
import json
import os
import struct
from pathlib import Path
from typing import Any

import numpy as np
from numba import njit, types
from numpy.typing import NDArray

from voabench.solvers.daqp_ import DAQP_INF, EQUALITY

try:
    import daqp
except ImportError:  # pragma: no cover - daqp is a dependency; the binding is then absent
    daqp = None

#: the shared library that holds DAQP's C API: the ``daqp`` extension module itself
LIBRARY: str | None = getattr(daqp, "__file__", None)

if LIBRARY is not None:
    import llvmlite.binding as _llvm

    _llvm.load_library_permanently(LIBRARY)

# Pointers cross as integers (``intp``): the same registers as a pointer on x86-64, and numba
# has arrays' addresses as integers (``a.ctypes.data``).
_ip = types.intp
_setup_daqp = types.ExternalFunction("setup_daqp", types.int32(_ip, _ip, _ip))
_update_ldp = types.ExternalFunction("daqp_update_ldp", types.int32(types.int32, _ip, _ip))
_daqp_solve = types.ExternalFunction("daqp_solve", types.void(_ip, _ip))

#: ``daqp_update_ldp`` mask bits (DAQP's ``constants.h``)
UPDATE_RINV, UPDATE_M, UPDATE_V, UPDATE_D, UPDATE_SENSE = 1, 2, 4, 8, 16

# DAQPProblem (80 bytes): int n, m, ms; double *H, *f, *A, *bupper, *blower; int *sense,
# *break_points; int nh, problem_type. Indices into an int64 view (pointers) / int32 view.
P_N, P_M, P_MS = 0, 1, 2  # int32
P_H, P_F, P_A, P_BU, P_BL, P_SENSE, P_BREAK = 2, 3, 4, 5, 6, 7, 8  # int64 (pointers)
P_NH, P_TYPE = 18, 19  # int32
PROBLEM_WORDS = 10

# DAQPResult (64 bytes): double *x, *lam; double fval, soft_slack; int exitflag, iter, nodes;
# double solve_time, setup_time.
R_X, R_LAM = 0, 1  # int64 (pointers)
R_EXIT, R_ITER = 8, 9  # int32
RESULT_WORDS = 8

#: DAQPSettings: name -> (byte offset, C type) for daqp 0.11 (136 bytes); names as
#: ``daqp.Model().settings``. Fields whose default is shared with another field of the same
#: type, and whose order the defaults therefore cannot confirm, are left out (UNVERIFIED).
SETTINGS: dict[str, tuple[int, str]] = {
    "primal_tol": (0, "d"),
    "dual_tol": (8, "d"),
    "zero_tol": (16, "d"),
    "pivot_tol": (24, "d"),
    "progress_tol": (32, "d"),
    "cycle_tol": (40, "i"),
    "iter_limit": (44, "i"),
    "fval_bound": (48, "d"),
    "eps_prox": (56, "d"),
    "eta_prox": (64, "d"),
    "rho_soft": (72, "d"),
    "sing_tol": (96, "d"),
    "refactor_tol": (104, "d"),
    "eq_reduction": (128, "i"),
    "presolve": (132, "i"),
}
#: settings whose place is one of two with the same default (0.0): {rel, abs}_subopt at 80/88,
#: time_limit / w_soft at 112/120. A run that sets one to another value uses the Python loop.
UNVERIFIED = ("rel_subopt", "abs_subopt", "time_limit", "w_soft")
SETTINGS_BYTES = 136
SETTINGS_WORDS = SETTINGS_BYTES // 8

#: where DAQPWorkspace keeps its ``DAQPSettings*`` (int64 index)
WORKSPACE_SETTINGS = 28
#: int64 words reserved for a DAQPWorkspace (about 300 bytes in daqp 0.11; room to spare)
WORKSPACE_WORDS = 512


def _lib() -> ctypes.CDLL:
    assert LIBRARY is not None
    return ctypes.CDLL(LIBRARY)


def _address(a: NDArray[Any]) -> int:
    return int(a.ctypes.data)


def default_settings() -> NDArray[np.int64]:
    """The library's default DAQPSettings (``daqp_default_settings``), as 17 int64 words."""
    image = np.zeros(SETTINGS_WORDS, dtype=np.int64)
    fn = _lib().daqp_default_settings
    fn.argtypes = [ctypes.c_void_p]
    fn.restype = None
    fn(_address(image))
    return image


def settings_image(settings: dict[str, Any]) -> NDArray[np.int64]:
    """The DAQPSettings struct for ``settings`` (over the library's defaults); ValueError for a
    setting without a verified place, set to anything but its default."""
    image = default_settings()
    raw = bytearray(image.tobytes())
    defaults = daqp.Model().settings if daqp is not None else {}
    for key, value in settings.items():
        if key in SETTINGS:
            offset, kind = SETTINGS[key]
            struct.pack_into(kind, raw, offset, int(value) if kind == "i" else float(value))
        elif key in UNVERIFIED and value == defaults.get(key):
            continue
        else:
            raise ValueError(f"daqp setting {key!r} has no verified place in DAQPSettings")
    return np.frombuffer(bytes(raw), dtype=np.int64).copy()


class CWorkspace:
    """A DAQPWorkspace in memory of ours (``work``, zeroed as ``daqp.Model`` callocs it) with
    its settings allocated by DAQP and set to ``settings``; a DAQPProblem (``problem``) and a
    DAQPResult (``result``) beside it. :meth:`free` releases what DAQP allocated
    (``free_daqp_workspace`` and ``free_daqp_ldp``, as ``daqp.Model`` does when it goes)."""

    def __init__(self, settings: dict[str, Any]) -> None:
        self.work = np.zeros(WORKSPACE_WORDS, dtype=np.int64)
        self.problem = np.zeros(PROBLEM_WORDS, dtype=np.int64)
        self.result = np.zeros(RESULT_WORDS, dtype=np.int64)
        #: the settings struct to restore after setup (``daqp.Model.setup`` does so)
        self.image = settings_image(settings)
        alloc = _lib().allocate_daqp_settings
        alloc.argtypes, alloc.restype = [ctypes.c_void_p], None
        alloc(_address(self.work))
        view = (ctypes.c_int64 * SETTINGS_WORDS).from_address(int(self.work[WORKSPACE_SETTINGS]))
        #: the workspace's own settings struct, in DAQP's memory
        self.settings = np.ctypeslib.as_array(view)
        self.settings[:] = self.image
        self._freed = False

    def free(self) -> None:
        """Release DAQP's memory (once)."""
        if self._freed:
            return
        self._freed = True
        lib = _lib()
        for name in ("free_daqp_workspace", "free_daqp_ldp"):
            fn = getattr(lib, name)
            fn.argtypes, fn.restype = [ctypes.c_void_p], None
            fn(_address(self.work))


@njit(cache=True)
def model_setup(
    work: np.ndarray,
    prob: np.ndarray,
    settings: np.ndarray,
    image: np.ndarray,
    H: np.ndarray,
    f: np.ndarray,
    A: np.ndarray,
    bu: np.ndarray,
    bl: np.ndarray,
    sense: np.ndarray,
) -> int:
    """``daqp.Model.setup(H, f, A, bu, bl, sense)`` on the workspace; DAQP's exit flag.

    ``A`` holds the rows past the ``n`` simple bounds; ``sense`` at least ``len(bu)`` entries.
    """
    n, rows, mA = f.shape[0], bu.shape[0], A.shape[0]
    p32 = prob.view(np.int32)
    p32[P_N], p32[P_M], p32[P_MS] = n, rows, rows - mA
    prob[P_H], prob[P_F] = H.ctypes.data, f.ctypes.data
    prob[P_A] = A.ctypes.data if mA > 0 else 0
    prob[P_BU], prob[P_BL] = bu.ctypes.data, bl.ctypes.data
    prob[P_SENSE] = sense.ctypes.data if rows > 0 else 0
    prob[P_BREAK] = 0
    p32[P_NH], p32[P_TYPE] = 0, 0
    setup_time = np.zeros(1)
    flag = _setup_daqp(prob.ctypes.data, work.ctypes.data, setup_time.ctypes.data)
    if flag >= 0:
        settings[:] = image
    return flag


@njit(cache=True)
def model_update(mask: int, work: np.ndarray, prob: np.ndarray) -> int:
    """``daqp_update_ldp``: the parts of ``mask`` (UPDATE_*) from the problem's arrays."""
    return _update_ldp(mask, work.ctypes.data, prob.ctypes.data)


@njit(cache=True)
def model_solve(work: np.ndarray, res: np.ndarray, x: np.ndarray, lam: np.ndarray) -> tuple:
    """``daqp.Model.solve``: a zeroed DAQPResult over ``x`` and ``lam``; (exit flag, iterations)."""
    res[R_X] = x.ctypes.data
    res[R_LAM] = lam.ctypes.data if lam.shape[0] > 0 else 0
    for i in range(2, RESULT_WORDS):
        res[i] = 0
    _daqp_solve(res.ctypes.data, work.ctypes.data)
    r32 = res.view(np.int32)
    return r32[R_EXIT], r32[R_ITER]


# -- checks of the binding against daqp.Model ------------------------------------------------


def _probe_qps() -> list[tuple]:
    """Small QPs with bounds, inequality and equality rows; the last one's unconstrained
    optimum violates a row by 1e-4, so that a ``primal_tol`` of 1e-3 changes its answer."""
    rng = np.random.default_rng(7)
    out = []
    n = 8
    for _ in range(3):
        A = rng.normal(size=(5, n))
        bu = np.concatenate([np.ones(n), rng.uniform(0.0, 0.3, 5)])
        bl = np.concatenate([-np.ones(n), np.full(5, -DAQP_INF)])
        sense = np.zeros(n + 5, dtype=np.int32)
        sense[-1] = EQUALITY
        bl[-1] = bu[-1]
        out.append((np.eye(n), rng.normal(size=n), A, bu, bl, sense))
    f = np.zeros(n)
    f[0] = -1.0
    A = np.zeros((1, n))
    A[0, 0] = 1.0
    bu = np.concatenate([np.full(n, 10.0), [1.0 - 1e-4]])
    bl = np.full(n + 1, -DAQP_INF)
    out.append((np.eye(n), f, A, bu, bl, np.zeros(n + 1, dtype=np.int32)))
    return out


def _model_solve(qp: tuple, settings: dict[str, Any]) -> tuple:
    H, f, A, bu, bl, sense = qp
    model = daqp.Model()
    model.settings = dict(settings)
    model.setup(H, f, A, bu, bl, sense.copy())
    x, fval, flag, info = model.solve()
    bu2 = bu.copy()
    bu2[-2] += 0.05
    model.update(bupper=bu2)
    x2, _, flag2, info2 = model.solve()
    return x, info["lam"], flag, info["iterations"], x2, info2["lam"], flag2, info2["iterations"]


@njit(cache=True)
def _probe_binding(work, prob, res, settings, image, H, f, A, bu, bu2, bl, sense) -> tuple:
    rows = bu.shape[0]
    x, lam = np.zeros(f.shape[0]), np.zeros(rows)
    if model_setup(work, prob, settings, image, H, f, A, bu, bl, sense) < 0:
        return x, lam, -100, 0, x, lam, -100, 0
    flag, iters = model_solve(work, res, x, lam)
    x1, lam1 = x.copy(), lam.copy()
    prob[P_BU] = bu2.ctypes.data
    model_update(UPDATE_D, work, prob)
    flag2, iters2 = model_solve(work, res, x, lam)
    return x1, lam1, flag, iters, x, lam, flag2, iters2


def probe_through_binding(qp: tuple, settings: dict[str, Any]) -> tuple:
    """The probe of :func:`_model_solve` through the binding: setup, solve, update, solve."""
    H, f, A, bu, bl, sense = qp
    ws = CWorkspace(settings)
    bu2 = bu.copy()
    bu2[-2] += 0.05
    try:
        return _probe_binding(
            ws.work,
            ws.problem,
            ws.result,
            ws.settings,
            ws.image,
            H,
            f,
            A,
            bu,
            bu2,
            bl,
            sense.copy(),
        )
    finally:
        ws.free()


def _same(a: tuple, b: tuple) -> bool:
    return all(
        np.array_equal(np.asarray(u), np.asarray(v))
        for u, v in zip(a, b, strict=True)  # fmt: skip
    )


#: where the verdict of :func:`check_binding` is kept, beside numba's cache stamp
VERDICT_FILE = Path(__file__).resolve().parents[1] / "__pycache__" / "daqp-binding.json"


def _verdict_key() -> str:
    """What the verdict depends on: the library file (path, size, modification time), daqp's
    version and this module's source (the struct layouts and the checks)."""
    assert LIBRARY is not None
    st = os.stat(LIBRARY)
    source = hashlib.sha256(Path(__file__).read_bytes()).hexdigest()
    return json.dumps([LIBRARY, st.st_size, st.st_mtime_ns, daqp_version(), source])


@functools.cache
def binding_problem() -> str | None:
    """Why the binding cannot be used with the installed daqp (None: it can): the verdict of
    :func:`check_binding`, kept in :data:`VERDICT_FILE` for the library file and source it was
    reached on. Loading the probe's kernel and solving the probes costs a third of a second,
    which every command that runs would pay again."""
    if daqp is None:
        return "daqp is not installed"
    key = _verdict_key()
    try:
        kept = json.loads(VERDICT_FILE.read_text(encoding="utf-8"))
        if isinstance(kept, dict) and kept.get("key") == key:
            problem = kept.get("problem")
            if problem is None or isinstance(problem, str):
                return problem
    except (OSError, ValueError):
        pass
    problem = check_binding()
    try:
        VERDICT_FILE.parent.mkdir(exist_ok=True)
        tmp = VERDICT_FILE.with_name(f".{VERDICT_FILE.name}.tmp-{os.getpid()}")
        tmp.write_text(json.dumps({"key": key, "problem": problem}), encoding="utf-8")
        os.replace(tmp, VERDICT_FILE)
    except OSError:  # a read-only install checks again in each process
        pass
    return problem


def check_binding() -> str | None:
    """Check the binding against the installed daqp; why it cannot be used (None: it can)."""
    if daqp is None:
        return "daqp is not installed"
    try:
        image = default_settings().tobytes()
        defaults = daqp.Model().settings
        for key, (offset, kind) in SETTINGS.items():
            (value,) = struct.unpack_from(kind, image, offset)
            if key not in defaults or value != defaults[key]:
                return f"DAQPSettings.{key} is not at byte {offset} in daqp {daqp_version()}"
        work = np.zeros(WORKSPACE_WORDS, dtype=np.int64)
        alloc = _lib().allocate_daqp_settings
        alloc.argtypes, alloc.restype = [ctypes.c_void_p], None
        alloc(_address(work))
        if np.flatnonzero(work).tolist() != [WORKSPACE_SETTINGS]:
            return "DAQPWorkspace.settings is not where this binding expects it"
        free = _lib().free_daqp_workspace
        free.argtypes, free.restype = [ctypes.c_void_p], None
        free(_address(work))
        qps = _probe_qps()
        for qp in qps:
            if not _same(probe_through_binding(qp, {}), _model_solve(qp, {})):
                return "a probe QP solved through the binding differs from daqp.Model's"
        loose = {"primal_tol": 1e-3}
        last = qps[-1]
        through = probe_through_binding(last, loose)
        if not _same(through, _model_solve(last, loose)) or _same(through, _model_solve(last, {})):
            return "DAQPSettings.primal_tol does not act as in daqp.Model"
    except Exception as exc:  # a library this binding does not fit: the Python loop runs
        return f"the daqp binding failed its checks: {type(exc).__name__}: {exc}"
    return None


def daqp_version() -> str:
    """The installed daqp's version (for messages)."""
    import importlib.metadata

    try:
        return importlib.metadata.version("daqp")
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


__all__ = [
    "CWorkspace",
    "binding_problem",
    "check_binding",
    "model_setup",
    "model_solve",
    "model_update",
    "settings_image",
]
