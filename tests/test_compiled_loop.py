"""The compiled master loop (cosim/master/compiled_loop.c) does exactly what the Python loop does.

Both loops make the same prepared FMI calls in the same order, so the recorded
data, status, message, failure time and progress points must be identical,
not close: every comparison here is exact.  The same holds, and is tested in
tests/test_third_party.py, for FMUs of other exporters, FMI 3.0 and every type.
"""

import numpy as np
import pytest

from hoverfmu.cosim import Scenario
from hoverfmu.cosim.master import compiled
from hoverfmu.cosim.master.execution import simulate
from hoverfmu.fmus.compiler import missing_reason

CASES = {
    "es": dict(),
    "pid": dict(controller="pid", t_end=1.0),
    "open loop, decimated": dict(controller="open-loop", record_every=7),
    "bound left": dict(params={"plant.kd1": 0.0, "plant.kd2": 0.0, "controller.K": 1e9}),
    "non-finite state": dict(params={"plant.kd1": 0.0, "plant.kd2": 0.0, "plant.kd3": 0.0, "controller.a": 1e150}),
    "wdot2 as published": dict(objective="wdot2"),
    "tau wiring": dict(wiring="tau", step=1e-4, t_end=0.5, record_every=10),
}


@pytest.fixture(autouse=True)
def _compiler():
    if missing_reason("linux64") is not None:
        pytest.skip(f"{missing_reason('linux64')}: the master loop cannot be compiled, the Python loop runs")


def both_loops(scenario, paths, monkeypatch):
    """(outcome of the Python loop, outcome of the compiled loop), each (result, progress points)."""
    outcomes = []
    for force_python in (True, False):
        monkeypatch.setattr(compiled, "_run", False if force_python else None)
        progress = []
        result = simulate(scenario.setup.system, paths, scenario.step, scenario.t_end, scenario.record_every,
                          progress.append)
        outcomes.append((result, progress))
    return outcomes


def assert_identical(python, compiled_):
    (a, progress_a), (b, progress_b) = python, compiled_
    assert a.columns == b.columns and a.data.shape == b.data.shape
    assert np.array_equal(a.data, b.data, equal_nan=True)
    assert (a.status, a.message, a.steps, a.failed_at_s) == (b.status, b.message, b.steps, b.failed_at_s)
    assert progress_a == progress_b


@pytest.mark.parametrize("kind, case", [("native", case) for case in CASES]
                         + [("pythonfmu", "es"), ("pythonfmu", "bound left")])  # 10x the time: two cases
def test_the_compiled_loop_gives_the_python_loops_run(fmu_dirs, kind, case, monkeypatch):
    scenario = Scenario(**{"t_end": 2.0, **CASES[case]})
    python, compiled_ = both_loops(scenario, fmu_dirs[kind], monkeypatch)
    assert_identical(python, compiled_)
    if case in ("bound left", "non-finite state", "wdot2 as published"):
        assert python[0].status == "diverged" and python[0].failed_at_s is not None


def test_the_compiled_loop_runs_when_it_can_and_only_then(fmu_dirs, monkeypatch):
    """Used for connections without blocks (whatever the FMUs); a function block runs in Python."""
    runs = []
    original = compiled.run
    monkeypatch.setattr(compiled, "run", lambda *args: runs.append(1) or original(*args))
    monkeypatch.setattr(compiled, "_run", None)
    for options, expected in ((dict(), 1), (dict(delay=0.02), 0), (dict(noise_var=1e-6), 0)):
        scenario = Scenario(t_end=0.2, native=True, **options)
        runs.clear()
        simulate(scenario.setup.system, fmu_dirs["native"], scenario.step, scenario.t_end)
        assert len(runs) == expected, options


@pytest.mark.parametrize("kind", ["native", "pythonfmu"])
def test_runs_from_a_pool_of_loaded_fmus_are_fresh_runs(fmu_dirs, kind):
    """A SlavePool loads each FMU once and instantiates it per run: after other runs (one of them diverged)
    the same scenario gives bit for bit what freshly loaded FMUs give."""
    from hoverfmu.cosim.master.execution import SlavePool

    scenarios = [Scenario(t_end=0.5), Scenario(t_end=0.5, **CASES["bound left"]), Scenario(t_end=0.5, w0=0.3),
                 Scenario(t_end=0.5)]
    paths = fmu_dirs[kind]
    pool = SlavePool()
    try:
        pooled = [simulate(s.setup.system, paths, s.step, s.t_end, pool=pool) for s in scenarios]
    finally:
        pool.close()
    for scenario, result in zip(scenarios, pooled):
        fresh = simulate(scenario.setup.system, paths, scenario.step, scenario.t_end)
        assert np.array_equal(fresh.data, result.data) and (fresh.status, fresh.message) == (result.status,
                                                                                             result.message)
    assert pooled[1].status == "diverged" and np.array_equal(pooled[0].data, pooled[3].data)


@pytest.mark.parametrize("loop", ["python", "compiled"])
def test_a_watch_sees_every_recorded_row_once_and_can_stop_the_run(fmu_dirs, loop, monkeypatch):
    monkeypatch.setattr(compiled, "_run", False if loop == "python" else None)
    scenario, paths = Scenario(t_end=5.0), fmu_dirs["native"]  # 2500 steps: progress points at 1000, 2000, end
    seen = []
    result = simulate(scenario.setup.system, paths, scenario.step, scenario.t_end, watch=seen.append)
    assert [len(rows) for rows in seen] == [1000, 1000, 501]
    assert np.array_equal(np.vstack(seen), result.data[:, 1:])

    class Enough(Exception):
        pass

    def stop(rows):
        raise Enough
    with pytest.raises(Enough):
        simulate(scenario.setup.system, paths, scenario.step, scenario.t_end, watch=stop)


ADAPTIVE_CASES = {
    "tau, order 1": dict(scenario=dict(wiring="tau", t_end=0.5), tolerance=1e-3, order=1),
    # 1000 grid points: a progress point inside the run; decimated rows and a pending last one
    "order 2, decimated": dict(scenario=dict(wiring="tau", t_end=0.5, step=5e-4, record_every=3), tolerance=1e-5,
                               order=2),
    "bound left": dict(scenario=dict(t_end=2.0, **CASES["bound left"]), tolerance=1e-3, order=1),
    "non-finite state": dict(scenario=dict(t_end=2.0, **CASES["non-finite state"]), tolerance=1e-3, order=2),
    # the output derivatives and FMI 2.0 input derivatives (StepControl.derivatives): the tau wiring interpolates
    # both ways, the harmonic one the controller's z only, the PID its z; order 2 reads z's second derivative
    "tau, derivatives": dict(scenario=dict(wiring="tau", t_end=0.5), tolerance=1e-3, order=1, derivatives=True),
    "order 2, derivatives, decimated": dict(scenario=dict(wiring="tau", t_end=0.5, step=5e-4, record_every=3),
                                            tolerance=1e-5, order=2, derivatives=True),
    "es, derivatives": dict(scenario=dict(t_end=0.5), tolerance=1e-4, order=2, derivatives=True),
    "pid, derivatives": dict(scenario=dict(controller="pid", t_end=0.5), tolerance=1e-4, order=1, derivatives=True),
}


def both_adaptive_loops(system, paths, grid, t_end, control, every, monkeypatch):
    """(Python AdaptiveLoop's, compiled one's) (result, progress points); fails unless the second ran in C."""
    outcomes, ran = [], []
    original = compiled.run_adaptive
    monkeypatch.setattr(compiled, "run_adaptive", lambda *args: ran.append(1) or original(*args))
    for force_python in (True, False):
        monkeypatch.setattr(compiled, "_run", False if force_python else None)
        progress = []
        result = simulate(system, paths, grid, t_end, every, progress.append, control=control)
        outcomes.append((result, progress))
    assert ran == [1], "the adaptive loop did not run in C"
    return outcomes


def assert_same_adaptive_run(python, compiled_):
    assert_identical(python, compiled_)
    (a, _), (b, _) = python, compiled_
    assert (a.component, a.terminated_at_s, a.step_control) == (b.component, b.terminated_at_s, b.step_control)


@pytest.mark.parametrize("case", ADAPTIVE_CASES)
def test_the_compiled_adaptive_loop_gives_the_python_loops_run(native_fmu_dir, case, monkeypatch):
    """The extrapolation estimate in C (compiled_loop.c, hv_master_adaptive): the same trace, step statistics,
    outcome and progress points, bit for bit, as hoverfmu.cosim.master.execution.AdaptiveLoop in Python."""
    from hoverfmu.cosim.hover.fmu_store import fmu_paths, variable_orders
    from hoverfmu.cosim.master.step_control import StepControl

    spec = ADAPTIVE_CASES[case]
    scenario = Scenario(native=True, **spec["scenario"])
    paths = fmu_paths(native_fmu_dir, scenario.setup.models, scenario.kind)
    control = StepControl(spec["tolerance"], order=spec["order"], held=("controller",),  # as hover.api.run
                          derivatives=spec.get("derivatives", False), variable_orders=variable_orders)
    python, compiled_ = both_adaptive_loops(scenario.setup.system, paths, scenario.step, scenario.t_end, control,
                                            scenario.record_every, monkeypatch)
    assert_same_adaptive_run(python, compiled_)
    if control.derivatives:  # they were used: the run is not the one without them
        plain = simulate(scenario.setup.system, paths, scenario.step, scenario.t_end, scenario.record_every,
                         control=StepControl(spec["tolerance"], order=spec["order"], held=("controller",)))
        assert not np.array_equal(plain.data, python[0].data)
    result = python[0]
    if case in ("bound left", "non-finite state"):
        assert result.status == "diverged" and result.failed_at_s is not None
    else:  # adaptive steps are no longer than the grid's
        assert result.status == "ok" and result.step_control["communication_steps"] > scenario.t_end / scenario.step
    if case == "order 2, decimated":
        assert python[1] == [1000, 1000]


def test_the_compiled_adaptive_loop_with_fmi3_output_derivatives_gives_the_python_loops_run(native3_fmu_dir,
                                                                                         monkeypatch):
    """FMI 3.0: fmi3GetOutputDerivatives' values in the extrapolation (no input derivatives in FMI 3.0)."""
    from hoverfmu.cosim.hover.fmu_store import fmu_paths, variable_orders
    from hoverfmu.cosim.master.step_control import StepControl

    scenario = Scenario(fmi=3, wiring="tau", t_end=0.5)
    paths = fmu_paths(native3_fmu_dir, scenario.setup.models, scenario.kind)
    control = StepControl(1e-4, order=2, held=("controller",), derivatives=True, variable_orders=variable_orders)
    python, compiled_ = both_adaptive_loops(scenario.setup.system, paths, scenario.step, scenario.t_end, control,
                                            1, monkeypatch)
    assert_same_adaptive_run(python, compiled_)
    assert python[0].status == "ok"


@pytest.fixture(scope="module")
def third_party_fmus(tmp_path_factory):
    import third_party

    why = third_party.missing_compiler()
    if why:
        pytest.skip(why)
    out = tmp_path_factory.mktemp("third_party_adaptive")
    return {name: third_party.build_c_fmu(name, out) for name in ("NoStep2", "Oscillator", "Clocked3")}


@pytest.mark.parametrize("case, status", [("terminated", "terminated"), ("discarded", "failed"),
                                          ("event mode, FMI 3.0", "failed")])
def test_the_compiled_adaptive_loop_ends_as_the_python_loop_does(third_party_fmus, case, status, monkeypatch):
    """An FMU that asks to end (NoStep2's fmi2Terminated), discards a step (NoStep2's max_step) or needs Event
    Mode (Clocked3, FMI 3.0) ends both loops alike: the C loop returns a code, Python makes the same outcome."""
    from hoverfmu.cosim.master.step_control import StepControl
    from hoverfmu.cosim.master.system import Component, Connection, SystemDescription

    parameters = {"terminated": {"terminate_at": 0.237}, "discarded": {"max_step": 0.004}}.get(case, {})
    source = Component("source", "Clocked3" if "3.0" in case else "NoStep2", parameters)
    system = SystemDescription(components=(source, Component("mass", "Oscillator")),
                               connections=(Connection(f"source.{'x' if '3.0' in case else 'y'}", "mass.F"),),
                               observed={"x": "mass.x", "source": "source.x" if "3.0" in case else "source.y"})
    python, compiled_ = both_adaptive_loops(system, third_party_fmus, 0.01, 1.0, StepControl(1e-4), 1, monkeypatch)
    assert_same_adaptive_run(python, compiled_)
    assert python[0].status == status, python[0].message
