"""The master's loop compiled: ``compiled_loop.c`` runs what :func:`hoverfmu.cosim.master.execution._loop` runs.

Calling C from Python costs about 1.7 us per step for the six FMI calls of a
plant and a controller, more than the native FMUs' own work (docs/benchmarks.md),
so for systems whose connections carry no function block (a block is Python)
the loop runs in C: the same prepared calls (fmi2GetReal, fmi2SetReal and
fmi2DoStep on the same instances, the same arguments, the same order), the
same record, bounds check and progress points.  Python then turns what the
loop returns into the run's outcome with the same checks and messages, so the
two loops give identical results (tests/test_compiled_loop.py).

The library is compiled on first use with the C compiler the native FMUs use,
into the build cache ($HOVERFMU_CACHE); without a compiler, on another system,
or with HOVERFMU_PYTHON_LOOP=1 the Python loop runs.  It is used only when
every FMU has hoverfmu's FMI front, which answers any error with a status
(the Python loop also reacts to errors that are only logged).
"""

import ctypes
import hashlib
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

from hoverfmu.fmus.compiler import CompileError, cache_root, compile_library, find_compiler, missing_reason

SOURCE = Path(__file__).with_name("compiled_loop.c")
PROGRESS_EVERY = 1000  # the Python loop's progress points
DONE, BOUND, EXCHANGE_FAILED, STEP_FAILED, PROGRESS = range(5)


class _Call(ctypes.Structure):
    _fields_ = [("function", ctypes.c_void_p), ("component", ctypes.c_void_p), ("vr", ctypes.c_void_p),
                ("n", ctypes.c_size_t), ("values", ctypes.c_void_p)]


class _Step(ctypes.Structure):
    _fields_ = [("function", ctypes.c_void_p), ("component", ctypes.c_void_p)]


class _Bound(ctypes.Structure):
    _fields_ = [("index", ctypes.c_size_t), ("bound", ctypes.c_double)]


class _Plan(ctypes.Structure):
    _fields_ = [("calls", ctypes.POINTER(_Call)), ("n_calls", ctypes.c_size_t),
                ("steps", ctypes.POINTER(_Step)), ("n_fmus", ctypes.c_size_t),
                ("row", ctypes.c_void_p), ("width", ctypes.c_size_t),
                ("bounds", ctypes.POINTER(_Bound)), ("n_bounds", ctypes.c_size_t),
                ("h", ctypes.c_double), ("n_steps", ctypes.c_long), ("every", ctypes.c_long),
                ("progress_every", ctypes.c_long), ("records", ctypes.c_void_p), ("pending", ctypes.c_void_p)]


_run = None  # hv_master_run, once loaded; False when it cannot be


def _library_path():
    """The compiled loop in the build cache, compiled now if it is not there (None: no compiler)."""
    if sys.platform == "win32" or missing_reason("linux64") is not None:
        return None
    digest = hashlib.sha256(SOURCE.read_bytes() + str(find_compiler("linux64")).encode()).hexdigest()[:16]
    path = cache_root() / f"master-loop-{digest}.so"
    if not path.is_file():
        path.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=path.parent) as tmp:  # then one rename: never half a library
            built = compile_library("linux64", [SOURCE], [], Path(tmp) / path.name)
            os.replace(built, path)
    return path


def _hv_master_run():
    global _run
    if _run is None:
        try:
            path = None if os.environ.get("HOVERFMU_PYTHON_LOOP") else _library_path()
        except (CompileError, OSError):
            path = None
        if path is None:
            _run = False
        else:
            run = ctypes.CDLL(str(path)).hv_master_run  # the GIL is released while the loop runs
            run.restype = ctypes.c_int
            run.argtypes = [ctypes.POINTER(_Plan)] + [ctypes.c_void_p] * 5
            _run = run
    return _run or None


class CompiledLoop:
    """The plan of one run for :func:`run`: the prepared calls of an algorithm as C structures."""

    def __init__(self, run, algorithm, step, n_steps, every, progress):
        self._run, self.algorithm = run, algorithm
        exchange, steppers = algorithm.prepared_calls()
        self.calls = (_Call * len(exchange))(*(_Call(*c.plan) for c in exchange))
        self.steps = (_Step * len(steppers))(*(_Step(*s.plan) for s in steppers))
        self.failures = [c.fail for c in exchange], [s.fail for s in steppers]
        bounds = algorithm.bounds()
        self.bounds = (_Bound * max(len(bounds), 1))(*(_Bound(index, bound) for index, bound, _ in bounds))
        self.bound_columns = [column for _, _, column in bounds]
        row = algorithm.row
        self.records = np.empty((n_steps // every + 2, len(row)))
        self.pending = np.empty(len(row))
        self.plan = _Plan(self.calls, len(exchange), self.steps, len(steppers), ctypes.addressof(row), len(row),
                          self.bounds, len(bounds), step, n_steps, every, PROGRESS_EVERY if progress else 0,
                          self.records.ctypes.data, self.pending.ctypes.data)


def plan(algorithm, slaves, step, n_steps, every, progress):
    """A :class:`CompiledLoop` for this run, or None when the Python loop must run it."""
    if not all(slave.reports_every_error for slave in slaves.values()) or not algorithm.prepared_calls():
        return None
    run = _hv_master_run()
    return None if run is None else CompiledLoop(run, algorithm, step, n_steps, every, progress)


def run(loop, observer, step, n_steps, progress, call_error):
    """Run ``loop`` to the end; return (status, message, k, failed_at) as the Python loop does.

    ``call_error`` is the exception class of a failed FMI call (its checks raise it).
    """
    k, recorded, pending_k = ctypes.c_long(0), ctypes.c_size_t(0), ctypes.c_long(-1)
    which, status = ctypes.c_size_t(0), ctypes.c_int(0)
    arguments = [ctypes.byref(x) for x in (k, recorded, pending_k, which, status)]
    while True:
        code = loop._run(ctypes.byref(loop.plan), *arguments)
        if code != PROGRESS:
            break
        progress(k.value)
    pending = (pending_k.value, loop.pending.tobytes()) if pending_k.value >= 0 else None
    observer.add_rows(loop.records[:recorded.value].tobytes(), pending)
    K = k.value
    if code == DONE:
        if progress is not None:
            progress(n_steps)
        return "ok", "", K, None
    if code == BOUND:
        column = loop.bound_columns[which.value]
        value = loop.algorithm.value(column)
        return "diverged", f"{column} = {value:.6g} left its bound at t = {K * step:.6g} s", K, K * step
    exchange_failures, step_failures = loop.failures
    try:
        (exchange_failures if code == EXCHANGE_FAILED else step_failures)[which.value](status.value)
    except call_error as error:
        failed_at = (K + 1) * step if code == STEP_FAILED else K * step
        return "diverged", f"{error} (step from t = {K * step:.6g} s)", K, failed_at
    raise RuntimeError(f"the compiled loop stopped with code {code} and status {status.value}")  # a bug of ours
