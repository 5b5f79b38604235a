"""A tolerance instead of a step (hoverfmu.cosim.master.step_control): the error follows the tolerance, the
fixed step is untouched, bad input is one line and exit 2.  Short runs only; the figures are
benchmarks/bench_tolerance.py's."""

import json

import numpy as np
import pytest

from hoverfmu.cosim.cli import main
from hoverfmu.cosim.hover.api import reference, run
from hoverfmu.cosim.hover.scenario import Scenario
from hoverfmu.cosim.master.execution import simulate
from hoverfmu.cosim.master.step_control import StepControl, ToleranceError
from hoverfmu.cosim.master.system import Component, Connection, SystemDescription

T_END = 0.5  # s: 12 wing beats of the hawkmoth, enough for the tau wiring's hold error to show
GRID = 0.01


@pytest.fixture(scope="module")
def tau_reference():
    ref, _ = reference(Scenario(wiring="tau", t_end=T_END, step=GRID / 10, record_every=10))
    return ref.column("z")


def error_of(result, z_ref):
    return float(np.max(np.abs(result.column("z") - z_ref)) / np.max(np.abs(z_ref)))


def test_the_error_follows_the_tolerance_and_the_steps_grow_with_it(native_fmu_dir, tau_reference):
    """Within 10x of the tolerance at 1e-3 and 1e-5 (the issue's bound), and the looser one takes fewer steps."""
    found = {}
    for tol in (1e-3, 1e-5):
        result, summary = run(Scenario(wiring="tau", t_end=T_END, step=GRID, native=True, tolerance=tol),
                              native_fmu_dir)
        assert result.status == "ok" and summary["rejected_steps"] == 0  # the extrapolation estimate rejects none
        found[tol] = (error_of(result, tau_reference), summary["communication_steps"])
        assert 0.1 <= found[tol][0] / tol <= 10, found
        assert summary["smallest_step_s"] <= summary["largest_step_s"] <= GRID
    assert found[1e-3][1] < found[1e-5][1] / 3, found


def test_doubling_rejects_steps_and_meets_its_tolerance(native_fmu_dir, tau_reference):
    from hoverfmu.cosim.hover.fmu_store import fmu_paths

    scenario = Scenario(wiring="tau", t_end=T_END, step=GRID, native=True)
    paths = fmu_paths(native_fmu_dir, scenario.setup.models, scenario.kind)
    adaptive = simulate(scenario.setup.system, paths, GRID, T_END, control=StepControl(1e-4, "doubling"))
    assert adaptive.status == "ok" and adaptive.step_control["rejected_steps"] >= 1  # the first step is too long
    assert error_of(adaptive, tau_reference) <= 10 * 1e-4


def test_no_tolerance_is_the_fixed_step_bit_for_bit(native_fmu_dir):
    """The default runs the compiled loop as before: the same trace with control=None as without the argument."""
    scenario = Scenario(wiring="tau", t_end=0.1, step=1e-3, native=True)
    from hoverfmu.cosim.hover.fmu_store import fmu_paths

    paths = fmu_paths(native_fmu_dir, scenario.setup.models, scenario.kind)
    plain = simulate(scenario.setup.system, paths, 1e-3, 0.1)
    given = simulate(scenario.setup.system, paths, 1e-3, 0.1, control=None)
    assert np.array_equal(plain.data, given.data) and plain.step_control is None
    assert "tolerance" not in scenario.to_dict()  # summaries and sweep ids of fixed-step runs stay as they were


def test_summary_json_reports_the_steps(native_fmu_dir, tmp_path):
    out = tmp_path / "out"
    assert main(["run", "--wiring", "tau", "--t-end", "0.1", "--step", "0.01", "--tolerance", "1e-3", "--native",
                 "--fmu-dir", str(native_fmu_dir), "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["communication_steps"] > 10 and summary["rejected_steps"] == 0
    assert 0 < summary["smallest_step_s"] <= summary["largest_step_s"] <= 0.01


@pytest.mark.parametrize("arguments", [["--tolerance", "0"], ["--tolerance", "-1e-3"], ["--tolerance", "inf"],
                                       ["--tolerance", "nan"], ["--tolerance", "1e-3", "--delay", "0.01"],
                                       ["--tolerance-derivatives"],
                                       ["--tolerance", "1e-3", "--tolerance-derivatives=yes"]],
                         ids=lambda a: " ".join(a))
def test_bad_tolerance_exits_2_with_one_line_and_writes_nothing(native_fmu_dir, tmp_path, capsys, arguments):
    out = tmp_path / "out"
    assert main(["run", *arguments, "--t-end", "0.1", "--native", "--fmu-dir", str(native_fmu_dir),
                 "--out", str(out)]) == 2
    error = capsys.readouterr().err
    assert error.startswith("hoverfmu: error: ") and error.count("\n") == 1, error
    assert not out.exists()


def test_doubling_on_an_fmu_without_state_is_refused_before_it_runs(tmp_path):
    """tests/third_party's Oscillator gets and sets its state: the doubling estimate runs on it; a copy whose
    model description declares no canGetAndSetFMUstate is refused before it runs (the extrapolation runs)."""
    import third_party

    why = third_party.missing_compiler()
    if why:
        pytest.skip(why)
    oscillator = third_party.build_c_fmu("Oscillator", tmp_path)
    stateless = third_party.with_description(oscillator, tmp_path / "Stateless.fmu", lambda text: text.replace(
        'canGetAndSetFMUstate="true"', ""))
    system = SystemDescription(components=(Component("a", "Oscillator"), Component("b", "Oscillator")),
                               connections=(Connection("a.x", "b.F"), Connection("b.x", "a.F")),
                               observed={"x": "a.x"})
    doubled = simulate(system, {"Oscillator": oscillator}, 0.01, 0.2, control=StepControl(1e-4, "doubling"))
    assert doubled.status == "ok" and doubled.step_control["communication_steps"] > 20
    paths = {"Oscillator": stateless}
    with pytest.raises(ToleranceError, match="a cannot get and set its FMU state"):
        simulate(system, paths, 0.01, 0.1, control=StepControl(1e-4, "doubling"))
    result = simulate(system, paths, 0.01, 1.0, control=StepControl(1e-4))  # the extrapolation estimate runs
    assert result.status == "ok" and result.step_control["communication_steps"] > 100


def test_oscillators_with_an_internal_solver_follow_the_tolerance_in_fewer_steps(tmp_path):
    """Two Oscillators whose accuracy does not depend on the communication step (RK4 substeps of at most 1 ms,
    as an exporter's fixed internal step), each driven by the other's x: against the exact solution of the
    linear system, the extrapolation estimate's error stays within [0.1, 10] x the tolerance (the target) at
    1e-4 and 1e-6, and at 1e-4 it is below the fixed 2^-12 s run's with under a third of its steps
    (benchmarks/bench_tolerance.py over 20 s: 0.06 of the steps, 0.1 of the error; error / tolerance 0.38 and
    0.43)."""
    import third_party
    from third_party import oscillators

    why = third_party.missing_compiler()
    if why:
        pytest.skip(why)
    paths = {"Oscillator": third_party.build_c_fmu("Oscillator", tmp_path)}
    grid, t_end = 1 / 64, 5.0
    exact = oscillators.exact(np.arange(int(t_end / grid) + 1) * grid)
    system = oscillators.system(oscillators.RK4_SUBSTEP)
    fixed = simulate(system, paths, grid / 64, t_end, 64)
    runs = {tol: simulate(system, paths, grid, t_end, 1, control=StepControl(tol)) for tol in (1e-4, 1e-6)}
    for tol, result in runs.items():
        error = oscillators.relative_error(result, exact)
        assert 0.1 <= error / tol <= 10, (tol, error)
    assert oscillators.relative_error(runs[1e-4], exact) < oscillators.relative_error(fixed, exact)
    assert 3 * runs[1e-4].step_control["communication_steps"] < fixed.steps


def test_derivatives_reach_the_run_from_the_command_line(native_fmu_dir, tmp_path):
    """run --tolerance-derivatives: the scenario records it, and the run is not the one without it (fewer steps
    on the tau wiring, docs/master.md); without the flag the summary's scenario has no such key."""
    summaries = {}
    for flag in ([], ["--tolerance-derivatives"]):
        out = tmp_path / f"out{len(flag)}"
        assert main(["run", "--wiring", "tau", "--t-end", "0.2", "--step", "0.01", "--tolerance", "1e-3", *flag,
                     "--native", "--fmu-dir", str(native_fmu_dir), "--out", str(out)]) == 0
        summaries[bool(flag)] = json.loads((out / "summary.json").read_text())
    assert "tolerance_derivatives" not in summaries[False]["scenario"]
    assert summaries[True]["scenario"]["tolerance_derivatives"] is True
    assert summaries[True]["communication_steps"] < summaries[False]["communication_steps"]


@pytest.mark.parametrize("where", ["scenario", "system"])
def test_a_bad_derivatives_value_in_a_file_exits_2_with_one_line(native_fmu_dir, tmp_path, capsys, where):
    """tolerance_derivatives = "yes" in a scenario file, or in a system file's [experiment]: one line, exit 2."""
    path = tmp_path / f"{where}.toml"
    if where == "scenario":
        path.write_text('wiring = "tau"\nt_end = 0.1\ntolerance = 1e-3\ntolerance_derivatives = "yes"\n')
        options = ["--native", "--fmu-dir", str(native_fmu_dir)]
    else:
        path.write_text(f"""[experiment]
stop_time = 0.1
step = 0.01
tolerance = 1e-3
tolerance_derivatives = "yes"

[components.plant]
fmu = "{native_fmu_dir / 'FlappingPlant.fmu'}"

[components.controller]
fmu = "{native_fmu_dir / 'EsController.fmu'}"

[[connections]]
from = "plant.z"
to = "controller.z"

[[connections]]
from = "controller.tau"
to = "plant.tau"
""")
        options = []
    out = tmp_path / "out"
    assert main(["run", str(path), *options, "--out", str(out)]) == 2
    error = capsys.readouterr().err
    assert error.startswith("hoverfmu: error: ") and error.count("\n") == 1, error
    assert "tolerance_derivatives must be true or false" in error and not out.exists()


def test_step_control_refuses_derivatives_it_cannot_use():
    with pytest.raises(ToleranceError, match="derivatives must be true or false"):
        StepControl(1e-3, derivatives="yes")
    with pytest.raises(ToleranceError, match="need an order of 1 or 2"):
        StepControl(1e-3, "doubling", order=0, derivatives=True)
    assert StepControl(1e-3).derivatives is False  # off by default
