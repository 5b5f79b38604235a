"""Execution: load the FMUs of a system, run the fixed-step loop, free everything."""

import time
from dataclasses import dataclass

import numpy as np

from hoverfmu.cosim.master import compiled
from hoverfmu.cosim.master.algorithm import FixedStepAlgorithm
from hoverfmu.cosim.master.observers import TimeSeriesObserver
from hoverfmu.cosim.master.slave import FmuCallError, FmuSlave


@dataclass
class RunResult:
    """What a run produced: the recorded trace and how it ended.

    ``status`` is ``"ok"``, or ``"diverged"`` when a state became non-finite or
    a bounded signal left its bound; then ``message`` says why and
    ``failed_at_s`` is the time: where the bound was crossed, or the end of
    the step that failed.
    """

    columns: list
    data: np.ndarray
    status: str
    message: str
    steps: int
    wall_time_s: float
    failed_at_s: float | None = None

    def column(self, name):
        return self.data[:, self.columns.index(name)]


def step_count(t_end, step):
    """Number of fixed steps of length ``step`` that reach ``t_end`` (within 1e-9 relative)."""
    n = round(t_end / step)
    if n < 1 or abs(n * step - t_end) > 1e-9 * max(t_end, step):
        raise ValueError(f"t_end = {t_end!r} s is not a whole number of steps of {step!r} s")
    return n


def simulate(system, fmu_paths, step, t_end, record_every=1, progress=None):
    """Co-simulate ``system`` from 0 to ``t_end`` at the fixed step ``step``.

    Parameters
    ----------
    system : SystemDescription
    fmu_paths : dict
        Model name -> .fmu path, for the ``model`` of each component.
    step, t_end : float
        Communication step and end time, s.  t_end must be a multiple of step.
    record_every : int
        Keep every n-th communication point (the last one always).
    progress : callable, optional
        Called as ``progress(steps_done)`` every 1000 steps and at the end.

    Returns
    -------
    RunResult
        Raises :class:`~hoverfmu.cosim.master.slave.FmuCallError` when an FMU rejects its set-up
        (an invalid parameter); a failure while stepping is a diverged run.
    """
    n_steps = step_count(t_end, step)
    started = time.perf_counter()
    slaves = {}
    try:
        for component in system.components:
            path = fmu_paths.get(component.model, component.model)
            slaves[component.name] = FmuSlave(path, component.name)
            slaves[component.name].instantiate(component.parameters, 0.0, t_end)
        algorithm = FixedStepAlgorithm(system, slaves, step, n_steps)
        observer = TimeSeriesObserver(algorithm.columns, algorithm.row, algorithm.column_indices, step, record_every)
        compiled_loop = compiled.plan(algorithm, slaves, step, n_steps, record_every, progress)
        if compiled_loop is not None:
            status, message, k, failed_at = compiled.run(compiled_loop, observer, step, n_steps, progress,
                                                         FmuCallError)
        else:
            status, message, k, failed_at = _loop(algorithm, observer, step, n_steps, progress)
    finally:
        for slave in slaves.values():
            slave.close()
    columns, data = observer.finish()
    return RunResult(columns, data, status, message, k, time.perf_counter() - started, failed_at)


def _loop(algorithm, observer, step, n_steps, progress):
    """The fixed-step loop (its twin in C: compiled_loop.c, for systems without function blocks)."""
    exchange, observe, out_of_bounds, advance = (algorithm.exchange, observer.observe, algorithm.out_of_bounds,
                                                 algorithm.step)
    k, stepping = 0, False
    try:
        while True:
            t = k * step
            exchange()
            observe(k)
            bounded = out_of_bounds()
            if bounded:
                value = algorithm.value(bounded)
                return "diverged", f"{bounded} = {value:.6g} left its bound at t = {t:.6g} s", k, t
            if k == n_steps:
                break
            stepping = True
            advance(t)
            stepping = False
            k += 1
            if progress is not None and k % 1000 == 0:
                progress(k)
    except FmuCallError as error:
        failed_at = (k + 1) * step if stepping else k * step
        return "diverged", f"{error} (step from t = {k * step:.6g} s)", k, failed_at
    if progress is not None:
        progress(n_steps)
    return "ok", "", k, None
