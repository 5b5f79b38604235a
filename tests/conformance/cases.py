"""The explicit cases: every misuse of the FMI API that once crashed, hung or misled an FMU, and what must stay right.

A case is a function of a ``Trial`` registered with ``@case``; it runs once
for each FMU it applies to in turn, all in one child (``scope="fmu"``, run as
``"each"``: a case costs one fork, not one per FMU; the child announces each
FMU's part, so that a crash still names it), once per kind (``"kind"``: all the
FMUs of that kind in one process), or once in all (``"run"``: both kinds
together).  ``fmi`` is the FMI version of the FMUs a case is
for.  Every FMI call states what it expects (``host.EXPECTATIONS``); checks of
values are recorded the same way.
"""

import ctypes
import math
import random
import re
import shutil
import threading

from fmpy.fmi2 import FMU2Slave

from hoverfmu.fmus.compiler import fmi_headers

from .host import (
    CS,
    DO_STEP_STATUS,
    LAST_SUCCESSFUL_TIME,
    ME,
    PENDING_STATUS,
    TERMINATED,
    Fmu,
    Host,
    address_of,
    byref,
    byte_buffer,
    c_bool,
    c_char_p,
    c_double,
    c_int,
    c_size_t,
    c_void_p,
    fmi2EventInfo,
    fmi3_instantiation_arguments,
    integer_buffer,
    integers,
    real_buffer,
    reals,
    serialized,
    string_buffer,
    strings,
    vrs,
)
from .oracle import NAMES
from .runner import Quiet

NULL = object()
"""Pass a NULL pointer where a helper would fill in a valid argument."""

CASES = []


BOTH = (2, 3)
"""``fmi`` of a case written with the Trial's calls only: it runs for the FMUs of both versions."""


def case(scope="fmu", when=None, timeout=10.0, fmi=2):
    """Register a case; ``when(fmu)`` limits it to the FMUs it applies to, of FMI version ``fmi`` (or each of
    BOTH; the scope "fmu" runs as "each"); ``timeout`` per FMU it runs for."""
    def register(function):
        for version in fmi if isinstance(fmi, tuple) else (fmi,):
            own = "each" if scope == "fmu" else scope  # one fork per case, not one per FMU
            CASES.append((function.__name__, function, own, when or (lambda fmu: True), timeout, version))
        return function
    return register


def pythonfmu_only(fmu):
    return fmu.kind == "pythonfmu"


def has_model_exchange(fmu):
    return fmu.model_exchange


def co_simulation_only(fmu):
    return not fmu.model_exchange


def is_plant(fmu):
    return fmu.name in ("FlappingPlant", "PitchingPlant")


_SETTERS = {"Real": ("fmi2SetReal", reals), "Integer": ("fmi2SetInteger", integers),
            "Boolean": ("fmi2SetBoolean", integers), "String": ("fmi2SetString", strings)}
_GETTERS = {"Real": ("fmi2GetReal", real_buffer), "Integer": ("fmi2GetInteger", integer_buffer),
            "Boolean": ("fmi2GetBoolean", integer_buffer), "String": ("fmi2GetString", string_buffer)}
CS_ONLY_FUNCTIONS = ("fmi2DoStep", "fmi2CancelStep", "fmi2GetStatus", "fmi2GetRealStatus", "fmi2GetIntegerStatus",
                     "fmi2GetBooleanStatus", "fmi2GetStringStatus")


def other_value(variable):
    """A valid value of ``variable`` that differs from its start value."""
    if variable.type == "Real":
        return variable.start * 2.0 if variable.start else 0.5
    if variable.type == "Integer":
        return variable.start % len(variable.check) + 1 if isinstance(variable.check, tuple) else variable.start + 1
    if variable.type == "Boolean":
        return not variable.start
    choices = variable.check if isinstance(variable.check, tuple) else ("other",)
    return next(c for c in choices if c != variable.start)


class Trial:
    """What a case works with: its FMU, the loaded FMUs of its FMI version (``every``: of both), a recording
    host, a work folder.  FMI 2.0's calls; cases3.Trial3 makes FMI 3.0's."""

    names, setters, getters = NAMES, _SETTERS, _GETTERS
    version = 2
    step_failure = "error"
    """What a step the model cannot complete answers (FMI 3.0: fmi3Discard, the step undone)."""
    read_when_instantiated = "refused"
    """A getter in the state instantiated (FMI 3.0 allows it: the start values)."""

    def __init__(self, fmu, fmus, host, work, every=None):
        self.fmu, self.fmus, self.host, self.work = fmu, fmus, host, work
        self.every = every or fmus
        self.kind = fmu.kind

    def others(self, kind=None):
        return [f for f in self.fmus if f is not self.fmu and (kind is None or f.kind == kind)]

    def call(self, function, *args, expect=None, mentions=None, fmu=None):
        return self.host.call(fmu or self.fmu, function, *args, expect=expect, mentions=mentions)

    def check(self, condition, what):
        named = what.startswith(("pythonfmu/", "native/"))  # cases over several FMUs name theirs
        return self.host.check(condition, what if named else f"{self.fmu.label}: {what}")

    def state(self, name):
        """The state as the messages name it (FMI 3.0 says 'Step Mode' for 'step complete')."""
        return name

    def type_text(self, type_name):
        """The type as the messages name it, with its article: 'an Integer'."""
        return f"{'an' if type_name == 'Integer' else 'a'} {type_name}"

    def resources_expect(self, pythonfmu_expect):
        """The native kind needs no resources and ignores the location; the pythonfmu kind needs it right."""
        return pythonfmu_expect if self.fmu.kind == "pythonfmu" else "instance"

    # ---- life cycle --------------------------------------------------------------------------
    def instantiate(self, name=b"conformance", fmu_type=CS, guid=None, resources=None, callbacks=None,
                    expect="instance", mentions=None, fmu=None, logging=0):
        fmu = fmu or self.fmu
        guid = fmu.guid.encode() if guid is None else None if guid is NULL else guid
        resources = fmu.resource_uri.encode() if resources is None else None if resources is NULL else resources
        callbacks = byref(self.host.callbacks) if callbacks is None else None if callbacks is NULL else callbacks
        name = None if name is NULL else name
        return self.call("fmi2Instantiate", name, fmu_type, guid, resources, callbacks, 0, logging,
                         expect=expect, mentions=mentions, fmu=fmu)

    def setup(self, c, start=0.0, stop=None, expect="ok", mentions=None, fmu=None):
        return self.call("fmi2SetupExperiment", c, 0, 0.0, start, stop is not None, stop or 0.0,
                         expect=expect, mentions=mentions, fmu=fmu)

    def enter(self, c, expect="ok", mentions=None, fmu=None):
        return self.call("fmi2EnterInitializationMode", c, expect=expect, mentions=mentions, fmu=fmu)

    def exit(self, c, expect="ok", mentions=None, fmu=None):
        return self.call(self.names["exit_initialization"], c, expect=expect, mentions=mentions, fmu=fmu)

    def initialized(self, fmu_type=CS, parameters=None, start=0.0, stop=None, fmu=None, name=b"conformance"):
        """A new instance after fmi2ExitInitializationMode (Co-Simulation: step mode; ME: event mode)."""
        c = self.instantiate(fmu_type=fmu_type, fmu=fmu, name=name)
        self.setup(c, start, stop, fmu=fmu)
        for variable, value in (parameters or {}).items():
            self.set(c, variable, value, fmu=fmu)
        self.enter(c, fmu=fmu)
        self.exit(c, fmu=fmu)
        return c

    def reinitialize(self, c, fmu=None):
        """fmi2Reset and the initialization again (after an error put the instance into the state 'error')."""
        self.reset(c, fmu=fmu)
        self.setup(c, fmu=fmu)
        self.enter(c, fmu=fmu)
        self.exit(c, fmu=fmu)

    def step(self, c, t, h, expect="ok", mentions=None, fmu=None):
        return self.call("fmi2DoStep", c, t, h, 1, expect=expect, mentions=mentions, fmu=fmu)

    def terminate(self, c, expect="ok", mentions=None, fmu=None):
        return self.call(self.names["terminate"], c, expect=expect, mentions=mentions, fmu=fmu)

    def free(self, c, fmu=None):
        self.call(self.names["free"], c, expect="void", fmu=fmu)

    def reset(self, c, fmu=None):
        return self.call(self.names["reset"], c, expect="ok", fmu=fmu)

    # ---- values ------------------------------------------------------------------------------
    def variable(self, name, fmu=None):
        return (fmu or self.fmu).variable(name) if isinstance(name, str) else name

    def values_call(self, function, c, references, n, values, expect="ok", mentions=None, fmu=None):
        """A getter or setter of n values (FMI 3.0 adds nValues)."""
        return self.call(function, c, references, n, values, expect=expect, mentions=mentions, fmu=fmu)

    def set(self, c, name, value, expect="ok", mentions=None, fmu=None):
        variable = self.variable(name, fmu)
        function, array = self.setters[variable.type]
        if variable.type == "String" and isinstance(value, str):
            value = value.encode()
        return self.values_call(function, c, vrs(variable.vr), 1, array(value), expect=expect, mentions=mentions,
                                fmu=fmu)

    def get(self, c, name, expect="ok", fmu=None):
        variable = self.variable(name, fmu)
        function, buffer = self.getters[variable.type]
        values = buffer(1)
        self.values_call(function, c, vrs(variable.vr), 1, values, expect=expect, fmu=fmu)
        value = values[0]
        if variable.type == "String":
            return value.decode() if value is not None else None
        return bool(value) if variable.type == "Boolean" else value

    def reals(self, c, names, fmu=None):
        """The Real values of ``names`` (bit-exact floats)."""
        fmu = fmu or self.fmu
        values = real_buffer(len(names))
        self.values_call(self.getters["Real"][0], c, vrs(*[fmu.vr(n) for n in names]), len(names), values, fmu=fmu)
        return list(values)[:len(names)]

    # ---- FMU states --------------------------------------------------------------------------
    def save(self, c, expect="ok", mentions=None, fmu=None, into=None):
        state = into if into is not None else c_void_p()
        self.call(self.names["save"], c, byref(state), expect=expect, mentions=mentions, fmu=fmu)
        return state

    def restore(self, c, state, expect="ok", mentions=None, fmu=None):
        value = state.value if isinstance(state, c_void_p) else state
        return self.call(self.names["restore"], c, value, expect=expect, mentions=mentions, fmu=fmu)

    def free_state(self, c, state, expect="ok", mentions=None, fmu=None):
        return self.call(self.names["free_state"], c, byref(state), expect=expect, mentions=mentions, fmu=fmu)

    def serialize(self, c, state, fmu=None):
        size = c_size_t()
        self.call(self.names["size"], c, state.value, byref(size), expect="ok", fmu=fmu)
        buffer = byte_buffer(size.value)
        self.call(self.names["serialize"], c, state.value, serialized(fmu or self.fmu, buffer), size.value,
                  expect="ok", fmu=fmu)
        return buffer.raw[:size.value]

    def deserialize(self, c, data, expect="ok", mentions=None, fmu=None):
        state = c_void_p()
        buffer = serialized(fmu or self.fmu, byte_buffer(data) if data is not None else None)
        self.call(self.names["deserialize"], c, buffer, len(data or b""), byref(state), expect=expect,
                  mentions=mentions, fmu=fmu)
        return state

    def last_time(self, c, fmu=None):
        value = c_double()
        self.call("fmi2GetRealStatus", c, LAST_SUCCESSFUL_TIME, byref(value), expect="ok", fmu=fmu)
        return value.value

    # ---- Model Exchange ----------------------------------------------------------------------
    def update_discrete_states(self, c):
        """fmi2NewDiscreteStates; whether it reports nothing to iterate."""
        info = fmi2EventInfo()
        self.call("fmi2NewDiscreteStates", c, byref(info), expect="ok")
        return not info.newDiscreteStatesNeeded and not info.terminateSimulation

    def completed_integrator_step(self, c):
        """fmi2CompletedIntegratorStep; whether it asks for neither an event nor termination."""
        enter_event, terminate = c_int(7), c_int(7)
        self.call("fmi2CompletedIntegratorStep", c, 1, byref(enter_event), byref(terminate), expect="ok")
        return not enter_event.value and not terminate.value

    # ---- a run with inputs -------------------------------------------------------------------
    def drive(self, c, n, h=2e-3, t0=0.0, offset=0.0, fmu=None):
        """n steps with inputs that vary with the step; the Real outputs after each (bit-exact)."""
        fmu = fmu or self.fmu
        inputs = fmu.of("input", "Real")
        outputs = [v.name for v in fmu.of("output", "Real")]
        rows = []
        for k in range(n):
            if inputs:
                values = [0.01 * math.sin(0.3 * k + i) + offset for i in range(len(inputs))]
                self.values_call(self.setters["Real"][0], c, vrs(*[v.vr for v in inputs]), len(inputs),
                                 reals(*values), fmu=fmu)
            self.step(c, t0 + k * h, h, fmu=fmu)
            rows.append(self.reals(c, outputs, fmu=fmu))
        return rows


# ==== 1. fmi2Instantiate: resource locations, names, GUID, fmuType ===========================


@case()
def resources_that_are_no_folder_of_this_fmu(t):
    """Missing folder, other schemes and hosts, relative and plain paths, NULL, empty, bad percent-encoding,
    a file: the pythonfmu kind refuses each with a message; the native kind needs no resources and ignores it."""
    uri, path = t.fmu.resource_uri.encode(), str(t.fmu.resources).encode()
    locations = [(t.work / "no-such-folder").as_uri().encode(), b"http://example.com/fmu/resources",
                 b"file://server" + path, b"file:resources", path, b"resources", NULL, b"", b"file:", b"file://",
                 b"file:///", uri + b"%zz", uri + b"%4", uri + b"%00x", uri + b"%ff%fe",
                 (t.fmu.folder / "modelDescription.xml").as_uri().encode()]
    for location in locations:
        t.free(t.instantiate(resources=location, expect=t.resources_expect("null")))


@case(when=pythonfmu_only)
def resources_of_another_fmu(t):
    other = next(f for f in t.others("pythonfmu"))
    t.free(t.instantiate(resources=other.resource_uri.encode(), expect="null"))


@case(when=pythonfmu_only)
def resources_copied_away_from_their_model_description(t):
    """Without a modelDescription.xml beside the folder, its slavemodule.txt must name a module of this model."""
    own, foreign = t.work / "own" / "resources", t.work / "foreign" / "resources"
    shutil.copytree(t.fmu.resources, own)
    shutil.copytree(next(f for f in t.others("pythonfmu")).resources, foreign)
    c = t.instantiate(resources=own.as_uri().encode())
    t.setup(c)
    t.enter(c)
    t.exit(c)
    t.step(c, 0.0, 2e-3)
    t.free(c)
    t.free(t.instantiate(resources=foreign.as_uri().encode(), expect="null", mentions="slavemodule.txt"))


@case()
def resources_every_valid_uri_form(t):
    """file:///p, file://localhost/p, file:/p, a trailing slash, FILE:, percent-encoded letters, a fragment."""
    path = str(t.fmu.resources).encode()
    encoded = path.replace(b"resources", b"%72esources")
    for location in (b"file://" + path, b"file://localhost" + path, b"file:" + path, b"file://" + path + b"/",
                     b"FILE://" + path, b"file://" + encoded, b"file://" + path + b"#fragment"):
        c = t.instantiate(resources=location)
        t.setup(c)
        t.enter(c)
        t.exit(c)
        t.step(c, 0.0, 2e-3)
        t.free(c)


def _special_folder(t, folder_name):
    """Unzip the FMU under a folder named ``folder_name`` and load its binary from there."""
    return Fmu(t.fmu.kind, t.fmu.name, t.fmu.archive, t.work / folder_name / "unzipped")


def _fmpy_instantiate(t, fmu):
    """fmpy's plain instantiate(): the resource URI is the one fmpy builds (pathlib's as_uri)."""
    slave = next(f for f in fmu.loaded if isinstance(f, FMU2Slave))
    slave.instanceName = "special"
    before = len(t.host.messages)
    try:
        slave.instantiate(callbacks=t.host.callbacks)
    except Exception:
        return None, t.host.messages[before:]
    return slave.component, t.host.messages[before:]


@case()
def resources_in_folders_with_special_names(t):
    """Non-ASCII, '#' and '%' (fmpy's URI percent-encodes them: decoded in full), and a literal '%20'."""
    fmu = _special_folder(t, "Flügel #1 100% ö")
    c, messages = _fmpy_instantiate(t, fmu)
    if not t.check(c is not None, f"fmpy's instantiate() under {fmu.folder} works ({messages[:1]})"):
        return
    t.setup(c, fmu=fmu)
    t.enter(c, fmu=fmu)
    t.exit(c, fmu=fmu)
    t.drive(c, 5, fmu=fmu)
    t.terminate(c, fmu=fmu)
    t.free(c, fmu=fmu)
    # a literal '%20' in the folder name: pythonfmu 0.7 would read a space; the front says so and refuses
    fmu = _special_folder(t, "a%20b")
    c, messages = _fmpy_instantiate(t, fmu)
    if t.kind == "native":
        t.check(c is not None, "the native kind needs no resources: it instantiates")
    else:
        t.check(c is None and any("%20" in text for _, _, text in messages),
                f"refused with a message that names '%20': {messages[:1]}")
    if c is not None:
        t.free(c, fmu=fmu)


BLANK_NAMES = (b" ", b"\t\n\r\v\f", " \u00a0\u2003\u3000\u2028".encode())
"""instanceNames of white space only, ASCII and Unicode's: FMI 2.0 section 2.1.5, the name "must be non-empty (in
other words, must have at least one character that is no white space)"; FMI 3.0 section 2.3.1 alike."""
NAMES_WITH_A_CHARACTER = (b" x ", "\u3000\u00e9\t".encode(), b"\x1c")
"""Names with a character that is not white space around or instead of it (U+001C is not White_Space)."""


@case()
def instantiate_with_invalid_arguments(t):
    """instanceName NULL, empty, white space only or not UTF-8; GUID wrong, empty, NULL, the other kind's, almost this
    one; fmuType invalid, or Model Exchange on a Co-Simulation-only FMU; no callbacks or no logger: NULL, and why.
    Names with one character that is not white space are fine."""
    for name in (NULL, b"", b"\xff\xfe", b"\xc0\x80", b"\xed\xa0\x80", b"ok\xe2\x82") + BLANK_NAMES:
        t.free(t.instantiate(name=name, expect="null", mentions="instanceName"))
    for name in NAMES_WITH_A_CHARACTER:
        t.free(t.instantiate(name=name))
    other_kind = next(f for f in t.fmus if f.name == t.fmu.name and f.kind != t.fmu.kind)
    guid = t.fmu.guid.encode()
    for wrong in (b"{00000000-0000-0000-0000-000000000000}", b"", NULL, other_kind.guid.encode(), guid + b"x",
                  guid[:-1], b"\xff"):
        t.free(t.instantiate(guid=wrong, expect="null", mentions="fmuGUID"))
    for fmu_type in (2, -1, 1000):
        t.free(t.instantiate(fmu_type=fmu_type, expect="null", mentions="fmuType"))
    if not t.fmu.model_exchange:
        t.free(t.instantiate(fmu_type=ME, expect="null", mentions="Co-Simulation"))
    t.free(t.instantiate(callbacks=NULL, expect="silent-null"))
    t.free(t.instantiate(callbacks=byref(t.host.make_callbacks(logger=False)), expect="silent-null"))


@case(fmi=BOTH)
def instance_name_with_percent_signs_and_long(t):
    """The name reaches the importer's logger inside messages: printf directives in it must stay text, and
    '#' (FMI 3.0 doubles it: '#<value reference>#' names a variable) comes back as given."""
    for name in (b"%s%n%p%%", b"#0# ## %d#", "Flügel".encode(), b"x" * 5000):
        c = t.instantiate(name=name)
        t.step(c, 0.0, 1e-3, expect="refused", mentions=t.state("instantiated"))
        text = t.host.messages[-1][2]
        shown = name.decode()[:300]  # a long name is shortened to its first 300 characters and "..."
        t.check(f"'{shown}" in text and text.endswith(f"not allowed in state '{t.state('instantiated')}'"),
                f"the message names the instance as given: {text[:120]!r}")
        t.free(c)


@case()
def instantiate_visible_logging_and_same_name_twice(t):
    platform, version = t.fmu.functions["fmi2GetTypesPlatform"](), t.fmu.functions["fmi2GetVersion"]()
    t.check(platform == b"default", f"fmi2GetTypesPlatform() = {platform!r}")
    t.check(version == b"2.0", f"fmi2GetVersion() = {version!r}")
    a = t.call("fmi2Instantiate", b"twin", CS, t.fmu.guid.encode(), t.fmu.resource_uri.encode(),
               byref(t.host.callbacks), 1, 1, expect="instance")
    b = t.instantiate(name=b"twin")
    t.check(a != b, "two instances of one name are two instances")
    for c in (a, b):
        t.setup(c)
        t.enter(c)
        t.exit(c)
        t.step(c, 0.0, 2e-3)
        t.free(c)


# ==== 2. bounded work per call ================================================================


@case(fmi=BOTH)
def huge_steps_finish_at_once(t):
    """1e9 s and 1e300 s steps: the plant would need 1e13 RK4 substeps and refuses; the others just step,
    but a PID's outputs after a 1e300 s step overflow (its extrapolation has h^2): an error naming them
    (FMI 3.0: fmi3Discard, the step undone)."""
    for h in (1e9, 1e300):
        c = t.initialized()
        if is_plant(t.fmu):
            t.step(c, 0.0, h, expect=t.step_failure, mentions="substeps")
        elif t.fmu.name == "PidController" and h == 1e300:
            t.step(c, 0.0, h, expect=t.step_failure, mentions="is not finite at t = 1e+300 s")
        else:
            t.step(c, 0.0, h)
            t.step(c, h, 2e-3)
        t.free(c)


@case(when=is_plant, fmi=BOTH)
def max_substep_tiny_invalid_or_late(t):
    """Tiny but valid before initialization: the step is refused (bounded work); invalid: refused when set;
    after initialization: refused (a fixed parameter)."""
    for tiny in (1e-300, 2.2250738585072014e-308, 1e-12):
        c = t.initialized(parameters={"max_substep": tiny})
        t.step(c, 0.0, 2e-3, expect=t.step_failure, mentions="substeps")
        t.free(c)
    c = t.instantiate()  # subnormal: below the declared min, the smallest normal double
    t.set(c, "max_substep", 5e-324, expect="refused", mentions="smallest normal double")
    t.free(c)
    c = t.initialized()
    t.set(c, "max_substep", 1e-12, expect="refused", mentions="max_substep")
    t.check(t.get(c, "max_substep") == 1e-4, "max_substep keeps its value")
    t.free(c)
    c = t.instantiate()
    for value in (0.0, -1e-4, math.nan, math.inf, -math.inf):
        t.set(c, "max_substep", value, expect="refused", mentions="max_substep")
        t.check(t.get(c, "max_substep") == 1e-4, f"max_substep = {value} refused, 1e-4 kept")
        t.reset(c)
    t.free(c)


# ==== 3. FMU states: freeing, foreign pointers ================================================


@case(fmi=BOTH)
def free_fmu_state_twice(t):
    """Through the same variable (NULL after the first: a no-op), through a stale copy (refused); states still
    held are released with their instance."""
    c = t.initialized()
    state = t.save(c)
    copy = c_void_p(state.value)
    t.free_state(c, state)
    t.check(state.value is None, "fmi2FreeFMUstate sets *FMUstate = NULL")
    t.free_state(c, state)  # a no-op now
    t.drive(c, 5)
    t.free_state(c, copy, expect="refused", mentions="handed out")
    t.reinitialize(c)
    for k in range(3):
        t.save(c)
        t.step(c, k * 2e-3, 2e-3)
    t.free(c)  # with three live states


@case(fmi=BOTH)
def set_fmu_state_with_foreign_pointers(t):
    c, other = t.initialized(), t.initialized(name=b"other")
    garbage = byte_buffer(256)
    foreign = t.save(other)
    freed = t.save(c)
    freed_value = freed.value
    t.free_state(c, freed)
    for pointer in (address_of(garbage), 1, foreign.value, freed_value):
        t.restore(c, pointer, expect="refused", mentions="handed out")
    t.restore(c, None, expect="refused", mentions="NULL")
    t.call(t.names["save"], c, None, expect="refused", mentions="NULL")
    t.save(c, into=c_void_p(address_of(garbage)), expect="refused", mentions="handed out")
    t.call(t.names["free_state"], c, None, expect="refused", mentions="NULL")
    t.free_state(c, c_void_p(address_of(garbage)), expect="refused", mentions="handed out")
    t.free_state(c, c_void_p(foreign.value), expect="refused", mentions="handed out")
    state = t.save(other)
    t.free(other)  # the states of a freed instance are no one's
    t.restore(c, state, expect="refused", mentions="handed out")
    t.free(c)


@case(fmi=BOTH)
def get_fmu_state_into_a_handed_out_state_updates_it(t):
    c = t.initialized()
    t.drive(c, 3)
    state = t.save(c)
    t.drive(c, 2, t0=6e-3)
    t.save(c, into=state)
    after = t.drive(c, 4, t0=10e-3)
    t.restore(c, state)
    t.check(t.last_time(c) == 10e-3, "the state saved last (t = 0.01 s) is restored")
    t.check(t.drive(c, 4, t0=10e-3) == after, "the run from the restored state repeats exactly")
    t.free_state(c, state)
    t.free(c)


@case(fmi=BOTH)
def a_state_saved_before_initialization_restores_the_life_cycle_state(t):
    c = t.instantiate()
    state = t.save(c)
    t.setup(c)
    t.enter(c)
    t.exit(c)
    t.step(c, 0.0, 2e-3)
    t.restore(c, state)
    t.step(c, 0.0, 2e-3, expect="refused", mentions=t.state("instantiated"))
    t.restore(c, state)
    t.setup(c)
    t.enter(c)
    t.exit(c)
    t.step(c, 0.0, 2e-3)
    t.free_state(c, state)
    t.free(c)


# ==== 4. calls the standard does not allow ====================================================


@case(fmi=BOTH)
def set_parameters_after_initialization(t):
    c = t.initialized()
    for variable in t.fmu.of("parameter"):
        t.set(c, variable, other_value(variable), expect="refused", mentions=variable.name)
        t.check(t.get(c, variable) == variable.start, f"{variable.name} keeps its start value")
        t.reinitialize(c)
    for variable in t.fmu.of("parameter"):
        t.terminate(c)
        t.set(c, variable, other_value(variable), expect="refused", mentions=t.state("terminated"))
        t.reinitialize(c)
    t.free(c)


@case(fmi=BOTH)
def parameters_and_inputs_are_settable_before_initialization(t):
    c = t.instantiate()
    for variable in t.fmu.of("parameter") + t.fmu.of("input"):
        t.set(c, variable, other_value(variable))
    t.enter(c)
    for variable in t.fmu.of("parameter") + t.fmu.of("input"):
        t.set(c, variable, variable.start)
        t.check(t.get(c, variable) == variable.start, f"{variable.name} set in initialization mode")
    t.exit(c)
    for variable in t.fmu.of("input"):
        t.set(c, variable, other_value(variable))
        t.check(t.get(c, variable) == other_value(variable), f"input {variable.name} set in step mode")
    t.free(c)


@case(fmi=BOTH)
def set_outputs_and_locals_in_every_state(t):
    c = t.instantiate()
    targets = t.fmu.of("output") + t.fmu.of("local")
    for stage in ("instantiated", "initialization mode", "step complete"):
        if stage == "initialization mode":
            t.enter(c)
        elif stage == "step complete":
            t.exit(c)
            t.step(c, 0.0, 2e-3)
            before = t.reals(c, [v.name for v in targets])
        for variable in targets:
            t.set(c, variable, 0.123, expect="refused", mentions="cannot be set")
            if stage == "step complete":
                t.check(t.reals(c, [v.name for v in targets]) == before, f"{variable.name} is not overwritten")
            if stage == "instantiated":
                t.reset(c)
            elif stage == "initialization mode":
                t.reset(c)
                t.enter(c)
            else:
                t.reinitialize(c)
                t.step(c, 0.0, 2e-3)
    t.free(c)


@case(fmi=BOTH)
def do_step_with_invalid_arguments(t):
    """A start that is not the last end (back, ahead, NaN, inf, off by 1e-6 relative); a step 0, < 0, NaN, inf."""
    c = t.initialized()
    for start in (0.0, 0.5, -2e-3, math.nan, math.inf, 2e-3 * (1 + 1e-6)):
        t.step(c, 0.0, 2e-3)
        t.step(c, start, 2e-3, expect="refused", mentions="currentCommunicationPoint")
        t.check(t.last_time(c) == 2e-3, f"the refused step from {start} did not move the time")
        t.reinitialize(c)
    for h in (0.0, -2e-3, math.nan, math.inf, -math.inf):
        t.step(c, 0.0, h, expect="refused", mentions="communicationStepSize")
        t.reinitialize(c)
    t.free(c)


@case(fmi=BOTH)
def do_step_within_rounding_and_up_to_the_stop_time(t):
    """A master's k * h is not the FMU's running sum: within 1e-9 relative it is the same point; a step may end
    at stopTime (within rounding), not beyond."""
    c = t.initialized()
    t0 = 0.0
    for k in range(1, 51):  # the master's k * h, not the FMU's running sum
        t.step(c, t0, 0.1 * k - t0)
        t0 = 0.1 * k
    t.step(c, t0 * (1 + 5e-10), 0.1)  # within the relative 1e-9
    t.free(c)
    c = t.initialized(stop=0.01)
    for k in range(5):
        t.step(c, k * 2e-3, 2e-3)  # the last one ends at 0.01 within rounding
    t.step(c, 0.01, 2e-3, expect="refused", mentions="stopTime")
    t.free(c)


@case(fmi=BOTH)
def do_step_outside_step_mode(t):
    c = t.instantiate()
    t.step(c, 0.0, 2e-3, expect="refused", mentions=t.state("instantiated"))
    t.reset(c)
    t.enter(c)
    t.step(c, 0.0, 2e-3, expect="refused", mentions=t.state("initialization mode"))
    t.reset(c)
    t.setup(c)
    t.enter(c)
    t.exit(c)
    t.step(c, 0.0, 2e-3)
    t.terminate(c)
    t.step(c, 2e-3, 2e-3, expect="refused", mentions=t.state("terminated"))
    t.step(c, 4e-3, 2e-3, expect="refused", mentions="error")
    t.free(c)


@case()
def setup_experiment_with_invalid_times_or_late(t):
    """NaN/inf start, stop < start, NaN stop, tolerance <= 0 or NaN; then twice in instantiated (the last
    counts), and in initialization mode, step complete, terminated (refused)."""
    c = t.instantiate()
    invalid = [(0, 0.0, math.nan, 0, 0.0), (0, 0.0, math.inf, 0, 0.0), (0, 0.0, 1.0, 1, 0.5),
               (0, 0.0, 0.0, 1, math.nan), (0, 0.0, 0.0, 1, math.inf), (1, math.nan, 0.0, 0, 0.0),
               (1, 0.0, 0.0, 0, 0.0), (1, -1e-6, 0.0, 0, 0.0)]
    for arguments in invalid:
        t.call("fmi2SetupExperiment", c, *arguments, expect="refused", mentions="fmi2SetupExperiment")
        t.call("fmi2Reset", c, expect="ok")
    for arguments in [(0, math.nan, 0.0, 0, math.nan), (1, 1e-6, 0.5, 1, 0.5), (0, 0.0, -3.0, 0, 0.0)]:
        t.call("fmi2SetupExperiment", c, *arguments, expect="ok")  # undefined tolerance/stop are not read
    t.enter(c)
    t.exit(c)
    t.step(c, -3.0, 1.0)  # the last fmi2SetupExperiment's start
    t.call("fmi2Reset", c, expect="ok")
    t.setup(c)
    t.setup(c)  # twice in instantiated: the last one counts
    t.enter(c)
    t.setup(c, expect="refused", mentions="initialization mode")
    t.reinitialize(c)
    t.setup(c, expect="refused", mentions="step complete")
    t.reinitialize(c)
    t.terminate(c)
    t.setup(c, expect="refused", mentions="terminated")
    t.free(c)


@case(fmi=BOTH)
def life_cycle_out_of_order(t):
    c = t.instantiate()
    t.get(c, t.fmu.variables[0], expect=t.read_when_instantiated)
    t.reset(c)
    t.exit(c, expect="refused", mentions=t.state("instantiated"))        # exit without enter
    t.reset(c)
    t.terminate(c, expect="refused", mentions=t.state("instantiated"))   # terminate before initialization
    t.reset(c)
    t.enter(c)
    t.enter(c, expect="refused", mentions=t.state("initialization mode"))  # enter twice
    t.reset(c)
    t.enter(c)
    t.terminate(c, expect="refused", mentions=t.state("initialization mode"))
    t.reset(c)
    t.enter(c)
    t.exit(c)
    t.exit(c, expect="refused", mentions=t.state("step complete"))      # exit twice would re-initialise
    t.reset(c)
    t.enter(c)
    t.exit(c)
    t.terminate(c)
    t.terminate(c, expect="refused", mentions=t.state("terminated"))    # terminate twice
    t.free(c)


@case(fmi=BOTH)
def what_the_states_terminated_and_error_allow(t):
    c = t.initialized()
    t.drive(c, 3)
    t.terminate(c)
    outputs = [v.name for v in t.fmu.of("output", "Real")]
    t.reals(c, outputs)
    state = t.save(c)
    t.serialize(c, state)
    t.call(t.names["logging"], c, 1, 0, None, expect="ok")
    inputs = t.fmu.of("input")
    if inputs:
        t.set(c, inputs[0], other_value(inputs[0]), expect="refused", mentions=t.state("terminated"))
    t.restore(c, state)
    t.reset(c)
    t.setup(c)
    t.enter(c)
    t.exit(c)
    t.drive(c, 2)
    t.free(c)
    what_the_state_error_allows(t)


def what_the_state_error_allows(t):
    c = t.initialized()
    t.drive(c, 2)
    saved = t.save(c)
    t.step(c, 1.0, 2e-3, expect="refused")  # -> error
    outputs = [v.name for v in t.fmu.of("output", "Real")]
    t.reals(c, outputs)
    t.call(t.names["logging"], c, 1, 0, None, expect="ok")
    t.call(t.names["logging"], c, 0, 0, None, expect="ok")
    t.call(t.names["logging"], c, 1, 0, None, expect="ok")  # on again: FMI 3.0 must say why the next calls fail
    t.last_time(c)
    state = t.save(c)
    t.serialize(c, state)
    for refused in (lambda: t.step(c, 4e-3, 2e-3, expect="refused", mentions="error"),
                    lambda: t.terminate(c, expect="refused", mentions="error"),
                    lambda: t.enter(c, expect="refused", mentions="error"),
                    lambda: t.exit(c, expect="refused", mentions="error")):
        refused()
    if t.version == 2:  # FMI 3.0 has no fmi2SetupExperiment: fmi3EnterInitializationMode takes the experiment
        t.setup(c, expect="refused", mentions="error")
    inputs = t.fmu.of("input")
    if inputs:
        t.set(c, inputs[0], 0.0, expect="refused", mentions="error")
    t.restore(c, saved)  # back to step complete at t = 0.004
    t.step(c, 4e-3, 2e-3)
    t.free_state(c, state)
    t.free_state(c, saved)
    t.free(c)


@case(fmi=BOTH)
def reset_from_every_state(t):
    c = t.instantiate()
    t.reset(c)
    t.enter(c)
    t.reset(c)
    t.enter(c)
    t.exit(c)
    t.drive(c, 2)
    t.reset(c)
    t.enter(c)
    t.exit(c)
    t.terminate(c)
    t.reset(c)
    t.enter(c)
    t.exit(c)
    t.step(c, 7.0, 2e-3, expect="refused")
    t.reset(c)
    t.enter(c)
    t.exit(c)
    t.drive(c, 2)
    t.free(c)


@case(fmi=BOTH)
def set_fmu_state_of_another_model_or_kind(t):
    c = t.initialized()
    foreign = [f for f in t.fmus if f is not t.fmu and (f.kind == t.kind or f.name == t.fmu.name)]
    for other in foreign:
        o = t.initialized(fmu=other, name=b"other")
        t.drive(o, 3, fmu=other)
        data = t.serialize(o, t.save(o, fmu=other), fmu=other)
        t.free(o, fmu=other)
        t.deserialize(c, data, expect="refused", mentions="another FMU")
    t.free(c)


# ==== 5. errors that must not be fatal ========================================================


@case(fmi=BOTH)
def value_references_unknown_or_of_another_type(t):
    c = t.initialized()
    n = len(t.fmu.variables)
    for vr in (n, n + 1000, 0xFFFFFFFF):  # FMI 3.0: n - 1 is time, the last value reference
        for type_name, (function, buffer) in t.getters.items():
            t.values_call(function, c, vrs(vr), 1, buffer(1), expect="refused", mentions="unknown value reference")
        for type_name, (function, array) in t.setters.items():
            t.reinitialize(c)  # setters are not allowed in the state 'error' the getter left
            value = b"z2" if type_name == "String" else 0
            t.values_call(function, c, vrs(vr), 1, array(value), expect="refused",
                          mentions="unknown value reference")
        t.reinitialize(c)
    types = {v.type: v for v in reversed(t.fmu.variables)}  # one variable of each type the FMU has
    for type_name, variable in types.items():
        for other, (function, buffer) in t.getters.items():
            if other != type_name:
                t.values_call(function, c, vrs(variable.vr), 1, buffer(1), expect="refused",
                              mentions=f"not {t.type_text(other)}")
        for other, (function, array) in t.setters.items():
            if other != type_name:
                t.reinitialize(c)
                t.values_call(function, c, vrs(variable.vr), 1, array(b"z2" if other == "String" else 0),
                              expect="refused", mentions=f"not {t.type_text(other)}")
        t.reinitialize(c)
    t.free(c)


@case(fmi=BOTH)
def invalid_utf8_and_null_strings(t):
    c = t.instantiate()
    strings_ = t.fmu.of("parameter", "String")
    target = strings_[0] if strings_ else t.fmu.variables[0]
    mentions = "UTF-8" if strings_ else "not a String"
    set_string = t.setters["String"][0]
    for text in (b"\xff\xfe", b"z2\xc3", b"\xed\xa0\x80", None):
        t.values_call(set_string, c, vrs(target.vr), 1, strings(text), expect="refused",
                      mentions=mentions if text is not None else "NULL" if strings_ else mentions)
        if strings_:  # readable in the state 'error': the refused string was not taken
            t.check(t.get(c, target) == target.start, f"{target.name} keeps {target.start!r}")
        t.reset(c)
    if strings_:  # printf directives (and FMI 3.0's '#') in a refused value stay text in the message
        t.values_call(set_string, c, vrs(target.vr), 1, strings(b"%s%n%%#1#"), expect="refused",
                      mentions=f"{target.name} = '%s%n%%#1#' must be one of")
    t.free(c)


def _damaged(data, rng):
    flipped = bytearray(data)
    flipped[len(flipped) // 2] ^= 0x40
    wrong_length = bytearray(data)
    return {"random bytes": bytes(rng.randrange(256) for _ in range(200)), "truncated": data[:len(data) // 2],
            "one byte short": data[:-1], "one byte more": data + b"\0", "empty": b"", "not JSON": b"hello world",
            "JSON": b'{"time": 0.0, "initialized": true}', "a flipped bit": bytes(flipped),
            "the header only": bytes(wrong_length[:40])}


@case(fmi=BOTH)
def deserialize_damaged_random_empty_or_json_bytes(t):
    c = t.initialized()
    t.drive(c, 3)
    data = t.serialize(c, t.save(c))
    for what, bad in _damaged(data, random.Random(11)).items():
        t.deserialize(c, bad, expect="refused", mentions=t.names["deserialize"])
    t.deserialize(c, None, expect="refused", mentions="NULL")
    t.call(t.names["deserialize"], c, serialized(t.fmu, byte_buffer(data)), len(data), None, expect="refused",
           mentions="NULL")
    good = t.deserialize(c, data)  # allowed in the state 'error'; restoring it leaves that state
    t.restore(c, good)
    t.check(t.last_time(c) == 6e-3, "the deserialized state is at t = 0.006 s")
    t.drive(c, 2, t0=6e-3)
    t.free(c)


def serialize_with_null_or_short_arguments(t):
    c = t.initialized()
    state = t.save(c)
    size, size_of, serialize = c_size_t(), t.names["size"], t.names["serialize"]
    t.call(size_of, c, None, byref(size), expect="refused", mentions="handed out")
    t.call(size_of, c, state.value, None, expect="refused", mentions="size")
    t.call(size_of, c, state.value, byref(size), expect="ok")
    buffer = serialized(t.fmu, byte_buffer(size.value))
    t.call(serialize, c, None, buffer, size.value, expect="refused")
    t.call(serialize, c, state.value, None, size.value, expect="refused", mentions="NULL")
    t.call(serialize, c, state.value, buffer, size.value - 1, expect="refused", mentions="less than")
    t.call(serialize, c, address_of(byte_buffer(8)), buffer, size.value, expect="refused", mentions="handed out")
    t.free(c)


# ==== every function: NULL and foreign instances, pointers ==================================

NOT_ON_AN_INSTANCE = {"fmi2Instantiate", "fmi2GetVersion", "fmi2GetTypesPlatform", "fmi2FreeInstance",
                      "fmi3GetVersion", "fmi3InstantiateCoSimulation", "fmi3InstantiateModelExchange",
                      "fmi3InstantiateScheduledExecution", "fmi3FreeInstance"}


def _nothing(argtype):
    """A zero or NULL of a ctypes argument type."""
    if argtype in (c_void_p, c_char_p) or issubclass(argtype, ctypes._Pointer):
        return None
    return 0.0 if argtype in (c_double, ctypes.c_float) else 0


def declared_functions(version):
    """The functions the standard's header fmi{version}Functions.h declares (fmpy's copy)."""
    text = (fmi_headers() / f"fmi{version}Functions.h").read_text()
    return set(re.findall(rf"FMI{version}_Export\s+\w+\s+(fmi{version}\w+);", text))


def instance_calls(fmu):
    """Every function of the FMU that takes an instance, with zeros and NULLs as its other arguments
    (fmpy's argument types of the standard's functions)."""
    return {name: tuple(_nothing(argtype) for argtype in function.argtypes[1:])
            for name, function in sorted(fmu.functions.items()) if name not in NOT_ON_AN_INSTANCE}


@case(fmi=BOTH)
def every_function_with_a_null_foreign_or_freed_instance(t):
    garbage = byte_buffer(4096)
    freed = t.instantiate()
    t.free(freed)
    calls = instance_calls(t.fmu)
    declared = declared_functions(t.version) - NOT_ON_AN_INSTANCE
    t.check(set(calls) == declared and len(declared) > 30, f"every function of the standard's header that takes an "
                                                           f"instance is called: {sorted(set(calls) ^ declared)}")
    for instance in (None, address_of(garbage), freed):
        for function, arguments in calls.items():
            t.call(function, instance, *arguments, expect="silent-error")
        t.call(t.names["free"], instance, expect="void")
    t.check(garbage.raw == b"\0" * 4096, "the foreign memory was not written")


@case(fmi=BOTH)
def every_function_with_null_or_short_arguments(t):
    c = t.initialized()
    n = len(t.fmu.variables)
    calls = []
    for type_name in t.getters:
        for function, buffer in (t.getters[type_name], (t.setters[type_name][0], t.getters[type_name][1])):
            calls += [(function, (None, 1, buffer(1))), (function, (vrs(0), 1, None))]
    for function, arguments in calls:
        t.values_call(function, c, *arguments, expect="refused", mentions="NULL")
        t.reinitialize(c)
    for function in (t.getters["Real"][0], t.setters["Real"][0], t.getters["String"][0], t.setters["Boolean"][0]):
        t.values_call(function, c, None, 0, None, expect="ok")  # nothing to do: nvr = 0 reads no array
    t.call(t.names["logging"], c, 1, 2, None, expect="refused", mentions="categories")
    t.call(t.names["logging"], c, 1, 2, strings(b"logAll", None), expect="refused", mentions="categories")
    t.check(n > 0, "the FMU has variables")
    t.free(c)
    serialize_with_null_or_short_arguments(t)


@case()
def status_queries(t):
    c = t.instantiate()
    value = c_double()
    t.call("fmi2GetRealStatus", c, LAST_SUCCESSFUL_TIME, byref(value), expect="refused", mentions="instantiated")
    t.call("fmi2Reset", c, expect="ok")
    t.enter(c)
    t.exit(c)
    t.drive(c, 3)
    t.check(t.last_time(c) == 6e-3, "fmi2LastSuccessfulTime is where the last step ended")
    status, flag, text, number = c_int(), c_int(7), c_char_p(), c_int()
    t.call("fmi2GetBooleanStatus", c, TERMINATED, byref(flag), expect="ok")
    t.check(flag.value == 0, "fmi2Terminated is false")
    t.call("fmi2GetStatus", c, DO_STEP_STATUS, byref(status), expect="discard", mentions="fmi2DoStepStatus")
    t.call("fmi2GetStringStatus", c, PENDING_STATUS, byref(text), expect="discard", mentions="fmi2PendingStatus")
    t.call("fmi2GetIntegerStatus", c, DO_STEP_STATUS, byref(number), expect="discard")
    t.call("fmi2GetRealStatus", c, TERMINATED, byref(value), expect="discard")
    t.call("fmi2GetBooleanStatus", c, LAST_SUCCESSFUL_TIME, byref(flag), expect="discard")
    for kind in (4, -1, 99):
        t.call("fmi2GetStatus", c, kind, byref(status), expect="refused", mentions="fmi2StatusKind")
        t.call("fmi2GetRealStatus", c, kind, byref(value), expect="refused", mentions="fmi2StatusKind")
    t.check(t.last_time(c) == 6e-3, "fmi2GetRealStatus works in the state 'error' too")
    t.reinitialize(c)
    t.call("fmi2GetStatus", c, DO_STEP_STATUS, None, expect="refused", mentions="NULL")
    t.reinitialize(c)
    t.call("fmi2GetRealStatus", c, LAST_SUCCESSFUL_TIME, None, expect="refused", mentions="NULL")
    t.free(c)


@case()
def functions_the_fmu_does_not_provide(t):
    c = t.initialized()
    v = reals(1.0)
    t.call("fmi2GetDirectionalDerivative", c, vrs(0), 1, vrs(0), 1, v, real_buffer(1), expect="refused",
           mentions="providesDirectionalDerivative")
    t.call("fmi2Reset", c, expect="ok")
    # input and output derivatives where the model description declares none (where it does, tests/test_native.py
    # holds their values and refusals)
    if not t.fmu.can_interpolate_inputs:
        inputs = t.fmu.of("input", "Real") or t.fmu.of("parameter", "Real")
        t.call("fmi2SetRealInputDerivatives", c, vrs(inputs[0].vr), 1, integers(1), v, expect="refused",
               mentions="canInterpolateInputs")
        t.call("fmi2Reset", c, expect="ok")
    t.call("fmi2SetRealInputDerivatives", c, None, 0, None, None, expect="ok")
    t.setup(c)
    t.enter(c)
    t.exit(c)
    t.step(c, 0.0, 2e-3)
    if not t.fmu.max_output_derivative_order:
        outputs = t.fmu.of("output", "Real")
        t.call("fmi2GetRealOutputDerivatives", c, vrs(outputs[0].vr), 1, integers(1), real_buffer(1),
               expect="refused", mentions="maxOutputDerivativeOrder")
    t.call("fmi2CancelStep", c, expect="refused", mentions="fmi2CancelStep")
    t.free(c)


@case(fmi=BOTH)
def debug_logging_categories(t):
    """The five declared categories are fine.  One the model description does not declare: FMI 3.0 refuses it
    (section 2.3.1: "The importer must only use values specified in the modelDescription.xml via element
    <LogCategories> as elements of argument categories"; section 2.2.4: "When detecting illegal arguments ... the
    FMU must return fmi3Error"), as the Modelica Reference-FMUs do, and switches none of the others; FMI 2.0
    (section 2.1.5: "The allowed values of categories are defined in the modelDescription.xml file via element
    <LogCategories>") asks no fmi2Error for it, so there it stays a warning and the call goes on."""
    c = t.instantiate()
    known = strings(b"logStatusWarning", b"logStatusDiscard", b"logStatusError", b"logStatusFatal", b"logAll")
    logging = t.names["logging"]
    unknown = "refused" if t.version == 3 else "warning"
    t.call(logging, c, 1, 5, known, expect="ok")
    t.call(logging, c, 1, 2, strings(b"logAll", b"noSuchCategory"), expect=unknown, mentions="noSuchCategory")
    t.reset(c)
    t.call(logging, c, 1, 1, strings(b"\xff\xfe"), expect=unknown, mentions="not UTF-8")
    t.reset(c)
    t.call(logging, c, 0, 2, strings(b"logStatusError", b"noSuchCategory"), expect=unknown)
    t.reset(c)
    if t.version == 3:  # the refused call switched nothing off: errors are still heard
        t.step(c, 0.0, 1e-3, expect="refused", mentions=t.state("instantiated"))
        t.reset(c)
    t.call(logging, c, 0, 0, None, expect="ok")
    t.setup(c)
    t.enter(c)
    t.exit(c)
    t.drive(c, 2)
    t.free(c)


# ==== what is right and must stay right ========================================================


@case(fmi=BOTH)
def rejected_non_finite_values_keep_the_old_value(t):
    c = t.instantiate()
    reals_ = t.fmu.of("parameter", "Real") + t.fmu.of("input", "Real")
    for variable in reals_:
        for bad in (math.nan, math.inf, -math.inf):
            t.set(c, variable, bad, expect="refused", mentions=variable.name)
            t.reset(c)
    first, second = reals_[0], reals_[-1]
    t.values_call(t.setters["Real"][0], c, vrs(first.vr, second.vr), 2, reals(other_value(first), math.nan),
                  expect="refused")
    t.reset(c)
    t.enter(c)
    for variable in reals_:
        t.check(t.get(c, variable) == variable.start, f"{variable.name} still {variable.start!r}")
    t.exit(c)
    for variable in t.fmu.of("input", "Real"):
        t.set(c, variable, 0.25)
        t.set(c, variable, math.nan, expect="refused")
        t.check(t.get(c, variable) == 0.25, f"input {variable.name} keeps 0.25 after a refused NaN")
        t.reinitialize(c)
    t.free(c)


@case(fmi=BOTH)
def reset_reproduces_a_fresh_instance_bit_exactly(t):
    c = t.initialized()
    first = t.drive(c, 40)
    t.reset(c)
    t.setup(c)
    t.enter(c)
    t.exit(c)
    t.check(t.drive(c, 40) == first, "after fmi2Reset the run repeats bit-exactly")
    t.step(c, 0.0, 2e-3, expect="refused")  # into the state 'error', then reset from there
    t.reinitialize(c)
    t.check(t.drive(c, 40) == first, "after fmi2Reset from the state 'error' too")
    fresh = t.initialized(name=b"fresh")
    t.check(t.drive(fresh, 40) == first, "a fresh instance in the same process gives the same run")
    t.free(fresh)
    t.free(c)


@case(fmi=BOTH)
def restoring_a_state_repeats_the_run(t):
    c = t.initialized()
    t.drive(c, 10)
    state = t.save(c)
    data = t.serialize(c, state)
    after = t.drive(c, 20, t0=0.02)
    t.restore(c, state)
    t.check(t.drive(c, 20, t0=0.02) == after, "fmi2SetFMUstate repeats the run")
    fresh = t.instantiate(name=b"fresh")
    restored = t.deserialize(fresh, data)
    t.restore(fresh, restored)
    t.check(t.drive(fresh, 20, t0=0.02) == after, "a deserialized state repeats it in a fresh instance")
    t.free(fresh)
    t.free(c)


@case(fmi=BOTH)
def instantiate_again_after_every_instance_was_freed(t):
    """The pythonfmu kind finalizes pythonfmu's interpreter state with the last instance; a new one starts it."""
    for _ in range(3):
        c = t.initialized()
        t.drive(c, 3)
        t.free(c)


@case(fmi=BOTH)
def exit_with_live_instances_and_states(t):
    stepped = t.initialized(name=b"stepped")
    t.drive(stepped, 5)
    t.save(stepped)
    t.instantiate(name=b"instantiated")
    failed = t.initialized(name=b"failed")
    t.step(failed, 3.0, 2e-3, expect="refused")
    t.save(failed)
    terminated = t.initialized(name=b"terminated")
    t.terminate(terminated)
    # no fmi2FreeInstance: the process exits with four live instances and two live states


@case(scope="kind", timeout=30.0, fmi=BOTH)
def many_instances_of_every_fmu_in_one_process(t):
    """Eight instances of each FMU of the kind, stepped interleaved: each gives the run it gives alone."""
    alone = {}
    for fmu in t.fmus:
        c = t.initialized(fmu=fmu)
        alone[fmu.label] = [t.drive(c, 1, t0=k * 2e-3, offset=0.0, fmu=fmu)[0] for k in range(30)]
        t.free(c, fmu=fmu)
    instances = [(fmu, t.initialized(fmu=fmu, name=f"i{k}".encode())) for fmu in t.fmus for k in range(8)]
    runs = {id(c): [] for _, c in instances}
    for k in range(30):
        for fmu, c in instances:
            runs[id(c)].append(t.drive(c, 1, t0=k * 2e-3, fmu=fmu)[0])
    for fmu, c in instances:
        t.check(runs[id(c)] == alone[fmu.label], f"{fmu.label}: an instance among 40 runs as alone")
    for fmu, c in instances:
        t.free(c, fmu=fmu)


def raw_instantiation(fmu, host, name):
    """(the function, its arguments) of a Co-Simulation instantiation of either version."""
    if fmu.version == 2:
        return "fmi2Instantiate", (name, CS, fmu.guid.encode(), fmu.resource_uri.encode(), byref(host.callbacks), 0,
                                   0)
    return "fmi3InstantiateCoSimulation", fmi3_instantiation_arguments(fmu, host, "fmi3InstantiateCoSimulation",
                                                                       name, fmu.guid.encode())


def _raw_run(fmu, host, steps, name):
    """A run through the raw functions only (threads: no recording host); its statuses and outputs."""
    f, three = fmu.functions, fmu.version == 3
    n_values = (lambda n: (n,)) if three else (lambda n: ())  # FMI 3.0's getters and setters take nValues
    flags = [byref(c_bool()) for _ in range(3)] + [byref(c_double())]
    function, arguments = raw_instantiation(fmu, host, name)
    c = f[function](*arguments)
    if not c:
        return ["NULL"], []
    statuses = [f["fmi3EnterInitializationMode"](c, False, 0.0, 0.0, False, 0.0)] if three else \
        [f["fmi2SetupExperiment"](c, 0, 0.0, 0.0, 0, 0.0), f["fmi2EnterInitializationMode"](c)]
    statuses.append(f[f"fmi{fmu.version}ExitInitializationMode"](c))
    inputs = [v.vr for v in fmu.of("input", "Real")]
    outputs = [v.vr for v in fmu.of("output", "Real")]
    rows = []
    for k in range(steps):
        if inputs:
            values = [0.01 * math.sin(0.3 * k + i) for i in range(len(inputs))]
            statuses.append(f["fmi3SetFloat64" if three else "fmi2SetReal"](c, vrs(*inputs), len(inputs),
                                                                            reals(*values), *n_values(len(inputs))))
        statuses.append(f["fmi3DoStep"](c, k * 2e-3, 2e-3, True, *flags) if three else
                        f["fmi2DoStep"](c, k * 2e-3, 2e-3, 1))
        values = real_buffer(len(outputs))
        statuses.append(f["fmi3GetFloat64" if three else "fmi2GetReal"](c, vrs(*outputs), len(outputs), values,
                                                                        *n_values(len(outputs))))
        rows.append(list(values)[:len(outputs)])
    f[f"fmi{fmu.version}FreeInstance"](c)
    return statuses, rows


@case(scope="kind", timeout=30.0, fmi=BOTH)
def one_instance_per_thread(t):
    """Every FMU of the kind in its own thread, twice over, at once, the first instances of the process:
    each run as the sequential one after it."""
    hosts = [Host(Quiet(), t.version) for _ in range(2 * len(t.fmus))]
    jobs = [(fmu, hosts[2 * i + j]) for i, fmu in enumerate(t.fmus) for j in range(2)]
    results = [None] * len(jobs)

    def work(index, fmu, host):
        results[index] = _raw_run(fmu, host, 100, f"thread{index}".encode())

    threads = [threading.Thread(target=work, args=(i, fmu, host)) for i, (fmu, host) in enumerate(jobs)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(20.0)
    t.check(not any(thread.is_alive() for thread in threads), "every thread finished")
    # the threads ran first: their fmi2Instantiate calls were the process's first, at once
    expected = {fmu.label: _raw_run(fmu, host, 100, b"sequential") for fmu, host in jobs[::2]}
    for label, (statuses, _) in expected.items():
        t.check(all(s == 0 for s in statuses), f"{label}: every call of the sequential run returned fmi2OK")
    for (fmu, _), result in zip(jobs, results):
        statuses, rows = result or (["no result"], [])
        t.check(all(s == 0 for s in statuses), f"{fmu.label}: every call in the thread returned fmi2OK")
        t.check(rows == expected[fmu.label][1], f"{fmu.label}: the thread's run equals the sequential run")


@case(scope="kind", timeout=30.0, fmi=BOTH)
def instantiate_from_threads_that_hold_the_gil(t):
    """A binding that keeps the GIL during FMI calls (ctypes.PyDLL, cffi's default): threads instantiating at
    once must neither deadlock (the pythonfmu kind's instantiations take turns) nor fail."""
    created = []

    def work(fmu, k):
        platform = "linux64" if fmu.version == 2 else "x86_64-linux"
        library = ctypes.PyDLL(str(fmu.folder / "binaries" / platform / f"{fmu.name}.so"))
        function, arguments = raw_instantiation(fmu, t.host, f"gil{k}".encode())
        instantiate, free = getattr(library, function), getattr(library, t.names["free"])
        instantiate.restype, instantiate.argtypes = c_void_p, fmu.functions[function].argtypes
        free.restype, free.argtypes = None, [c_void_p]
        c = instantiate(*arguments)
        created.append((fmu.label, bool(c)))
        if c:
            free(c)

    threads = [threading.Thread(target=work, args=(fmu, k)) for fmu in t.fmus for k in range(3)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(20.0)
    t.check(not any(thread.is_alive() for thread in threads), "every thread finished")
    t.check(len(created) == len(threads) and all(ok for _, ok in created), f"every instance was created: {created}")


@case(scope="run", timeout=30.0)
def both_kinds_of_every_fmu_in_one_process(t):
    instances = [(fmu, t.initialized(fmu=fmu)) for fmu in t.fmus]
    for fmu, c in instances:
        t.drive(c, 10, fmu=fmu)
    native = {fmu.name: t.drive(c, 10, t0=0.02, fmu=fmu) for fmu, c in instances if fmu.kind == "native"}
    python = {fmu.name: t.drive(c, 10, t0=0.02, fmu=fmu) for fmu, c in instances if fmu.kind == "pythonfmu"}
    for name in native:
        t.check(native[name] == python[name], f"{name}: both kinds give bit-identical outputs in one process")
    for fmu, c in instances[::2]:
        t.free(c, fmu=fmu)  # the others stay live at exit


# ==== Model Exchange (the native FMUs with continuous states) ===================================


def _me_parameters(fmu):
    """Every FMU runs Model Exchange with its start values (PidController: the filtered derivative)."""
    return {}


def _me_arrays(t):
    n = len(t.fmu.states)
    return n, real_buffer(n)


@case(when=has_model_exchange, fmi=BOTH)
def model_exchange_life_cycle(t):
    """Explicit Euler through set time, set states and get derivatives, events, terminate."""
    names = t.names
    c = t.initialized(fmu_type=ME, parameters=_me_parameters(t.fmu))
    n, x = _me_arrays(t)
    dx, nominal = real_buffer(n), real_buffer(n)
    t.check(t.update_discrete_states(c), "no event iteration needed")
    t.call(names["continuous_mode"], c, expect="ok")
    t.call(names["get_states"], c, x, n, expect="ok")
    t.call(names["nominals"], c, nominal, n, expect="ok")
    t.check(list(nominal)[:n] == [1.0] * n, "nominals are 1")
    h = 1e-4
    inputs = t.fmu.of("input", "Real")
    for k in range(20):
        if inputs:
            t.set(c, inputs[0], 0.01 * k)
        t.call(names["derivatives"], c, dx, n, expect="ok")
        derivatives = t.reals(c, [t.fmu.variables[vr].name for vr in t.fmu.derivatives])
        t.check(derivatives == list(dx)[:n], f"{names['derivatives']} equals the getter's der(x)")
        t.check(all(math.isfinite(v) for v in derivatives), "finite derivatives")
        t.call(names["set_time"], c, (k + 1) * h, expect="ok")
        t.call(names["set_states"], c, reals(*[x[i] + h * dx[i] for i in range(n)]), n, expect="ok")
        t.call(names["get_states"], c, x, n, expect="ok")
        t.check(t.completed_integrator_step(c), "no event, no termination")
    t.call(names["indicators"], c, None, 0, expect="ok")
    t.call(names["event_mode"], c, expect="ok")
    t.update_discrete_states(c)
    t.call(names["continuous_mode"], c, expect="ok")
    t.call(names["event_mode"], c, expect="ok")
    t.terminate(c)
    t.call(names["derivatives"], c, dx, n, expect="ok")
    t.free(c)


@case(when=has_model_exchange, fmi=BOTH)
def set_time_does_not_go_back_over_an_event_or_a_completed_step(t):
    """Going back in time is allowed, but not before the start time, the last event or the completed integrator step
    before the last.  FMI 3.0 section 3.2.1, fmi3SetTime: "time must be larger or equal to: startTime, the time at
    the second last call to fmi3CompletedIntegratorStep, the time at the last call to fmi3EnterEventMode" (an
    illegal argument: fmi3Error, section 2.2.4); FMI 2.0 section 3.2.2: "it is not allowed to go back in time over
    the previous fmi2CompletedIntegratorStep or the previous fmi2EnterEventMode call".  Refused by as little as one
    ulp; an FMU state, restored or deserialized, brings back how far back time may go."""
    names = t.names
    below = lambda x: math.nextafter(x, -math.inf)  # noqa: E731
    c = t.instantiate(fmu_type=ME)

    def ready():
        t.reset(c)
        t.setup(c, start=0.5)
        t.enter(c)
        t.exit(c)
        t.call(names["continuous_mode"], c, expect="ok")

    def set_time(time, expect="ok", before=None):
        t.call(names["set_time"], c, time, expect=expect, mentions=f"goes back before {before} s" if before else None)

    ready()
    set_time(below(0.5), "refused", "0.5")
    ready()
    for time in (0.5, 0.75, 0.6):  # back before any completed step: down to the start time
        set_time(time)
    t.completed_integrator_step(c)
    set_time(1.0)
    t.completed_integrator_step(c)  # the one at 0.6 is now the second last
    set_time(0.6)
    set_time(below(0.6), "refused", "0.6")
    ready()
    set_time(2.0)
    t.call(names["event_mode"], c, expect="ok")
    t.call(names["continuous_mode"], c, expect="ok")
    set_time(2.0)
    set_time(below(2.0), "refused", "2")
    ready()
    for time in (1.0, 2.0):
        set_time(time)
        t.completed_integrator_step(c)
    state = t.save(c)
    data = t.serialize(c, state)
    set_time(3.0)
    t.call(names["event_mode"], c, expect="ok")
    t.call(names["continuous_mode"], c, expect="ok")
    t.restore(c, state)
    set_time(1.0)
    for restored in (state, t.deserialize(c, data)):
        set_time(3.0)
        t.call(names["event_mode"], c, expect="ok")
        t.restore(c, restored)
        set_time(1.0)
    set_time(below(1.0), "refused", "1")
    t.free(c)


@case(when=has_model_exchange, fmi=BOTH)
def continuous_states_set_with_the_real_setter_take_effect(t):
    """Model Exchange's continuous states may be set with fmi2SetReal / fmi3SetFloat64 in Continuous-Time Mode:
    FMI 3.0.2 section 3.2.1, "Only for variables with causality = input and variability = continuous, and
    continuous-time states" (3.0.2 settled the contradiction with its table's "Set continuous-time states:
    fmi3SetFloat64, fmi3SetContinuousStates" in favour of allowing it); FMI 2.0.1 section 3.2.3, fmi2SetReal's
    condition 5, "and for a continuous-time state variable".  In Event Mode FMI 3.0.2 allows it too (section 2.3.5,
    "continuous-time states with reinit = false"), FMI 2.0 does not (condition 4: inputs and tunable parameters);
    before the initialization's end neither (the states are calculated).  A state so set takes effect: the states
    and derivatives read next are those of a twin given the same vector by fmi*SetContinuousStates."""
    names, n = t.names, len(t.fmu.states)
    state_names = [t.fmu.variables[vr].name for vr in t.fmu.states]
    parameters = {"omega_h": 20.0, "omega_l": 50.0} if t.fmu.name == "EsController" else {}  # der(eta), der(xi)
    setter = t.setters["Real"][0]
    c, twin = t.instantiate(fmu_type=ME), t.instantiate(fmu_type=ME, name=b"twin")

    def vector(function, instance):
        values = real_buffer(n)
        t.call(names[function], instance, values, n, expect="ok")
        return list(values)[:n]

    def set_states(instance, values, expect="ok", mentions=None):
        t.values_call(setter, instance, vrs(*t.fmu.states), n, reals(*values), expect=expect, mentions=mentions)

    for mode in ("instantiated", "initialization mode"):
        if mode == "initialization mode":
            t.enter(c)
        set_states(c, [0.0] * n, "refused", f"{state_names[0]} is a continuous state and cannot be set")
        t.reset(c)
    for instance in (c, twin):
        for name, value in parameters.items():
            t.set(instance, name, value)
        t.enter(instance)
        t.exit(instance)
    if t.version == 3:
        set_states(c, [0.125] * n)
        t.check(vector("get_states", c) == [0.125] * n, "states set in Event Mode")
    else:
        set_states(c, [0.125] * n, "refused", t.state("event mode"))
        t.reset(c)
        for name, value in parameters.items():
            t.set(c, name, value)
        t.enter(c)
        t.exit(c)
    for instance in (c, twin):
        t.call(names["continuous_mode"], instance, expect="ok")
        t.call(names["set_time"], instance, 0.01, expect="ok")
    before = vector("derivatives", c)
    new = [x + 0.25 * (k + 1) for k, x in enumerate(vector("get_states", c))]
    set_states(c, new)
    t.call(names["set_states"], twin, reals(*new), n, expect="ok")
    t.check(vector("get_states", c) == new and t.reals(c, state_names) == new, "the states read as set")
    derivatives = vector("derivatives", c)
    t.check(derivatives == vector("derivatives", twin), "the derivatives are those of the states set")
    t.check(derivatives != before, f"the derivatives changed with the states: {before} -> {derivatives}")
    t.free(twin)
    t.free(c)


def _me_ready(t, c, mode="event mode"):
    """From instantiated to event mode (or continuous-time mode) with the parameters ME needs."""
    for name, value in _me_parameters(t.fmu).items():
        t.set(c, name, value)
    t.enter(c)
    t.exit(c)
    if mode == "continuous-time mode":
        t.call(t.names["continuous_mode"], c, expect="ok")


@case(when=has_model_exchange)
def model_exchange_misuse(t):
    c = t.instantiate(fmu_type=ME)
    n, x = _me_arrays(t)
    info, flag = fmi2EventInfo(), c_int()
    t.call("fmi2GetNominalsOfContinuousStates", c, x, n, expect="ok")  # allowed in instantiated
    for function, arguments in (("fmi2SetTime", (0.0,)), ("fmi2EnterEventMode", ()),
                                ("fmi2GetDerivatives", (x, n)), ("fmi2GetContinuousStates", (x, n)),
                                ("fmi2SetContinuousStates", (x, n)), ("fmi2NewDiscreteStates", (byref(info),)),
                                ("fmi2EnterContinuousTimeMode", ()), ("fmi2GetEventIndicators", (None, 0))):
        t.call(function, c, *arguments, expect="refused", mentions="instantiated")
        t.call("fmi2Reset", c, expect="ok")
    for name, value in _me_parameters(t.fmu).items():
        t.set(c, name, value)
    t.enter(c)
    t.call("fmi2GetContinuousStates", c, x, n, expect="ok")
    t.call("fmi2GetDerivatives", c, x, n, expect="refused", mentions="initialization mode")
    t.call("fmi2Reset", c, expect="ok")
    _me_ready(t, c)
    t.call("fmi2SetContinuousStates", c, x, n, expect="refused", mentions="event mode")
    t.call("fmi2Reset", c, expect="ok")
    _me_ready(t, c, "continuous-time mode")
    t.call("fmi2NewDiscreteStates", c, byref(info), expect="refused", mentions="continuous-time mode")
    t.call("fmi2Reset", c, expect="ok")
    misuse = [  # (mode, function, arguments, what the message names)
        ("event mode", "fmi2SetTime", (math.nan,), "time"), ("event mode", "fmi2SetTime", (math.inf,), "time"),
        ("event mode", "fmi2GetContinuousStates", (x, n + 1), "nx"),
        ("event mode", "fmi2GetContinuousStates", (None, n), "NULL"),
        ("event mode", "fmi2GetDerivatives", (x, 0), "nx"), ("event mode", "fmi2GetDerivatives", (None, n), "NULL"),
        ("event mode", "fmi2GetNominalsOfContinuousStates", (None, n), "NULL"),
        ("event mode", "fmi2GetEventIndicators", (x, 1), "event indicators"),
        ("event mode", "fmi2NewDiscreteStates", (None,), "NULL"),
        ("event mode", "fmi2CompletedIntegratorStep", (1, byref(flag), byref(flag)), "event mode"),
        ("continuous-time mode", "fmi2CompletedIntegratorStep", (1, None, byref(flag)), "enterEventMode"),
        ("continuous-time mode", "fmi2CompletedIntegratorStep", (1, byref(flag), None), "terminateSimulation"),
        ("continuous-time mode", "fmi2SetContinuousStates", (reals(*[math.nan] * n), n), "not finite"),
        ("continuous-time mode", "fmi2SetContinuousStates", (reals(*[math.inf] * n), n), "not finite"),
        ("continuous-time mode", "fmi2SetContinuousStates", (x, n - 1), "nx"),
        ("continuous-time mode", "fmi2SetContinuousStates", (None, n), "NULL"),
        ("continuous-time mode", "fmi2EnterContinuousTimeMode", (), "continuous-time mode"),
    ]
    for mode, function, arguments, mentions in misuse:
        _me_ready(t, c, mode)
        t.call(function, c, *arguments, expect="refused", mentions=mentions)
        t.call("fmi2Reset", c, expect="ok")
    for variable in t.fmu.of("parameter", "Boolean") + t.fmu.of("parameter", "String"):
        _me_ready(t, c, "continuous-time mode")
        t.set(c, variable, variable.start, expect="refused", mentions="continuous-time mode")
        t.call("fmi2Reset", c, expect="ok")
    _me_ready(t, c)
    t.terminate(c)
    t.call("fmi2SetTime", c, 1.0, expect="refused", mentions="terminated")
    t.free(c)


@case(when=has_model_exchange)
def co_simulation_functions_on_a_model_exchange_instance_and_back(t):
    me = t.instantiate(fmu_type=ME)
    _me_ready(t, me)
    value = c_double()
    for function, arguments in (("fmi2DoStep", (0.0, 1e-3, 1)), ("fmi2GetRealStatus", (2, byref(value))),
                                ("fmi2GetStatus", (0, byref(c_int()))), ("fmi2CancelStep", ())):
        t.call(function, me, *arguments, expect="refused", mentions=function)
        t.call("fmi2Reset", me, expect="ok")
        _me_ready(t, me)
    cs = t.initialized()
    n, x = _me_arrays(t)
    for function, arguments in (("fmi2SetTime", (0.0,)), ("fmi2EnterEventMode", ()),
                                ("fmi2EnterContinuousTimeMode", ()), ("fmi2GetDerivatives", (x, n)),
                                ("fmi2GetContinuousStates", (x, n)),
                                ("fmi2NewDiscreteStates", (byref(fmi2EventInfo()),)),
                                ("fmi2GetEventIndicators", (None, 0)),
                                ("fmi2GetNominalsOfContinuousStates", (x, n))):
        t.call(function, cs, *arguments, expect="refused", mentions="Co-Simulation")
        t.reinitialize(cs)
    t.free(cs)
    t.free(me)


@case(when=lambda fmu: fmu.model_exchange and fmu.name == "PidController", fmi=BOTH)
def pid_model_exchange_runs_with_its_start_values(t):
    """rate_input = false (its start): the filtered derivative, its state starting at e, so der = 0; and z_dot."""
    for rate_input in (False, True):
        c = t.instantiate(fmu_type=ME)
        t.set(c, "rate_input", int(rate_input))
        t.set(c, "z", 0.3)
        t.enter(c)
        t.exit(c)
        e = 0.3 - 0.1  # z - z_desired
        t.check(t.reals(c, ["der(e_integral)", "der(e_filtered)", "e_filtered"]) == [e, 0.0, e],
                "der(int e) = e; the filter starts at e, der(e_filtered) = 0")
        t.set(c, "z_dot", 0.5)
        expected = 3.66e-3 * e + 2.00e-3 * (0.5 if rate_input else 0.0)  # kp*e + ki*0 + kd*de/dt
        t.check(abs(t.reals(c, ["U"])[0] - expected) <= 1e-15, f"U with rate_input = {rate_input}")
        t.free(c)


@case(when=has_model_exchange, fmi=BOTH)
def a_state_of_the_other_interface_is_refused(t):
    cs = t.initialized()
    t.drive(cs, 3)
    cs_data = t.serialize(cs, t.save(cs))
    me = t.instantiate(fmu_type=ME)
    _me_ready(t, me)
    me_data = t.serialize(me, t.save(me))
    t.deserialize(me, cs_data, expect="refused", mentions="a Co-Simulation state")
    t.deserialize(cs, me_data, expect="refused", mentions="a Model Exchange state")
    t.free(me)
    t.free(cs)
