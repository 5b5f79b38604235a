"""Execution: check a system against its FMUs, load them, run the fixed-step loop (or, given a tolerance, the
adaptive one of hoverfmu.cosim.master.step_control), free everything."""

import time
from collections.abc import Callable, Mapping
from math import isfinite
from pathlib import Path

from hoverfmu.cosim.master import compiled
from hoverfmu.cosim.master.algorithm import FixedStepAlgorithm
from hoverfmu.cosim.master.checks import check_system
from hoverfmu.cosim.master.fmu_files import model_description
from hoverfmu.cosim.master.model_exchange import ModelExchangeSlave, fmi_version, slave_type
from hoverfmu.cosim.master.observers import TimeSeriesObserver
from hoverfmu.cosim.master.outcome import RunResult, bound_left, stopped_by
from hoverfmu.cosim.master.slave import FmuCallError
from hoverfmu.cosim.master.step_control import (
    FAC_MAX,
    FAC_MIN,
    FLOATS,
    LANDING_SLACK,
    ON_GRID,
    RESIDUAL_FLOOR,
    SAFETY,
    InputExtrapolation,
    StepControl,
    StepStatistics,
    ToleranceError,
    carries_scalars_plainly,
    landing_step,
)
from hoverfmu.cosim.master.step_recovery import StepInterrupted, Terminated, ended_by
from hoverfmu.cosim.master.system import InvalidSystemError, SystemDescription
from hoverfmu.fmus.errors import FmuNotFoundError


def step_count(t_end, step):
    """Number of fixed steps of length ``step`` that reach ``t_end`` (within 1e-9 relative)."""
    n = round(t_end / step)
    if n < 1 or abs(n * step - t_end) > 1e-9 * max(t_end, step):
        raise ValueError(f"t_end = {t_end!r} s is not a whole number of steps of {step!r} s")
    return n


def read_descriptions(system, fmu_paths, pool=None):
    """{component: (FMI version, fmpy ModelDescription)} of a system's FMUs, each read once per process
    (hoverfmu.cosim.master.fmu_files); an FMU the master cannot run (FMI 1.0, not an FMU, without the
    interface the component asks for) is an InvalidSystemError."""
    descriptions = {}
    for component in system.components:
        path = fmu_paths.get(component.model, component.model)
        description = pool.description(path) if pool is not None else _read_description(component.name, path)
        descriptions[component.name] = (fmi_version(component, description, path), description)
    return descriptions


def _read_description(component, path):
    try:
        return model_description(path)
    except FileNotFoundError:
        raise FmuNotFoundError(f"FMU not found: {path}") from None
    except Exception as error:
        raise InvalidSystemError(f"{component}: cannot read the model description of {path}: "
                                 f"{' '.join(str(error).split())}") from None


class SlavePool:
    """FMUs kept loaded between runs, for a process that runs many (a sweep's or a tuning's worker).

    Loading an FMU's library and unloading it again cost more than a short native run's loop, even with
    its model description and unpacked folder kept for the process (hoverfmu.cosim.master.fmu_files); with
    a pool each (FMU, component name) is loaded once and instantiated afresh for every run (fmi2Instantiate /
    fmi3InstantiateCoSimulation, then freed), so a run gives the same numbers as with freshly loaded FMUs
    (tests/test_compiled_loop.py) and its set-up costs less than its loop (benchmarks/bench_cosim.py).  One
    pool per thread: an FmuSlave is not shared between threads.  :meth:`close` unloads everything.
    """

    def __init__(self):
        self._descriptions = {}
        self._slaves = {}

    def description(self, path):
        key = str(path)
        if key not in self._descriptions:
            self._descriptions[key] = _read_description(key, path)
        return self._descriptions[key]

    def slave(self, path, name, description, kind):
        """The loaded ``kind`` (FmuSlave, or ModelExchangeSlave) of an FMU and component name."""
        key = (str(path), name, kind)
        if key not in self._slaves:
            self._slaves[key] = kind(path, name, description)
        return self._slaves[key]

    def release(self, slave):
        """Free the run's instance; an FMU that cannot be called again (a Fatal status) leaves the pool."""
        slave.free_instance()
        if not slave.reusable:
            self._slaves.pop((slave.path, slave.name, type(slave)), None)
            slave.close()

    def close(self):
        for slave in self._slaves.values():
            slave.close()
        self._slaves.clear()


def simulate(system: SystemDescription, fmu_paths: Mapping[str, str | Path], step: float, t_end: float,
             record_every: int = 1, progress: Callable[[int], None] | None = None, pool: "SlavePool | None" = None,
             watch: Callable[..., None] | None = None, control: StepControl | None = None) -> RunResult:
    """Co-simulate ``system`` from 0 to ``t_end`` at the fixed step ``step``, or with ``control`` at steps the
    master chooses (hoverfmu.cosim.master.step_control), recorded on the grid of ``step``.

    Parameters
    ----------
    system : SystemDescription
    fmu_paths : dict
        Model name -> .fmu path, for the ``model`` of each component (FMI 2.0 or 3.0
        Co-Simulation FMUs).
    step, t_end : float
        Communication step and end time, s.  t_end must be a multiple of step.
    record_every : int
        Keep every n-th communication point (the last one always).
    progress : callable, optional
        Called as ``progress(steps_done)`` every 1000 steps and at the end.
    pool : SlavePool, optional
        Take the FMUs from it (loaded once, instantiated for this run) instead of loading them.
    watch : callable, optional
        Called every 1000 steps and at the end with the recorded rows since its last call, an array of
        the observed columns (no time; String columns NaN); an exception it raises ends the run early
        and leaves :func:`simulate` (the instances are freed): a search that stops a hopeless candidate.
    control : StepControl, optional
        A tolerance instead of a step: the communication steps are chosen by its error estimate and land on
        every point of the grid of ``step``, where the trace is recorded (``RunResult.step_control``: the
        counts).  None (default): the fixed step, bit for bit as without it.

    Returns
    -------
    RunResult
        Raises :class:`~hoverfmu.cosim.master.system.InvalidSystemError` for a system that does
        not fit its FMUs (hoverfmu.cosim.master.checks), before any FMU is instantiated, and
        :class:`~hoverfmu.cosim.master.slave.FmuCallError` when an FMU rejects its set-up (an
        invalid parameter); a failure while stepping ends the run (its ``status``).
    """
    n_steps = step_count(t_end, step)
    started = time.perf_counter()
    descriptions = read_descriptions(system, fmu_paths, pool)
    types = check_system(system, descriptions)
    if control is not None:
        check_adaptive(system, descriptions, control)
    slaves = {}
    try:
        for component in system.components:
            path = fmu_paths.get(component.model, component.model)
            description = descriptions[component.name][1]
            kind = slave_type(component, description, path)  # Co-Simulation, or Model Exchange integrated here
            slaves[component.name] = (pool.slave(path, component.name, description, kind) if pool is not None
                                      else kind(path, component.name, description))
            slaves[component.name].instantiate(component.parameters, 0.0, t_end)
        algorithm = FixedStepAlgorithm(system, slaves, types, step, n_steps)
        observer = TimeSeriesObserver(algorithm.columns, algorithm.row, algorithm.column_indices, step, record_every,
                                      algorithm.column_types, algorithm.texts)
        report = _progress_points(progress, watch, observer)
        interrupted = _completer(algorithm, observer, step)
        compiled_loop = None if control is not None else compiled.plan(algorithm, step, n_steps, record_every, report)
        statistics = None
        if control is not None:
            loop = AdaptiveLoop(algorithm, slaves, control, observer, step, n_steps, t_end, report)
            outcome, statistics = loop.run(), loop.statistics.as_dict()
        elif compiled_loop is not None:
            outcome = compiled.run(compiled_loop, observer, step, n_steps, report, FmuCallError,
                                   (StepInterrupted, interrupted))
        else:
            outcome = _loop(algorithm, observer, step, n_steps, report, interrupted)
    finally:
        for slave in slaves.values():
            pool.release(slave) if pool is not None else slave.close()
    columns, data, texts = observer.finish()
    status, message, k, failed_at, component = outcome
    ended_at = failed_at if status == "terminated" else None
    return RunResult(columns, data, status, message, k, time.perf_counter() - started,
                     None if ended_at is not None else failed_at, component,
                     dict(zip(algorithm.columns, algorithm.column_types)), texts, ended_at, statistics)


def check_adaptive(system, descriptions, control):
    """Refuse, with a :class:`ToleranceError` before any FMU is instantiated, an adaptive step the system cannot
    take: a function block (it runs on a fixed step), an FMU that cannot vary its step, or a rollback-based
    estimate on an FMU that cannot get and set its state (or a Model Exchange one, whose solver is the master's)."""
    for connection in system.connections:
        if connection.functions:
            raise ToleranceError(f"connection {connection.source} -> {connection.target} carries a function block "
                                 "(a delay, noise or sensor), which runs on a fixed step: a tolerance needs none")
    for component in system.components:
        description = descriptions[component.name][1]
        co_simulation = description.coSimulation
        model_exchange = component.interface == "me" or co_simulation is None
        if model_exchange:
            if control.estimate == "doubling":
                raise ToleranceError(f"{component.name}: the doubling estimate sets FMU states back, and the "
                                     "master's solver state of a Model Exchange FMU is not saved: use "
                                     "the extrapolation estimate")
            continue
        if not co_simulation.canHandleVariableCommunicationStepSize:
            raise ToleranceError(f"{component.name} cannot handle a variable communication step size "
                                 "(canHandleVariableCommunicationStepSize false): it needs a fixed step")
        if control.estimate == "doubling" and not co_simulation.canGetAndSetFMUstate:
            raise ToleranceError(f"{component.name} cannot get and set its FMU state (canGetAndSetFMUstate false): "
                                 "the doubling estimate repeats steps from saved states; use the extrapolation "
                                 "estimate")


def _completer(algorithm, observer, step):
    """What both loops do with a step from point k that an FMU interrupted (hoverfmu.cosim.master.step_recovery):
    ``interrupted(interruption, k)`` completes it (None: the loop goes on to k + 1) or gives the run's outcome."""
    def interrupted(interruption, k):
        try:
            algorithm.completion.complete(interruption, k * step, step)
            return None
        except Terminated as stop:
            return ended_by(stop, algorithm.read_outputs, observer, k, step)
        except FmuCallError as error:
            return stopped_by(error, k, step, True)
    return interrupted


def _progress_points(progress, watch, observer):
    """The loop's progress callback: ``progress(k)``, and ``watch`` fed the rows recorded since its last call
    (``observer.recorded``: the compiled loop hands them over at each point)."""
    if watch is None:
        return progress
    seen = [0]

    def report(k):
        rows = observer.recorded(seen[0])
        seen[0] += len(rows)
        watch(rows)
        if progress is not None:
            progress(k)
    return report


def _loop(algorithm, observer, step, n_steps, progress, interrupted):
    """The fixed-step loop (its twin in C: compiled_loop.c, for systems without function blocks or Strings);
    ``interrupted`` completes a step an FMU interrupted (:func:`_completer`)."""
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
                return bound_left(algorithm, bounded, k, step)
            if k == n_steps:
                break
            stepping = True
            try:
                advance(t)
            except StepInterrupted as interruption:
                outcome = interrupted(interruption, k)
                if outcome is not None:
                    return outcome
            stepping = False
            k += 1
            if progress is not None and k % 1000 == 0:
                progress(k)
    except FmuCallError as error:
        return stopped_by(error, k, step, stepping)
    if progress is not None:
        progress(n_steps)
    return "ok", "", k, None, None


def _variable_stepper(slave, rolls_back):
    """``step(t, h)``: one step of ``slave`` from t over h s, of any length (Model Exchange: the master's solver)."""
    if isinstance(slave, ModelExchangeSlave):
        return lambda t, h: slave.advance(t + h)
    return lambda t, h: slave.step_from(t, h, no_set_prior=not rolls_back)


class AdaptiveLoop:
    """The loop with a tolerance instead of a step (hoverfmu.cosim.master.step_control): the same exchange, record
    and bounds as the fixed-step loop, at communication points the estimate chooses, landing on every point of
    the recorded grid of ``grid_step`` s (``n_points`` of them after 0), where rows are observed."""

    def __init__(self, algorithm, slaves, control, observer, grid_step, n_points, t_end, progress):
        self.algorithm, self.control, self.observer, self.progress = algorithm, control, observer, progress
        self.grid_step, self.n_points, self.t_end = grid_step, n_points, t_end
        self.doubling = control.estimate == "doubling"
        self.ordered = ordered = [slaves[name] for name in algorithm.order]
        self.steppers = [_variable_stepper(slave, self.doubling) for slave in ordered]
        self.savers = [slave.prepared_save_state() for slave in ordered] if self.doubling else []
        self.restorers = [slave.restore_state for slave in ordered] if self.doubling else []
        self.inputs = InputExtrapolation(algorithm.links, slaves, algorithm.row, control.order, control.held,
                                         control.derivatives, control.variable_orders)
        # the coupling signals (every connection's Float sources), else the recorded Float columns: a recorded
        # column that starts at 0 and stays tiny (J = z^2) would ask for ever shorter steps relative to itself
        coupled = [i for link in algorithm.links if carries_scalars_plainly(link)
                   for type_, i in zip(link.source_types, link.sources) if type_ in FLOATS]
        self.compared = list(dict.fromkeys(coupled)) or [
            i for i, type_ in zip(algorithm.column_indices, algorithm.column_types) if type_ in FLOATS]
        self.largest = [0.0] * len(self.compared)  # each compared column's largest magnitude so far
        self.statistics = StepStatistics(control.estimate)
        self.t, self.point = 0.0, 0

    def run(self):
        """The outcome tuple of the run, as the fixed-step loop's: in C where it can (hoverfmu.cosim.master.compiled:
        the extrapolation estimate, the fixed loop's conditions), else in Python; the same bits either way."""
        loop = self._compiled()
        return self._run_python() if loop is None else self._run_compiled(loop)

    def _compiled(self):
        if self.doubling:
            return None
        smallest, largest, h = self.control.limits(self.grid_step, self.t_end)
        settings = dict(order=self.control.order, tolerance=self.control.tolerance, power=self.control.power,
                        safety=SAFETY, fac_min=FAC_MIN, fac_max=FAC_MAX, smallest=smallest, largest=largest,
                        grid_step=self.grid_step, n_points=self.n_points, landing_slack=LANDING_SLACK,
                        landed_within=ON_GRID, residual_floor=RESIDUAL_FLOOR, h=h)
        holds = [(group.set_means, len(group.sources)) for group in self.inputs.groups]
        return compiled.adaptive_plan(self.algorithm, self.ordered, self.grid_step, self.n_points,
                                      self.observer.every, self.progress, holds, self.inputs.indices, settings,
                                      compiled.derivative_plan(self.inputs))

    def _run_compiled(self, loop):
        code, which, status = compiled.run_adaptive(loop, self.observer, self.progress)
        state, statistics = loop.state, self.statistics
        self.t, self.point = state.t, state.point
        statistics.accepted, statistics.smallest, statistics.largest = (state.accepted, state.smallest_step,
                                                                        state.largest_step)
        if code == compiled.Stop.BOUND:
            column = loop.bound_columns[which]
            # a progress point first when it landed on one, as the Python loop (none at t = 0)
            if state.landed and self.point > 0 and self.progress is not None \
                    and self.point % compiled.PROGRESS_EVERY == 0:
                self.progress(self.point)
            return self._bound_left(column)
        if code == compiled.Stop.DONE:
            return self._done()
        try:
            loop.raise_failure(code, which, status)
        except StepInterrupted as interruption:
            if interruption.terminate:
                return self._ended(Terminated(interruption.slave.name, interruption.reached, str(interruption)))
            return self._ended(interruption)
        except FmuCallError as error:
            return self._ended(error)

    def _run_python(self):
        algorithm = self.algorithm
        smallest, largest, h = self.control.limits(self.grid_step, self.t_end)
        try:
            algorithm.exchange()
            self.inputs.record(0.0)
            self._scale(self._outputs())
            outcome = self._at_point(observe=True)
            while outcome is None and self.point < self.n_points:
                next_point = (self.point + 1) * self.grid_step
                taken = landing_step(h, self.t, next_point)
                proposal = self._double(taken, smallest) if self.doubling else self._extrapolate(taken)
                if taken < h * LANDING_SLACK and proposal > taken:  # shortened to land on the grid: keep h
                    proposal = max(proposal, h)
                h = min(max(proposal, smallest), largest)
                landed = abs(self.t - next_point) <= ON_GRID * self.grid_step
                if landed:
                    self.t, self.point = next_point, self.point + 1
                outcome = self._at_point(observe=landed)
                if landed and self.progress is not None and self.point % compiled.PROGRESS_EVERY == 0:
                    self.progress(self.point)
        except (Terminated, StepInterrupted, FmuCallError) as exception:
            return self._ended(exception)
        return outcome if outcome is not None else self._done()

    def _done(self):
        if self.progress is not None:
            self.progress(self.n_points)
        return "ok", "", self.point, None, None

    def _ended(self, exception):
        """The outcome of a run that an FMU ended (Terminated), interrupted or failed at self.t."""
        if isinstance(exception, Terminated):
            return ended_by(exception, self.algorithm.read_outputs, self.observer, self.point, self.grid_step)
        if isinstance(exception, StepInterrupted):
            exception = exception.failure("the adaptive master completes no interrupted step (a Discard, an early "
                                          "return, Event Mode): run it at a fixed step")
        return self._stopped(exception)

    def _stopped(self, error):
        failed_at = error.at if error.at is not None else self.t
        status = "diverged" if error.diverged else "failed"
        return status, f"{error} (step from t = {self.t:.6g} s)", self.point, failed_at, error.instance

    def _at_point(self, observe):
        """After an exchange at self.t: record the point when it is on the grid, check the bounds."""
        if observe:
            self.observer.observe(self.point)
        bounded = self.algorithm.out_of_bounds()
        return None if not bounded else self._bound_left(bounded)

    def _bound_left(self, column):
        algorithm = self.algorithm
        value = algorithm.value(column)
        component = algorithm.column_components[algorithm.columns.index(column)]
        return "diverged", f"{column} = {value:.6g} left its bound at t = {self.t:.6g} s", self.point, self.t, component

    def _step_all(self, t, h):
        for step in self.steppers:
            try:
                step(t, h)
            except StepInterrupted as interruption:
                if interruption.terminate:
                    raise Terminated(interruption.slave.name, interruption.reached, str(interruption)) from None
                raise

    def _extrapolate(self, h):
        """One step of h s with the inputs' extrapolated means; the next step from the prediction's residual."""
        inputs = self.inputs
        predicting = len(inputs.times) > 1
        inputs.hold(h)
        self._step_all(self.t, h)
        self.t += h
        self.algorithm.exchange()
        error = inputs.residual() / self.control.tolerance if predicting else None
        inputs.record(self.t)
        self.statistics.accept(h)
        return h if error is None else self.control.next_step(h, error)

    def _outputs(self):
        row = self.algorithm.row
        return [row[i] for i in self.compared]

    def _double(self, h, smallest):
        """A step of h s checked against two of h/2 from the same saved states; rejected (done again shorter)
        while its error exceeds the tolerance and h the smallest step.  Returns the next step."""
        inputs, control = self.inputs, self.control
        while True:
            for save in self.savers:
                save()
            history = inputs.snapshot()
            inputs.hold(h)
            whole = self._whole_step(h)
            self._restore(history)
            halves = self._halves(h)
            error = self._doubling_error(whole, halves, h)
            if error <= 1 or h <= smallest * (1 + 1e-12):
                self.statistics.accept(h / 2)
                self.statistics.accept(h / 2)
                self._scale(halves)
                return control.next_step(h, error)
            self.statistics.rejected += 1
            self._restore(history)
            h = max(control.next_step(h, error), smallest)

    def _whole_step(self, h):
        try:
            self._step_all(self.t, h)
        except StepInterrupted as interruption:
            if not interruption.discarded:
                raise
            return None  # a Discard: as an error beyond any tolerance
        self.algorithm.exchange()
        return self._outputs()

    def _halves(self, h):
        half, inputs = h / 2, self.inputs
        for i in range(2):
            inputs.hold(half)
            self._step_all(self.t + i * half, half)
            self.algorithm.exchange()
            inputs.record(self.t + (i + 1) * half)
        self.t += h
        return self._outputs()

    def _restore(self, history):
        """Every FMU back to the states saved at self.t, the exchange of that point again, the input history."""
        for restore in self.restorers:
            restore()
        self.t = history[0][-1]
        self.inputs.restore(history)
        self.algorithm.exchange()

    def _scale(self, outputs):
        self.largest = [max(m, abs(v)) for m, v in zip(self.largest, outputs)]

    def _doubling_error(self, whole, halves, h):
        """max |whole - halves| / (2^q - 1) relative to each column's largest magnitude, per unit step (t_end / h),
        over the tolerance: Richardson's estimate of the halves' error, the sum over the run about the tolerance."""
        if whole is None:
            return float("inf")
        q = self.control.power
        worst = 0.0
        for a, b, m in zip(whole, halves, self.largest):
            scale = max(m, abs(b), 1e-12)
            worst = max(worst, abs(a - b) / scale)
        error = worst / (2 ** q - 1) * (self.t_end / h) / self.control.tolerance
        return error if isfinite(error) else float("inf")

