"""Each FMU built, validated and stepped through fmpy; FMI errors for bad input."""

import subprocess
import sys
from math import cos, pi, sin

import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from cosim.slave import FmuCallError, FmuSlave
from fmus.build import MODELS, model_class
from fmus.shim import find_c_compiler

# With a C compiler the build links the status shim, and errors return fmi2Error (3);
# without it pythonfmu's binary answers fmi2OK/fmi2Discard and only the logged message tells.
ERROR_STATUSES = (3,) if find_c_compiler() else (0, 2)

PAPER_CASE = {"FlappingPlant": {"w0": 0.2, "kd1": 0.0353739, "f": 26.3},
              "EsController": {"a": 180.0, "K": 10000.0, "objective": "z2"},
              "PidController": {"kp": 3.66e-3, "ki": 2.936e-3, "kd": 2.0e-3}}


@pytest.mark.parametrize("name", MODELS)
def test_fmu_validates_and_documents_every_variable(fmu_dir, name):
    path = fmu_dir / f"{name}.fmu"
    assert validate_fmu(str(path)) == []
    description = read_model_description(str(path))
    declared = {v.name: v for v in model_class(name).VARIABLES}
    assert {v.name for v in description.modelVariables} == set(declared)
    for variable in description.modelVariables:
        assert variable.description, variable.name
        assert variable.unit == declared[variable.name].unit, variable.name
    assert {u.name for u in description.unitDefinitions} == {v.unit for v in declared.values() if v.unit}
    assert float(description.defaultExperiment.stepSize) == pytest.approx(2e-3)


@pytest.mark.parametrize("name", MODELS)
def test_start_values_are_the_paper_case(fmu_dir, name):
    starts = {v.name: v.start for v in read_model_description(str(fmu_dir / f"{name}.fmu")).modelVariables}
    for variable, value in PAPER_CASE[name].items():
        if isinstance(value, str):
            assert starts[variable] == value
        else:
            assert float(starts[variable]) == pytest.approx(value, rel=1e-15)


@pytest.fixture
def slave(fmu_dir):
    created = []

    def make(name, parameters=None):
        instance = FmuSlave(fmu_dir / f"{name}.fmu", name.lower())
        created.append(instance)
        instance.instantiate(parameters or {}, 0.0, 1.0)
        return instance
    yield make
    for instance in created:
        instance.close()


def test_plant_falls_freely_without_flapping(slave):
    plant = slave("FlappingPlant")
    step = plant.stepper()
    for k in range(100):
        step(k * 1e-3, 1e-3)
    z, w = plant.real_getter(["z", "w"])()
    assert z == pytest.approx(0.2 * 0.1 + 0.5 * 9.81 * 0.01, abs=1e-12)
    assert w == pytest.approx(0.2 + 0.981, abs=1e-12)


def test_plant_applies_the_harmonic_actuation(slave):
    # with kd2 = kd3 = 0 and w irrelevant, phi_dot' = tau_cos*cos(Omega t): phi_dot = tau_cos/Omega sin(Omega t)
    plant = slave("FlappingPlant", {"kd2": 0.0, "kd3": 0.0, "w0": 0.0})
    omega = 2 * pi * 26.3
    plant.real_setter(["tau_cos"])([180.0 * omega])
    step = plant.stepper()
    for k in range(50):
        step(k * 2e-3, 2e-3)
    (phi_dot,) = plant.real_getter(["phi_dot"])()
    assert phi_dot == pytest.approx(180.0 * sin(omega * 0.1), abs=1e-6)


def test_es_controller_integrates_the_demodulation_exactly(slave):
    es = slave("EsController", {"extrapolate": False})
    omega, h = 2 * pi * 26.3, 2e-3
    es.real_setter(["z"])([0.05])
    es.stepper()(0.0, h)
    tau_hat, tau = es.real_getter(["tau_hat", "tau"])()
    expected = 1e4 * 0.05**2 * 180.0 * sin(omega * h)
    assert tau_hat == pytest.approx(expected, rel=1e-12)
    assert tau == pytest.approx(expected + 180.0 * omega * cos(omega * h), rel=1e-12)


def test_pid_controller_output(slave):
    pid = slave("PidController", {"extrapolate": False})
    pid.real_setter(["z"])([0.3])
    U, tau_cos, e = pid.real_getter(["U", "tau_cos", "e"])()
    assert e == pytest.approx(0.2)
    assert U == pytest.approx(3.66e-3 * 0.2)  # no integral yet, no derivative from one sample
    assert tau_cos == pytest.approx(U / 1.37801e-7)


@pytest.mark.parametrize("name, parameters, message", [
    ("FlappingPlant", {"f": -1.0}, "f = -1.0 Hz must be > 0"),
    ("FlappingPlant", {"kd1": float("inf")}, "kd1 = inf is not finite"),
    ("EsController", {"objective": "z3"}, "objective = 'z3' must be one of"),
    ("PidController", {"I_F": 0.0}, "I_F = 0.0 kg.m2 must be > 0"),
])
def test_invalid_parameter_is_an_fmi_error_with_message(fmu_dir, name, parameters, message):
    instance = FmuSlave(fmu_dir / f"{name}.fmu", "bad")
    try:
        with pytest.raises(FmuCallError, match=message) as error:
            instance.instantiate(parameters, 0.0, 1.0)
        assert error.value.reason.startswith(f"{name} 'bad'")
        assert error.value.status in ERROR_STATUSES
    finally:
        instance.close()


def test_non_finite_input_is_rejected(slave):
    plant = slave("FlappingPlant")
    with pytest.raises(FmuCallError, match="tau_cos = nan is not finite") as error:
        plant.real_setter(["tau_cos"])([float("nan")])
    assert error.value.status in ERROR_STATUSES


def test_non_finite_state_fails_the_step_and_names_the_time(slave):
    plant = slave("FlappingPlant", {"kd1": 0.0, "kd2": 0.0})
    plant.real_setter(["tau"])([1e300])
    step = plant.stepper()
    with pytest.raises(FmuCallError, match=r"state became non-finite at t = 0\.00[0-9]+ s") as error:
        for k in range(100):
            step(k * 1e-3, 1e-3)
    assert error.value.status in ERROR_STATUSES


def test_process_exits_cleanly_after_fmi_errors(fmu_dir):
    script = f"""
from cosim.slave import FmuSlave, FmuCallError
for params in ({{"f": -1.0}}, {{"kd1": float("nan")}}, {{}}):
    s = FmuSlave(r"{fmu_dir / 'FlappingPlant.fmu'}", "p")
    try:
        s.instantiate(params, 0.0, 1.0)
        s.real_setter(["tau"])([1e300])
        for k in range(100):
            s.stepper()(k * 1e-3, 1e-3)
    except FmuCallError:
        pass
    finally:
        s.close()
print("ok")
"""
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "ok"
