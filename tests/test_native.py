"""The native (C) FMUs beside the pythonfmu ones, in Model Exchange, from their sources and on win64.

* No drift: both kinds step by step through our master, on every species,
  controller and objective (and the ES filter options), must give the same
  trajectory to 1e-10 relative over 1 s (the kinds' bound; today they agree
  bit for bit), and each model alone under seeded random inputs and step
  lengths, so that a difference points at one model.
* Co-Simulation derivatives: each model's maxOutputDerivativeOrder and canInterpolateInputs are its table's;
  its output derivatives match central differences (FMI 2.0 and 3.0); an input derivative makes the input a
  ramp over the step (FMI 2.0); an order beyond the declared one is an error with its reason logged.
* Model Exchange: the plant under fmpy's CVode against the stored open-loop
  trace; ES and PID closed around the ME plant (a scipy driver over fmpy's
  FMU2Model) against the reference solver; the PID's refusal of ME without a
  rate input.
* Sources: fmpy's CMake build of ``sources/`` (in CMake's default C dialect)
  gives the same numbers; two such builds opened RTLD_GLOBAL keep their own
  symbols (the sources hide everything but the fmi2* functions).
* win64: tests/native_host/host.c cross-compiled with mingw-w64 and run under
  wine on the win64 DLLs gives the linux64 numbers.
* ``hoverfmu verify --all --native``: every stored trace passes.
"""

import ctypes
import shutil
import subprocess
import zipfile
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import (
    FMU2Model,
    calloc,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2Real,
    free,
)
from scipy.integrate import solve_ivp
from slave_calls import real_getter, real_setter, stepper
from test_native_host import HOST_SOURCE, host_arguments

from hoverfmu.cosim import Scenario, reference
from hoverfmu.cosim.hover.reference_solver import default_max_step
from hoverfmu.cosim.master.execution import simulate
from hoverfmu.cosim.master.slave import FmuSlave
from hoverfmu.cosim.verification.traces import StoredTrace, paths, stored_names
from hoverfmu.cosim.verification.verify import compare, compare_signals
from hoverfmu.fmus.common.physics import G
from hoverfmu.fmus.common.species import SPECIES, species_parameters
from hoverfmu.fmus.common.variables import fmi_type
from hoverfmu.fmus.compiler import find_compiler, fmi_headers, missing_reason
from hoverfmu.fmus.models import model_class

DRIFT_REL = 1e-10
"""The bound on the difference of the two kinds, relative to each signal's largest magnitude."""


def disagreeing_columns(a, b, rel):
    """{column index: (max difference, max magnitude)} of the columns of a and b that differ by more than
    rel x the largest magnitude in a (a column of zeros must be matched exactly)."""
    diff = np.max(np.abs(a - b), axis=0)
    scale = np.max(np.abs(a), axis=0)
    return {i: (float(d), float(s)) for i, (d, s) in enumerate(zip(diff, scale)) if not d <= rel * s}


# --- 1. no drift: closed loops through our master --------------------------------------------

def drift_cases():
    """{id: Scenario options}: every species x controller/objective, then the ES and PID options (hawkmoth)."""
    cases = {}
    for species in SPECIES:
        K_wdot2 = species_parameters(species)["K_wdot2"]
        cases[f"{species}-es-z2"] = dict(species=species)
        # as published, J = wdot^2 diverges within 0.2 s (docs/report-quick section 10): compared up to
        # there; with K/g^2 (wdot in g) it runs the whole second
        cases[f"{species}-es-wdot2"] = dict(species=species, objective="wdot2")
        cases[f"{species}-es-wdot2-K/g2"] = dict(species=species, objective="wdot2",
                                                 params={"K": K_wdot2 / G**2})
        cases[f"{species}-es-lift"] = dict(species=species, objective="lift")
        cases[f"{species}-open-loop"] = dict(species=species, controller="open-loop")
        cases[f"{species}-pid-ga"] = dict(species=species, controller="pid", pid_gains="ga")
    cases.update({
        "hawkmoth-table-coefficients": dict(coefficients="table"),
        "es-washout": dict(params={"controller.omega_h": 20.0}),
        "es-low-pass": dict(params={"controller.omega_l": 50.0}),
        "es-phase": dict(params={"controller.phase": 0.3}),
        "es-washout-low-pass-phase": dict(params={"controller.omega_h": 20.0, "controller.omega_l": 50.0,
                                                  "controller.phase": 0.3}),
        "es-no-extrapolation": dict(params={"controller.extrapolate": False}),
        "es-smooth-abs": dict(params={"plant.smooth_n": 50.0}),
        "es-tau-wiring": dict(wiring="tau"),
        "es-delay-noise": dict(delay=0.02, noise_var=1e-6, seed=3),
        "pid-hand": dict(controller="pid", pid_gains="hand"),
        "pid-differenced": dict(controller="pid", params={"controller.rate_input": False}),
        "pid-no-extrapolation": dict(controller="pid", params={"controller.extrapolate": False}),
    })
    return cases


DRIFT_CASES = drift_cases()


@pytest.mark.parametrize("options", DRIFT_CASES.values(), ids=DRIFT_CASES.keys())
def test_both_kinds_give_the_same_closed_loop(fmu_dirs, options):
    scenario = Scenario(t_end=1.0, **options)
    setup = scenario.setup
    runs = {kind: simulate(setup.system, fmu_dirs[kind], scenario.step, scenario.t_end) for kind in fmu_dirs}
    python, native = runs["pythonfmu"], runs["native"]
    assert native.columns == python.columns
    assert (native.status, native.message, native.steps, native.failed_at_s) == \
        (python.status, python.message, python.steps, python.failed_at_s)
    assert native.data.shape == python.data.shape and len(native.data) > 1
    differing = disagreeing_columns(python.data, native.data, DRIFT_REL)
    assert not differing, {python.columns[i]: v for i, v in differing.items()}


# --- 1b. no drift: each model alone under seeded random inputs --------------------------------

INPUTS = {
    # model: {input: (mean, standard deviation)}: around the hovering values each model sees
    "FlappingPlant": {"tau": (0.0, 500.0), "tau_bias": (0.0, 500.0), "tau_sin": (0.0, 3000.0),
                      "tau_cos": (29356.0, 3000.0)},  # tau_cos: the hawkmoth trim amplitude a*Omega
    "EsController": {"z": (0.0, 0.05), "w_dot": (0.0, 2.0), "J_in": (1e-3, 1e-3)},
    "PidController": {"z": (0.1, 0.05), "z_dot": (0.0, 0.2)},
    "TransportDelay": {"u": (0.0, 1.0)},
    "GaussianNoise": {"u": (0.0, 1.0)},
}
ALONE = [
    ("FlappingPlant", {}), ("FlappingPlant", {"smooth_n": 50.0, "w0": -0.1, "phi_dot0": 30.0}),
    ("FlappingPlant", {k: v for k, v in species_parameters("hummingbird").items()
                       if k in ("kd1", "kL", "kd2", "kd3", "f")}),
    ("EsController", {}), ("EsController", {"objective": 2, "extrapolate": False, "K": 0.5}),
    ("EsController", {"objective": 3, "omega_h": 20.0, "omega_l": 50.0, "phase": 0.3}),
    ("PidController", {"rate_input": True}), ("PidController", {}),
    ("PidController", {"extrapolate": False, "U0": 1e-3}),
    ("TransportDelay", {"delay": 0.047}), ("TransportDelay", {"delay": 0.0}),
    ("GaussianNoise", {"variance": 1e-4, "seed": 7}),
]


def compared_variables(name):
    """The Real outputs and locals of a model (what both kinds compute)."""
    return [v.name for v in model_class(name).VARIABLES
            if fmi_type(v) == "Real" and v.causality in ("output", "local")]


def drive_alone(path, name, parameters, inputs, steps):
    """Rows of every compared variable at each communication point (its inputs set) and after the last step."""
    slave = FmuSlave(path, name.lower())
    try:
        slave.instantiate(parameters, 0.0, 2.0)
        set_inputs, get = real_setter(slave, list(INPUTS[name])), real_getter(slave, compared_variables(name))
        do_step, rows = stepper(slave), []
        for (t, h), values in zip(steps, inputs):
            set_inputs(values)
            rows.append(get())
            do_step(t, h)
        rows.append(get())
        return np.array(rows)
    finally:
        slave.close()


@pytest.mark.parametrize("name, parameters", ALONE, ids=[f"{n}-{i}" for i, (n, _) in enumerate(ALONE)])
def test_each_model_alone_gives_the_same_outputs_under_random_inputs(fmu_dirs, name, parameters):
    rng = np.random.default_rng(20240901)  # seeded: the same inputs every run
    lengths = 2e-3 * rng.uniform(0.5, 1.5, 500)  # variable steps: the extrapolations use the last h
    starts = np.concatenate(([0.0], np.cumsum(lengths)[:-1]))  # t_k as a master accumulates it
    means, stds = np.array(list(INPUTS[name].values())).T
    inputs = means + stds * rng.standard_normal((len(lengths), len(means)))
    steps = list(zip(starts, lengths))
    python = drive_alone(fmu_dirs["pythonfmu"][name], name, parameters, inputs, steps)
    native = drive_alone(fmu_dirs["native"][name], name, parameters, inputs, steps)
    assert np.all(np.isfinite(python)) and np.max(np.abs(python)) > 0  # a live run, not all zeros
    differing = disagreeing_columns(python, native, DRIFT_REL)
    assert not differing, {compared_variables(name)[i]: v for i, v in differing.items()}


# --- 1c. Co-Simulation derivatives: output derivatives, FMI 2.0 input derivatives ------------------------

DERIVED = [name for name in ("FlappingPlant", "EsController", "PidController", "PitchingPlant")]
"""The native models whose tables declare derivatives (Var.derivatives)."""
DERIVATIVE_INPUTS = {"FlappingPlant": {"tau_cos": 29356.0}, "EsController": {"z": 0.02},
                     "PidController": {"z": 0.12},
                     "PitchingPlant": {"tau_cos": 29356.0, "stroke_mean": 0.2}}
"""Inputs held over the finite difference's steps, near each model's hover (the plant's trim amplitude a*Omega)."""
DERIVATIVE_PARAMETERS = {"PitchingPlant": {"pitch_free": True, "u0": 0.1, "theta0": 0.05, "q0": 0.3}}
"""The pitching plant with its pitch free and moving: x, theta live too."""


def declared(name, causality):
    return {v.name: v.derivatives for v in model_class(name).VARIABLES if v.causality == causality}


@pytest.mark.parametrize("fmi", (2, 3))
def test_declared_derivative_capabilities_are_the_tables(native_fmu_dir, native3_fmu_dir, fmi):
    """maxOutputDerivativeOrder is the table's highest output order, canInterpolateInputs (FMI 2.0) whether any
    input declares one; every model, derivatives or not."""
    from hoverfmu.fmus.models import ALL_MODELS

    folder = native_fmu_dir if fmi == 2 else native3_fmu_dir
    for name in ALL_MODELS:
        cs = read_model_description(str(folder / f"{name}.fmu")).coSimulation
        assert cs.maxOutputDerivativeOrder == max(declared(name, "output").values()), name
        if fmi == 2:
            assert cs.canInterpolateInputs == any(declared(name, "input").values()), name
    assert set(DERIVED) == {n for n in ALL_MODELS if any(declared(n, "output").values())}


def derivative_reader(slave, pairs):
    """A function returning the output derivatives [(output, order)] now, through the master's prepared call."""
    values = (ctypes.c_double * len(pairs))()
    get = slave.prepared_derivatives("get", [n for n, _ in pairs], [o for _, o in pairs], values)

    def read():
        get()
        return values[:]
    return read


@pytest.mark.parametrize("fmi", (2, 3))
@pytest.mark.parametrize("name", DERIVED)
def test_output_derivatives_match_a_finite_difference(native_fmu_dir, native3_fmu_dir, name, fmi):
    """At several instants t1, the FMU's d/dt and d2/dt2 of each output its table declares against the central
    differences over two steps of h = 1e-5 s around t1 (inputs held).  Truncation: h^2/6 |y'''| for the first
    difference, h^2/12 |y''''| for the second, relative (omega h)^2/6 with omega the fastest frequency (2 x 2 pi x
    26 Hz, w_dot's): 2e-6; rounding eps |y| / h^2 is below 1e-7 of the second derivatives; RK4 over 1e-5 s adds
    nothing measurable.  So 1e-4 of each derivative's largest magnitude over the instants leaves 50x."""
    folder = native_fmu_dir if fmi == 2 else native3_fmu_dir
    pairs = [(n, order) for n, highest in declared(name, "output").items() for order in range(1, highest + 1)]
    outputs = sorted({n for n, _ in pairs})
    slave = FmuSlave(folder / f"{name}.fmu", name.lower())
    h, grid, found, reported = 1e-5, 1e-3, [], []
    try:
        slave.instantiate(DERIVATIVE_PARAMETERS.get(name, {}), 0.0, 1.0)
        inputs = DERIVATIVE_INPUTS[name]
        if inputs:
            real_setter(slave, list(inputs))(list(inputs.values()))
        get, derivatives, do_step = real_getter(slave, outputs), derivative_reader(slave, pairs), stepper(slave)
        t = 0.0
        for k in range(60):
            do_step(t, grid)
            t += grid
            if k % 12 != 11:
                continue
            y0 = dict(zip(outputs, get()))
            do_step(t, h)
            y1, d = dict(zip(outputs, get())), derivatives()
            do_step(t + h, h)
            y2 = dict(zip(outputs, get()))
            t += 2 * h
            found.append([(y2[n] - y0[n]) / (2 * h) if order == 1 else (y0[n] - 2 * y1[n] + y2[n]) / h ** 2
                          for n, order in pairs])
            reported.append(d)
    finally:
        slave.close()
    found, reported = np.array(found), np.array(reported)
    scale = np.max(np.abs(reported), axis=0)
    assert np.all(scale > 0), dict(zip(pairs, scale))  # every derivative live somewhere
    error = np.max(np.abs(found - reported), axis=0) / scale
    assert np.all(error <= 1e-4), dict(zip(pairs, error))


def step_with_rates(slave, do_step, set_inputs, t, h, values, rates):
    """One step from t over h with the inputs ``values`` and their first derivatives ``rates`` (None: held)."""
    set_inputs(values)
    if rates is not None:
        buffer = (ctypes.c_double * len(rates))(*rates)
        slave.prepared_derivatives("set", list(step_with_rates.names), [1] * len(rates), buffer)()
    do_step(t, h)


def test_an_input_derivative_makes_the_input_a_ramp_over_the_step(native_fmu_dir):
    """FMI 2.0 fmi2SetRealInputDerivatives: the plant's step of H with tau = c + r (t - t0) is the two steps of
    H/2 with that ramp's values at their starts (the same RK4 nodes: max_substep = H/2, so the same bits but for
    the nodes' times, within 1e-12), and its phi_dot exceeds the held input's by r H^2/2 (phi_ddot = ... + tau;
    the damping's share of the difference, kd2 |phi_dot| H, is below 1%).  The rate holds for one step only."""
    slave = FmuSlave(native_fmu_dir / "FlappingPlant.fmu", "plant")
    names = ["z", "w", "phi", "phi_dot"]
    step_with_rates.names = ["tau"]
    c, r, H, t = 300.0, 4e5, 2e-4, 0.02
    try:
        slave.instantiate({"max_substep": H / 2}, 0.0, 1.0)
        set_tau, get, do_step, save = real_setter(slave, ["tau"]), real_getter(slave, names), stepper(slave), \
            slave.prepared_save_state()
        real_setter(slave, ["tau_cos"])([29356.0])
        for k in range(100):
            do_step(k * 2e-4, 2e-4)
        save()
        step_with_rates(slave, do_step, set_tau, t, H, [c], [r])
        ramp = np.array(get())
        slave.restore_state()
        step_with_rates(slave, do_step, set_tau, t, H / 2, [c], [r])
        step_with_rates(slave, do_step, set_tau, t + H / 2, H / 2, [c + r * H / 2], [r])
        halves = np.array(get())
        slave.restore_state()
        step_with_rates(slave, do_step, set_tau, t, H, [c], None)
        held = np.array(get())
        do_step(t + H, H)  # no rate set: held, as a step after a fresh restore with the same input
        after = np.array(get())
        slave.restore_state()
        step_with_rates(slave, do_step, set_tau, t, H, [c], [r])
        do_step(t + H, H)
        after_ramp_then_held = np.array(get())
    finally:
        slave.close()
    assert np.allclose(ramp, halves, rtol=1e-12, atol=0), ramp - halves
    assert ramp[3] - held[3] == pytest.approx(r * H ** 2 / 2, rel=1e-2)
    assert not np.array_equal(after, after_ramp_then_held)  # the ramp's step changed the state ...
    # ... and the next step, with no rate set, held tau: its phi_dot gain is the held one's, not the ramp's
    gain_held = after[3] - held[3]
    gain_after_ramp = after_ramp_then_held[3] - ramp[3]
    assert gain_after_ramp == pytest.approx(gain_held, rel=1e-2)


def test_an_input_derivative_gives_the_pid_integral_of_the_ramp(native_fmu_dir):
    """PidController: e_integral grows over a step by h (z - z_desired) + r h^2 / 2 with z's derivative r set,
    the exact integral of the linear error (to rounding: 1e-12 of the increment)."""
    slave = FmuSlave(native_fmu_dir / "PidController.fmu", "controller")
    step_with_rates.names = ["z"]
    z, r, h = 0.13, 2.5, 1e-3
    try:
        slave.instantiate({}, 0.0, 1.0)
        set_z, get, do_step = real_setter(slave, ["z"]), real_getter(slave, ["e_integral", "z_desired"]), \
            stepper(slave)
        for k in range(5):
            set_z([z])
            do_step(k * h, h)
        before, z_desired = get()
        step_with_rates(slave, do_step, set_z, 5 * h, h, [z], [r])
        after, _ = get()
    finally:
        slave.close()
    expected = h * (z - z_desired) + r * h * h / 2
    assert after - before == pytest.approx(expected, rel=1e-12)
    assert r * h * h / 2 > 1e-6 * expected  # the rate's share is far above the rounding


@pytest.mark.parametrize("fmi, model, direction, variable, order, message", [
    (2, "FlappingPlant", "set", "tau", 2, "order 2 for tau: only its first derivative is used"),
    (2, "FlappingPlant", "set", "tau_cos", 1, "tau_cos is held over a step: its derivative cannot be used"),
    (2, "FlappingPlant", "get", "z", 3, "order 3 for z is not one of 1 to 2"),
    (2, "FlappingPlant", "get", "w", 2, "order 2 for w: only its first derivative is known"),
    (2, "LightSensor", "get", "intensity", 1, "not provided (maxOutputDerivativeOrder is 0)"),
    (3, "FlappingPlant", "get", "z", 3, "order 3 for z is not one of 1 to 2"),
    (3, "EsController", "get", "tau", 2, "order 2 for tau: only its first derivative is known"),
], ids=lambda v: str(v))
def test_a_derivative_beyond_the_declared_order_is_an_error_with_a_message(native_fmu_dir, native3_fmu_dir, fmi,
                                                                          model, direction, variable, order,
                                                                          message):
    """fmi2Error / fmi3Error and the reason logged, never a crash: the instance still frees cleanly."""
    from hoverfmu.cosim.master.slave import FmuCallError

    folder = native_fmu_dir if fmi == 2 else native3_fmu_dir
    slave = FmuSlave(folder / f"{model}.fmu", "instance")
    try:
        slave.instantiate({}, 0.0, 1.0)
        call = slave.prepared_derivatives(direction, [variable], [order], (ctypes.c_double * 1)(1.0))
        with pytest.raises(FmuCallError) as raised:
            call()
        assert raised.value.status == 3 and message in raised.value.reason, str(raised.value)
    finally:
        slave.close()


# --- 2. Model Exchange ---------------------------------------------------------------------

def test_fmpy_cvode_on_the_me_plant_matches_the_open_loop_trace(native_fmu_dir):
    name = "hawkmoth_open_loop_trim"
    trace, files = StoredTrace(name), paths(name)
    options = dict(line.split(",") for line in files["opt"].read_text().splitlines())
    result = simulate_fmu(str(native_fmu_dir / "FlappingPlant.fmu"), fmi_type="ModelExchange", solver="CVode",
                          relative_tolerance=float(options["RelTol"]), start_time=float(options["StartTime"]),
                          stop_time=float(options["StopTime"]), output_interval=float(options["StepSize"]),
                          input=np.genfromtxt(files["input"], delimiter=",", names=True), output=["z", "w"])
    checks = compare(trace, result["time"], result["z"], result["w"])
    assert all(c.passed for c in checks), checks
    # the same ODE at the trace's own RelTol: the trace is converged to ~3e-7 (traces.py), measured 3e-8 here
    z_scale = np.max(np.abs(trace.column("z")))
    assert checks[0].error <= 1e-6 * z_scale, checks[0]


def logging_callbacks(messages):
    """FMI callbacks whose logger keeps every message (the native front passes finished text)."""
    def log(_env, _instance, _status, _category, message):
        messages.append(message.decode("utf-8", "replace") if message else "")

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(log)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    return callbacks


class MeInstance:
    """One Model Exchange instance through fmpy's FMU2Model; :meth:`initialize` takes it to continuous time."""

    def __init__(self, path, name, folder):
        description = read_model_description(str(path))
        self.variables = {v.name: v for v in description.modelVariables}
        self.n = len(description.derivatives)
        self.messages = []
        self._callbacks = logging_callbacks(self.messages)  # kept alive as long as the instance
        self.fmu = FMU2Model(guid=description.guid, unzipDirectory=extract(str(path), unzipdir=str(folder)),
                             modelIdentifier=description.modelExchange.modelIdentifier, instanceName=name)
        self.fmu.instantiate(callbacks=self._callbacks, loggingOn=False)  # errors are logged all the same
        self.x, self.dx = (fmi2Real * self.n)(), (fmi2Real * self.n)()

    def initialize(self, parameters, t_end):
        self.fmu.setupExperiment(startTime=0.0, stopTime=t_end)
        self.fmu.enterInitializationMode()
        for variable, value in parameters.items():
            setter = {"Real": self.fmu.setReal, "Integer": self.fmu.setInteger, "Boolean": self.fmu.setBoolean,
                      "String": self.fmu.setString}[self.variables[variable].type]
            setter([self.variables[variable].valueReference], [value])
        self.fmu.exitInitializationMode()
        while self.fmu.newDiscreteStates()[0]:  # event mode until no new discrete states are needed
            pass
        self.fmu.enterContinuousTimeMode()
        return self

    def refs(self, names):
        return [self.variables[n].valueReference for n in names]

    def states(self):
        self.fmu.getContinuousStates(self.x, self.n)
        return list(self.x)

    def set_time_and_states(self, t, x):
        self.fmu.setTime(t)
        self.x[:] = x
        self.fmu.setContinuousStates(self.x, self.n)

    def derivatives(self):
        self.fmu.getDerivatives(self.dx, self.n)
        return list(self.dx)

    def free(self):
        self.fmu.freeInstance()


def me_closed_loop(setup, fmus, folder, rtol=1e-9):
    """The scenario's plant and controller as ME FMUs, one ODE for solve_ivp: (t, z, w) on the step grid.

    At each evaluation: time and states to both, the plant's outputs (which
    depend on no input) to the controller, the controller's actuation back to
    the plant, then both sets of derivatives.
    """
    scenario = setup.scenario
    plant = MeInstance(fmus["FlappingPlant"], "plant", folder / "plant")
    controller = MeInstance(fmus[setup.controller_model], "controller", folder / "controller")
    try:
        plant.initialize(dict(setup.plant), scenario.t_end)
        controller.initialize(dict(setup.controller), scenario.t_end)
        forward = [c for c in setup.system.connections if c.target.startswith("controller.")]
        back = [c for c in setup.system.connections if c.target.startswith("plant.")]
        assert all(not c.functions for c in setup.system.connections)  # no delay or noise blocks in ME
        plant_out, controller_in = (plant.refs([c.source.split(".")[1] for c in forward]),
                                    controller.refs([c.target.split(".")[1] for c in forward]))
        controller_out, plant_in = (controller.refs([c.source.split(".")[1] for c in back]),
                                    plant.refs([c.target.split(".")[1] for c in back]))

        def rhs(t, y):
            plant.set_time_and_states(t, y[:plant.n])
            controller.set_time_and_states(t, y[plant.n:])
            controller.fmu.setReal(controller_in, plant.fmu.getReal(plant_out))
            plant.fmu.setReal(plant_in, controller.fmu.getReal(controller_out))
            return plant.derivatives() + controller.derivatives()

        grid = np.arange(round(scenario.t_end / scenario.step) + 1) * scenario.step
        solution = solve_ivp(rhs, (0.0, scenario.t_end), plant.states() + controller.states(), method="DOP853",
                             rtol=rtol, atol=rtol, max_step=default_max_step(setup.frequency), t_eval=grid)
        assert solution.success, solution.message
        return solution.t, solution.y[0], solution.y[2]  # plant states: z, phi, w, phi_dot
    finally:
        plant.free()
        controller.free()


ME_LOOPS = {
    "es": dict(),
    "es-washout-low-pass-phase": dict(params={"controller.omega_h": 20.0, "controller.omega_l": 50.0,
                                              "controller.phase": 0.3}),
    "pid-hand": dict(controller="pid", pid_gains="hand"),  # rate_input = true: de/dt = w, as the reference
}


@pytest.mark.parametrize("options", ME_LOOPS.values(), ids=ME_LOOPS.keys())
def test_me_controllers_closed_around_the_me_plant_match_the_reference(native_fmu_dir, tmp_path, options):
    scenario = Scenario(t_end=2.0, native=True, **options)
    fmus = {p.stem: p for p in native_fmu_dir.glob("*.fmu")}
    t, z, w = me_closed_loop(scenario.setup, fmus, tmp_path)
    solved, _ = reference(scenario)
    assert np.allclose(t, solved.column("time"), rtol=0, atol=1e-12)
    checks = compare_signals(t, z, w, solved.column("z"), solved.column("w"), scenario.setup.frequency)
    assert all(c.passed for c in checks), checks
    # the same ODE, DOP853 at rtol 1e-9 here and 1e-10 there: measured 2.5e-8 (PID) to 1.4e-6 (filters) of
    # max|z|, shrinking with rtol (3e-10 at 1e-11 against 1e-12); 1e-5 is still 100x inside verify's 1e-3,
    # so a term that differs from the reference's equations would show
    assert checks[0].error <= 1e-5 * np.max(np.abs(solved.column("z"))), checks[0]


def test_pid_in_model_exchange_with_its_start_values_takes_the_filtered_derivative(native_fmu_dir, tmp_path):
    """Without rate_input (its start value), ME has no samples to difference: de/dt is
    omega_d*(e - e_filtered) with e_filtered' = omega_d*(e - e_filtered), omega_d = 1e4 rad/s.

    Against the reference (de/dt = w exactly), measured over 2 s: 1.2e-4 of max|z| at 1e4 rad/s, 1.4e-3 at
    1e3 (verify fails it), 1.2e-5 at 1e5: the error of the filter's lag, 1/omega_d.  Here over 1 s: within
    verify's tolerances and within 3e-4 of max|z|, and not the exact derivative's 1e-5 (see above)."""
    scenario = Scenario(controller="pid", pid_gains="hand", t_end=1.0, native=True,
                        params={"controller.rate_input": False})
    fmus = {p.stem: p for p in native_fmu_dir.glob("*.fmu")}
    t, z, w = me_closed_loop(scenario.setup, fmus, tmp_path)
    solved, _ = reference(scenario)
    checks = compare_signals(t, z, w, solved.column("z"), solved.column("w"), scenario.setup.frequency)
    assert all(c.passed for c in checks), checks
    scale = np.max(np.abs(solved.column("z")))
    assert 1e-5 * scale < checks[0].error <= 3e-4 * scale, checks[0]


# --- the native host (tests/native_host/host.c), built here for other platforms and link options ----

def compile_host(compiler, target, libraries=(), source=HOST_SOURCE):
    result = subprocess.run([compiler, "-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror", f"-I{fmi_headers()}",
                             "-o", str(target), str(source), *libraries], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    return target


def run_host_binary(command, env):
    result = subprocess.run(command, env=env, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    return np.loadtxt(result.stdout.splitlines(), unpack=True)


# --- 3. sources: fmpy's CMake build of sources/ ------------------------------------------------

CMAKE_C99 = {"CMAKE_C_STANDARD:STRING": "99", "CMAKE_C_EXTENSIONS:BOOL": "OFF"}
"""ISO C99 without GNU extensions, the dialect our own build compiles (fmus/compiler.py)."""
PAIR = ("FlappingPlant", "EsController")


def rebuild_from_sources(fmu, folder, cmake_options):
    """A copy of ``fmu`` without its binaries, compiled again by fmpy.build (CMake, as `fmpy compile`)."""
    from fmpy.build import build_platform_binary
    from fmpy.util import create_zip_archive

    unzipped = folder / "unzipped"
    extract(str(fmu), unzipdir=str(unzipped))
    shutil.rmtree(unzipped / "binaries")
    (folder / "build").mkdir(parents=True)
    build_platform_binary(unzipped, build_dir=folder / "build", cmake_options=dict(cmake_options))
    target = folder / fmu.name
    create_zip_archive(str(target), str(unzipped))
    return target


@pytest.fixture(scope="module")
def rebuilt(native_fmu_dir, tmp_path_factory, cmake):
    """{model: .fmu} of the plant and the ES controller rebuilt from their sources in ISO C99."""
    folder = tmp_path_factory.mktemp("rebuilt")
    with ThreadPoolExecutor(2) as pool:  # two CMake builds, one per core
        built = pool.map(lambda name: rebuild_from_sources(native_fmu_dir / f"{name}.fmu", folder / name,
                                                           CMAKE_C99), PAIR)
        return dict(zip(PAIR, built))


def test_fmpy_compile_builds_the_sources_in_cmakes_default_dialect(native_fmu_dir, tmp_path, cmake):
    rebuild_from_sources(native_fmu_dir / "TransportDelay.fmu", tmp_path, {})  # what `fmpy compile` does


def test_binaries_compiled_from_the_sources_give_the_same_numbers(native_fmu_dir, rebuilt):
    for name, fmu in rebuilt.items():
        with zipfile.ZipFile(fmu) as archive:
            assert f"binaries/linux64/{name}.so" in archive.namelist()
    scenario = Scenario(t_end=1.0)
    ours = simulate(scenario.setup.system, {m: native_fmu_dir / f"{m}.fmu" for m in PAIR}, scenario.step, 1.0)
    theirs = simulate(scenario.setup.system, rebuilt, scenario.step, 1.0)
    # the same C in IEEE double, no contraction (x86-64 has no FMA without -march): the same bits at -O3 or -O2
    assert theirs.status == "ok" and np.array_equal(theirs.data, ours.data)


@pytest.fixture(scope="module")
def host_with_libm(tmp_path_factory):
    """The native host linked with libm: fmpy's CMake template links no libm into the FMU binaries it builds
    (they leave sin, cos, ... to the process), so a host without libm cannot load them at all."""
    if missing_reason("linux64") is not None:
        pytest.skip(f"{missing_reason('linux64')}: the native host cannot be built")
    return compile_host(find_compiler(), tmp_path_factory.mktemp("host_libm") / "host",
                        ["-ldl", "-Wl,--no-as-needed", "-lm"])


@pytest.mark.parametrize("binaries", [
    "ours",
    "rebuilt",
])
def test_two_native_fmus_opened_rtld_global_keep_their_own_symbols(native_fmu_dir, host_with_libm, tmp_path,
                                                                   request, binaries):
    if binaries == "rebuilt":
        fmus = request.getfixturevalue("rebuilt")
    else:
        fmus = {m: native_fmu_dir / f"{m}.fmu" for m in PAIR}
    folders = [tmp_path / name for name in PAIR]
    for name, folder in zip(PAIR, folders):
        extract(str(fmus[name]), unzipdir=str(folder))
    env = {"PATH": "/usr/bin:/bin", "LANG": "C.UTF-8"}
    local = run_host_binary([str(host_with_libm), *host_arguments(*folders, 2e-3, 500)], env)
    shared = run_host_binary([str(host_with_libm), *host_arguments(*folders, 2e-3, 500)],
                             {**env, "HOST_RTLD_GLOBAL": "1"})
    assert np.array_equal(shared, local)


# --- 4. win64: the native host cross-compiled, under wine --------------------------------------

WIN64_REL = 1e-12
"""Linux against win64 numbers, relative to max|signal|.  The win64 DLLs take sin, cos, exp and expm1 from
mingw-w64's libm, linked in statically, so under wine they compute what they compute on Windows (atan
excepted, from msvcrt.dll: used only with smooth_n > 0, not in this case).  That libm differs from
glibc's by 1 ulp on about 2.5 % of the sin and cos values at the flapping phases and on up to 17 % of
expm1 values (measured on 2e5 arguments); the loop damps such differences rather than growing them:
over the 10 s paper case they came to 9e-16 of max|z| and 1.8e-15 of max|w|.  1e-12 leaves three
orders of magnitude for other libm versions and is nine below verify's 1e-3: a wrong function, not
rounding, would exceed it."""


def test_win64_dlls_under_wine_give_the_linux64_numbers(native_fmu_dir, tmp_path, wine):
    loader, wine_env = wine
    plant, es = tmp_path / "plant", tmp_path / "es"
    for folder, name in ((plant, "FlappingPlant"), (es, "EsController")):
        with zipfile.ZipFile(native_fmu_dir / f"{name}.fmu") as archive:
            archive.extractall(folder)
        assert (folder / "binaries" / "win64" / f"{name}.dll").is_file()
    linux_host = compile_host(find_compiler("linux64"), tmp_path / "host", ["-ldl"])
    windows_host = compile_host(find_compiler("win64"), tmp_path / "host.exe")
    arguments = host_arguments(plant, es, 2e-3, 5000)  # the paper case, 10 s
    linux = run_host_binary([str(linux_host), *arguments], {"PATH": "/usr/bin:/bin", "LANG": "C.UTF-8"})
    # wine maps drive Z: to /: the Windows host gets Windows paths to the same extracted folders
    windows_arguments = [f"Z:{a}" if a in (str(plant), str(es)) else a for a in arguments]
    windows = run_host_binary([loader, str(windows_host), *windows_arguments], wine_env)
    assert windows.shape == linux.shape == (3, 5001)
    assert np.array_equal(windows[0], linux[0])  # the same times: strtod and printf agree exactly
    for row, name in ((1, "z"), (2, "w")):
        difference = np.max(np.abs(windows[row] - linux[row]))
        assert difference <= WIN64_REL * np.max(np.abs(linux[row])), (name, difference)


# --- 5. hoverfmu verify --all --native ----------------------------------------------------------

def test_verify_all_native_passes_every_stored_trace(native_fmu_dir, capsys):
    from hoverfmu.cosim.cli import main

    n = len(stored_names())
    assert n >= 18  # every catalogue trace, the diverging loop's included
    assert main(["verify", "--all", "--native", "--fmu-dir", str(native_fmu_dir)]) == 0
    out = capsys.readouterr().out
    assert "verify (native FMUs)" in out and f"{n} of {n} scenarios pass" in out, out
