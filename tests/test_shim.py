"""The status shim in front of pythonfmu's binary (fmus/shim).

The hoverfmu models never raise into pythonfmu: they log an fmi2Error
message and return normally.  With the shim such a call must return
fmi2Error, and the message must reach the importer even with loggingOn =
fmi2False.  The instances here use their own logger (not fmpy's
addLoggerProxy, which routes every instance to one global logger).

The error cases also run in a child process, whose exit code shows that
nothing is freed twice (pythonfmu releases its Python model on fmi2Fatal).
"""

import ctypes
import gc
import math
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

import fmpy
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, calloc, free)

from fmus.shim import REAL_SUFFIX, compile_shim, find_c_compiler, install_shim

TESTS = Path(__file__).resolve().parent
REPO = TESTS.parent
OK, ERROR, FATAL = 0, 3, 4

PERCENT_MODEL = '''
from pythonfmu import Fmi2Causality, Fmi2Slave, Real
from pythonfmu.enums import Fmi2Status


class Percent(Fmi2Slave):
    """Logs an error whose text contains printf conversions."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.x = 0.0
        self.register_variable(Real("x", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        self.log(MESSAGE, Fmi2Status.error)
        return True
'''
PERCENT_MESSAGE = "load 100% s%s%s%s%s%s%s%s%n done"


# --- an FMU instance with a private logger ---------------------------------------------

def logger_callbacks(messages):
    """FMI callbacks whose logger appends (status, text) to ``messages``."""

    def log(_env, _instance, status, _category, message):
        messages.append((status, (message or b"").decode("utf-8", "replace")))

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(log)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    return callbacks


class Slave:
    """An instance with loggingOn=False, left in initialization mode."""

    def __init__(self, fmu_path, work_dir):
        description = fmpy.read_model_description(str(fmu_path))
        self.vr = {v.name: v.valueReference for v in description.modelVariables}
        self.messages = []
        self.callbacks = logger_callbacks(self.messages)  # kept alive with the instance
        unzip = fmpy.extract(str(fmu_path), unzipdir=tempfile.mkdtemp(dir=work_dir))
        self.fmu = FMU2Slave(guid=description.guid, unzipDirectory=unzip,
                             modelIdentifier=description.coSimulation.modelIdentifier,
                             instanceName="plant")
        self.fmu.instantiate(callbacks=self.callbacks, loggingOn=False)
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()

    def set(self, **values):
        self.fmu.setReal([self.vr[name] for name in values], list(values.values()))

    def get(self, name):
        return self.fmu.getReal([self.vr[name]])[0]

    def errors(self):
        return [text for status, text in self.messages if status >= ERROR]


def status_of(call, *args, **kwargs):
    """The FMI status of an fmpy call (fmpy raises for Discard and worse)."""
    try:
        call(*args, **kwargs)
    except FMICallException as error:
        return error.status
    return OK


# --- scenarios (also run in a child process by error_cases) ----------------------------

def check_valid_run(fmu_path, work_dir):
    slave = Slave(fmu_path, work_dir)
    slave.fmu.exitInitializationMode()
    for i in range(100):
        slave.fmu.doStep(i * 1e-3, 1e-3)
    z = slave.get("z")
    assert math.isfinite(z) and z != 0.0, z
    assert slave.errors() == []
    assert status_of(slave.fmu.terminate) == OK
    slave.fmu.freeInstance()


def check_invalid_parameter(fmu_path, work_dir):
    slave = Slave(fmu_path, work_dir)
    slave.set(f=-1.0)
    assert status_of(slave.fmu.exitInitializationMode) == ERROR
    assert any("f = -1.0" in text for text in slave.errors()), slave.messages
    assert status_of(slave.fmu.doStep, 0.0, 1e-3) == ERROR  # the instance stays stopped
    slave.fmu.freeInstance()


def check_nan_input(fmu_path, work_dir):
    slave = Slave(fmu_path, work_dir)
    slave.fmu.exitInitializationMode()
    assert status_of(slave.set, tau=math.nan) == ERROR
    assert any("tau = nan" in text for text in slave.errors()), slave.messages
    assert slave.get("tau") == 0.0  # the rejected value was not taken
    slave.messages.clear()
    assert status_of(slave.fmu.doStep, 0.0, 1e-3) == OK  # a rejected input is not fatal
    assert status_of(slave.fmu.terminate) == OK
    slave.fmu.freeInstance()


def check_nonfinite_state(fmu_path, work_dir):
    slave = Slave(fmu_path, work_dir)
    slave.set(kd1=0.0, kd2=0.0)
    slave.fmu.exitInitializationMode()
    slave.set(tau=1e300)
    assert status_of(slave.fmu.doStep, 0.0, 1e-3) == ERROR
    assert any("non-finite at t = 0.001 s" in text for text in slave.errors()), slave.messages
    slave.fmu.freeInstance()


def check_fatal(fmu_path, work_dir):
    """A Python exception (unknown value reference) is fmi2Fatal; nothing is called after it."""
    slave = Slave(fmu_path, work_dir)
    slave.fmu.exitInitializationMode()
    unknown = max(slave.vr.values()) + 1000
    assert status_of(slave.fmu.getReal, [unknown]) == FATAL
    assert any(status == FATAL for status, _ in slave.messages), slave.messages
    assert status_of(slave.fmu.doStep, 0.0, 1e-3) == FATAL  # refused by the shim
    assert status_of(slave.fmu.terminate) == FATAL
    assert any("unusable after fmi2Fatal" in text for text in slave.errors())
    slave.fmu.freeInstance()  # frees only the shim's part: no double free


def check_percent_message(fmu_path, work_dir):
    """pythonfmu passes the message as the format string: '%' must not be formatted."""
    slave = Slave(fmu_path, work_dir)
    slave.fmu.exitInitializationMode()
    assert status_of(slave.fmu.doStep, 0.0, 1e-3) == ERROR
    # doubled for importers that format the message; a ctypes logger sees "%%"
    assert [text.replace("%%", "%") for text in slave.errors()] == [PERCENT_MESSAGE]
    slave.fmu.freeInstance()


def error_cases(fmu_path, work_dir):
    """Entry point of the child process: every error case, then a clean exit.

    The fatal case runs several times with garbage collections in between: a
    second release of pythonfmu's Python objects (its fmi2FreeInstance after
    fmi2Fatal) crashes only once the collector meets the freed objects; with
    the free let through, this segfaults by the third round.
    """
    for check in (check_invalid_parameter, check_nan_input, check_nonfinite_state):
        check(fmu_path, work_dir)
    for _ in range(5):
        check_fatal(fmu_path, work_dir)
        gc.collect()
    print("error cases passed")


def run_child(function, fmu_path, work_dir):
    """Run ``test_shim.<function>(fmu_path, work_dir)`` in a fresh interpreter."""
    code = ("import sys; sys.path.insert(0, sys.argv[1]); import test_shim; "
            f"test_shim.{function}(sys.argv[2], sys.argv[3]); print('child done')")
    result = subprocess.run([sys.executable, "-c", code, str(TESTS), str(fmu_path), str(work_dir)],
                            cwd=REPO, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, f"exit code {result.returncode}\n{result.stdout}\n{result.stderr}"
    assert "child done" in result.stdout
    return result


# --- fixtures ---------------------------------------------------------------------------

@pytest.fixture(scope="module")
def shim_so(tmp_path_factory):
    if find_c_compiler() is None:
        pytest.skip("no C compiler ($CC, cc, gcc or clang): the status shim cannot be built")
    shim = compile_shim(tmp_path_factory.mktemp("shim"))
    assert shim is not None, "a C compiler was found, but status_shim.c did not compile"
    return shim


def built_in_child(builder, script_or_name, out_dir):
    """Build an FMU in a child interpreter; return its path.

    ``builder`` is "build_fmu" (a hoverfmu model by name) or "build_FMU"
    (pythonfmu's builder on a script).  pythonfmu's builder leaves the model
    module in ``sys.modules`` under its bare name, where pythonfmu's runtime
    would reuse it once this process loads the FMU (see build_all_isolated in
    fmus/build.py); building elsewhere keeps the test process a plain importer.
    """
    code = {"build_fmu": "from fmus.build import build_fmu as build",
            "build_FMU": "from pythonfmu.builder import FmuBuilder; build = FmuBuilder.build_FMU"}[builder]
    code += "; import sys; print(build(sys.argv[1], sys.argv[2]))"
    result = subprocess.run([sys.executable, "-c", code, str(script_or_name), str(out_dir)],
                            cwd=REPO, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    return Path(result.stdout.strip().splitlines()[-1])


def shimmed(name, out_dir, shim):
    path = built_in_child("build_fmu", name, out_dir)
    install_shim(path, shim)
    return path


@pytest.fixture(scope="module")
def plant_fmu(tmp_path_factory, shim_so):
    return shimmed("FlappingPlant", tmp_path_factory.mktemp("plant"), shim_so)


# --- tests ------------------------------------------------------------------------------

def test_compile_shim_without_a_compiler_returns_none(tmp_path, monkeypatch):
    monkeypatch.delenv("CC", raising=False)
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))
    assert find_c_compiler() is None
    assert compile_shim(tmp_path) is None


def test_compile_shim_with_a_failing_compiler_returns_none(tmp_path, monkeypatch):
    monkeypatch.setenv("CC", sys.executable)  # runs, but is no compiler: exits non-zero
    assert find_c_compiler() == sys.executable
    assert compile_shim(tmp_path) is None


def test_shim_compiles_and_exports_the_fmi_functions(shim_so):
    library = ctypes.CDLL(str(shim_so))
    for name in ("fmi2Instantiate", "fmi2FreeInstance", "fmi2DoStep", "fmi2GetStringStatus",
                 "fmi2DeSerializeFMUstate", "fmi2SetRealInputDerivatives"):
        assert hasattr(library, name), name
    library.fmi2GetVersion.restype = ctypes.c_char_p
    library.fmi2GetTypesPlatform.restype = ctypes.c_char_p
    assert library.fmi2GetVersion() == b"2.0"
    assert library.fmi2GetTypesPlatform() == b"default"


def test_null_component_is_an_error_not_a_crash(shim_so):
    library = ctypes.CDLL(str(shim_so))
    library.fmi2FreeInstance.argtypes = [ctypes.c_void_p]
    library.fmi2FreeInstance(None)
    library.fmi2DoStep.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
    assert library.fmi2DoStep(None, 0.0, 1e-3, 1) == ERROR
    library.fmi2GetReal.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p]
    assert library.fmi2GetReal(None, None, 0, None) == ERROR
    library.fmi2Terminate.argtypes = [ctypes.c_void_p]
    assert library.fmi2Terminate(None) == ERROR


def test_install_renames_pythonfmus_binary_and_is_idempotent(tmp_path, shim_so):
    path = built_in_child("build_fmu", "FlappingPlant", tmp_path)
    with zipfile.ZipFile(path) as fmu:
        before = {name: fmu.read(name) for name in fmu.namelist()}
    install_shim(path, shim_so)
    install_shim(path, shim_so)  # a second run must not lose pythonfmu's binary
    with zipfile.ZipFile(path) as fmu:
        after = {name: fmu.read(name) for name in fmu.namelist()}
    binary = "binaries/linux64/FlappingPlant.so"
    assert after.pop("binaries/linux64/FlappingPlant" + REAL_SUFFIX) == before[binary]
    assert after.pop(binary) == shim_so.read_bytes()
    del before[binary]
    assert after == before  # win64, resources and modelDescription.xml unchanged


def test_valid_plant_steps_normally(plant_fmu, tmp_path):
    check_valid_run(plant_fmu, tmp_path)


@pytest.mark.parametrize("name", ["EsController", "PidController"])
def test_controllers_run_with_the_shim(name, tmp_path, shim_so):
    slave = Slave(shimmed(name, tmp_path, shim_so), tmp_path)
    slave.fmu.exitInitializationMode()
    for i in range(10):
        slave.fmu.doStep(i * 1e-3, 1e-3)
    assert slave.messages == []
    slave.fmu.terminate()
    slave.fmu.freeInstance()


def test_invalid_parameter_is_fmi2error_and_logged_with_logging_off(plant_fmu, tmp_path):
    check_invalid_parameter(plant_fmu, tmp_path)


def test_nan_input_is_fmi2error_and_logged(plant_fmu, tmp_path):
    check_nan_input(plant_fmu, tmp_path)


def test_nonfinite_state_is_fmi2error_naming_the_time(plant_fmu, tmp_path):
    check_nonfinite_state(plant_fmu, tmp_path)


def test_error_cases_leave_the_process_healthy(plant_fmu, tmp_path):
    """All error cases, including fmi2Fatal and the free after it, then exit code 0."""
    result = run_child("error_cases", plant_fmu, tmp_path)
    assert "error cases passed" in result.stdout


def test_percent_in_a_message_is_passed_on_as_text(tmp_path, shim_so):
    script = tmp_path / "Percent.py"
    script.write_text(PERCENT_MODEL.replace("MESSAGE", repr(PERCENT_MESSAGE)))
    path = built_in_child("build_FMU", script, tmp_path / "out")
    install_shim(path, shim_so)
    run_child("check_percent_message", path, tmp_path)


def test_missing_real_binary_fails_instantiate_with_a_message(plant_fmu, tmp_path):
    description = fmpy.read_model_description(str(plant_fmu))
    unzip = Path(fmpy.extract(str(plant_fmu), unzipdir=tmp_path / "fmu"))
    (unzip / "binaries" / "linux64" / ("FlappingPlant" + REAL_SUFFIX)).unlink()
    messages = []
    callbacks = logger_callbacks(messages)
    fmu = FMU2Slave(guid=description.guid, unzipDirectory=str(unzip),
                    modelIdentifier="FlappingPlant", instanceName="plant")
    with pytest.raises(Exception, match="Failed to instantiate"):
        fmu.instantiate(callbacks=callbacks, loggingOn=False)
    assert any(status == ERROR and REAL_SUFFIX in text for status, text in messages), messages
    fmu.freeLibrary()
