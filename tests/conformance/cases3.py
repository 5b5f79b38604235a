"""The explicit cases of FMI 3.0: Trial3 (the Trial's calls in FMI 3.0) and what FMI 3.0 has of its own.

Every case of cases.py registered for both versions (``fmi=BOTH``) runs for
the FMI 3.0 FMUs through Trial3; the cases here are FMI 3.0's own: its
instantiation arguments, logging (the logger is never called for a category
that is off), the experiment passed to fmi3EnterInitializationMode, the
getters in Instantiated, nValues, the types the FMUs have none of, the time,
fmi3DoStep's report (success, a step undone, a step too long), FMU states of
the other version, Model Exchange's functions and states, and the functions
of capabilities the FMUs do not have.  Each runs in one child for every FMU
it applies to in turn (scope "each").
"""

import math

from .cases import BLANK_NAMES, NAMES_WITH_A_CHARACTER, NULL, Trial, case, has_model_exchange, is_plant, other_value
from .fuzz3 import DO_STEP_FLAGS, not_provided_arguments
from .host import (
    CS,
    DISCARD,
    ME,
    OK,
    Host,
    address_of,
    byref,
    c_bool,
    c_double,
    c_size_t,
    fmi3_getter_arguments,
    fmi3_instantiation_arguments,
    fmi3_setter_arguments,
    integer_buffer,
    integers,
    real_buffer,
    reals,
    string_buffer,
    strings,
    vrs,
)
from .oracle3 import CLOCK_FUNCTIONS, COUNTS, FMI3_NAMES, NAMES, OTHER_TYPES, time_reference


def booleans(*values):
    return (c_bool * len(values))(*values)


def boolean_buffer(n):
    return (c_bool * max(n, 1))()


STATES = {"instantiated": "Instantiated", "initialization mode": "Initialization Mode", "step complete": "Step Mode",
          "event mode": "Event Mode", "continuous-time mode": "Continuous-Time Mode", "terminated": "Terminated",
          "error": "error"}
"""FMI 2.0's names of the states (the cases', oracle.py's) to FMI 3.0's, as its messages give them."""


def _article(type_name):
    """An FMI 3.0 type name with its article: 'an Int32'."""
    return f"{'an' if type_name.startswith('Int') else 'a'} {type_name}"


def case3(when=None, timeout=10.0, scope="fmu"):
    """A case of the FMI 3.0 FMUs only."""
    return case(scope, when, timeout, fmi=3)


class Trial3(Trial):
    """The Trial's calls in FMI 3.0: fmi3SetupExperiment does not exist, so ``setup`` keeps the experiment
    for the next ``enter`` (fmi3EnterInitializationMode takes it); ``step`` returns fmi3DoStep's report."""

    names = NAMES
    setters = {"Real": ("fmi3SetFloat64", reals), "Integer": ("fmi3SetInt32", integers),
               "Boolean": ("fmi3SetBoolean", booleans), "String": ("fmi3SetString", strings)}
    getters = {"Real": ("fmi3GetFloat64", real_buffer), "Integer": ("fmi3GetInt32", integer_buffer),
               "Boolean": ("fmi3GetBoolean", boolean_buffer), "String": ("fmi3GetString", string_buffer)}
    version = 3
    step_failure = "undone"
    read_when_instantiated = "ok"

    def __init__(self, fmu, fmus, host, work, every=None):
        super().__init__(fmu, fmus, host, work, every)
        self.experiments = {}  # instance -> (start, stop) of its next fmi3EnterInitializationMode

    def state(self, name):
        return STATES[name]

    def type_text(self, type_name):
        return _article(FMI3_NAMES[type_name])

    def values_call(self, function, c, references, n, values, expect="ok", mentions=None, fmu=None):
        return self.call(function, c, references, n, values, n, expect=expect, mentions=mentions, fmu=fmu)

    # ---- life cycle --------------------------------------------------------------------------
    def instantiate(self, name=b"conformance", fmu_type=CS, guid=None, expect="instance", mentions=None, fmu=None,
                    function=None, **options):
        """fmi3InstantiateCoSimulation (fmu_type ME: ...ModelExchange); options: host.fmi3_instantiation_arguments'
        (logging, logger, environment, resources, event_mode_used, early_return, required)."""
        fmu = fmu or self.fmu
        function = function or ("fmi3InstantiateModelExchange" if fmu_type == ME else "fmi3InstantiateCoSimulation")
        token = fmu.guid.encode() if guid is None else None if guid is NULL else guid
        options.setdefault("logging", True)
        arguments = fmi3_instantiation_arguments(fmu, self.host, function, None if name is NULL else name, token,
                                                 **options)
        return self.call(function, *arguments, expect=expect, mentions=mentions, fmu=fmu)

    def setup(self, c, start=0.0, stop=None, expect="ok", mentions=None, fmu=None):
        self.experiments[c] = (start, stop)

    def enter(self, c, expect="ok", mentions=None, fmu=None, start=None, stop=None, tolerance=None):
        kept_start, kept_stop = self.experiments.pop(c, (0.0, None))
        start, stop = kept_start if start is None else start, kept_stop if stop is None else stop
        return self.call("fmi3EnterInitializationMode", c, tolerance is not None, tolerance or 0.0, start,
                         stop is not None, stop or 0.0, expect=expect, mentions=mentions, fmu=fmu)

    def initialized(self, fmu_type=CS, parameters=None, start=0.0, stop=None, fmu=None, name=b"conformance",
                    **options):
        c = self.instantiate(fmu_type=fmu_type, fmu=fmu, name=name, **options)
        for variable, value in (parameters or {}).items():
            self.set(c, variable, value, fmu=fmu)
        self.enter(c, fmu=fmu, start=start, stop=stop)
        self.exit(c, fmu=fmu)
        return c

    def step(self, c, t, h, expect="ok", mentions=None, fmu=None, null=None):
        """fmi3DoStep (null: the out-pointer to pass as NULL); (status, eventHandlingNeeded, terminateSimulation,
        earlyReturn, lastSuccessfulTime)."""
        flags, reached = [c_bool(True) for _ in range(3)], c_double(-1.0)
        pointers = [None if name == null else byref(value) for name, value in zip(DO_STEP_FLAGS, flags + [reached])]
        status = self.call("fmi3DoStep", c, t, h, True, *pointers, expect=expect, mentions=mentions, fmu=fmu)
        return (status, *(f.value for f in flags), reached.value)

    def last_time(self, c, fmu=None):
        """The FMU's time, read as the variable time."""
        fmu = fmu or self.fmu
        value = real_buffer(1)
        self.values_call("fmi3GetFloat64", c, vrs(time_reference(fmu)), 1, value, fmu=fmu)
        return value[0]

    # ---- Model Exchange ----------------------------------------------------------------------
    def update_discrete_states(self, c, expect="ok", mentions=None, null=None):
        """fmi3UpdateDiscreteStates (null: the index of the out-pointer to pass as NULL); whether it reports
        nothing to iterate, no time event."""
        flags, next_time = [c_bool(True) for _ in range(5)], c_double(-1.0)
        pointers = [byref(f) for f in flags] + [byref(next_time)]
        if null is not None:
            pointers[null] = None
        self.call("fmi3UpdateDiscreteStates", c, *pointers, expect=expect, mentions=mentions)
        return not any(f.value for f in flags)

    def completed_integrator_step(self, c, expect="ok", mentions=None, null=None):
        enter_event, terminate = c_bool(True), c_bool(True)
        pointers = [None if null == 0 else byref(enter_event), None if null == 1 else byref(terminate)]
        self.call("fmi3CompletedIntegratorStep", c, True, *pointers, expect=expect, mentions=mentions)
        return not enter_event.value and not terminate.value

    def count(self, c, function, expect="ok", null=False):
        value = c_size_t(99)
        self.call(function, c, None if null else byref(value), expect=expect, mentions="NULL" if null else None)
        return value.value

    def typed(self, c, verb, type_name, references, values=(), n_values=None, expect="ok", mentions=None):
        """fmi3Get{type} (verb "get") or fmi3Set{type} of any FMI 3.0 type, Binary and Clock included."""
        if verb == "get":
            arguments, _ = fmi3_getter_arguments(type_name, references, n_values=n_values)
        else:
            arguments = fmi3_setter_arguments(type_name, references, values, n_values=n_values)
        return self.call(f"fmi3{verb.title()}{FMI3_NAMES[type_name]}", c, *arguments, expect=expect,
                         mentions=mentions)


def _twin(t):
    """This model's FMI 2.0 native FMU (the same C behind fmi2.c)."""
    return next(f for f in t.every if f.version == 2 and f.kind == "native" and f.name == t.fmu.name)


# ==== instantiation and logging =====================================================================


@case3()
def instantiate_with_invalid_arguments(t):
    """instanceName NULL, empty, white space only (section 2.3.1: "must be a non empty string (in other words, must
    have at least one character that is not a white space)") or not UTF-8; the token wrong, empty, NULL, the FMI 2.0
    twin's GUID, almost this one; eventModeUsed, requiredIntermediateVariables; Model Exchange where there is none;
    Scheduled Execution: NULL and why, and with loggingOn false NULL without a word (the logger must not be
    called).  A name with one character that is not white space is fine."""
    guid = t.fmu.guid.encode()
    interfaces = (CS, ME) if t.fmu.model_exchange else (CS,)
    for logging in (True, False):
        said = (lambda expect: expect) if logging else (lambda expect: "silent-null")
        for interface in interfaces:
            for name in (NULL, b"", b"\xff\xfe", b"\xc0\x80", b"ok\xe2\x82") + BLANK_NAMES:
                t.free(t.instantiate(name=name, fmu_type=interface, logging=logging, expect=said("null"),
                                     mentions="instanceName"))
            for name in NAMES_WITH_A_CHARACTER:
                t.free(t.instantiate(name=name, fmu_type=interface, logging=logging))
            for token in (b"{00000000-0000-0000-0000-000000000000}", b"", NULL, _twin(t).guid.encode(),
                          guid + b"x", guid[:-1], b"\xff"):
                t.free(t.instantiate(guid=token, fmu_type=interface, logging=logging, expect=said("null"),
                                     mentions="instantiationToken"))
        t.free(t.instantiate(event_mode_used=True, logging=logging, expect=said("null"), mentions="eventModeUsed"))
        for required in ((0,), (0, 1), (99,)):
            t.free(t.instantiate(required=required, logging=logging, expect=said("null"),
                                 mentions="requiredIntermediateVariables"))
        if not t.fmu.model_exchange:
            t.free(t.instantiate(fmu_type=ME, logging=logging, expect=said("null"), mentions="Co-Simulation only"))
        t.instantiate(function="fmi3InstantiateScheduledExecution", logging=logging, expect=said("null"),
                      mentions="no Scheduled Execution")
    t.free(t.instantiate(logger=False, guid=b"", expect="silent-null"))  # no logMessage: nothing to say it with


@case3()
def resource_paths_environment_and_no_logger(t):
    """The native kind needs no resources and does not read resourcePath (a native path, with or without its
    trailing separator, NULL, a URI, nonsense); the logger gets the instanceEnvironment given (NULL too); a NULL
    logMessage with loggingOn true: refused calls say nothing and nothing breaks."""
    path = t.fmu.resource_path.encode()
    for resources in (path, path.rstrip(b"/"), None, b"", t.fmu.resources.as_uri().encode(), b"/no/such/folder/",
                      b"\xff\xfe", b"relative/resources/"):
        c = t.initialized(resources=resources)
        t.step(c, 0.0, 2e-3)
        t.free(c)
    for environment, expected in (("host", address_of(t.host.environment)), (None, None)):
        c = t.instantiate(environment=environment)
        t.step(c, 0.0, 2e-3, expect="refused", mentions="Instantiated")
        t.check(t.host.environments[-1] == expected, f"the logger gets instanceEnvironment {expected}: "
                                                     f"{t.host.environments[-1]}")
        t.free(c)
    c = t.instantiate(logger=False)
    t.step(c, 0.0, 2e-3, expect="silent-error")
    t.call("fmi3SetDebugLogging", c, True, 0, None, expect="ok")
    t.exit(c, expect="silent-error")
    t.reset(c)
    t.enter(c)
    t.exit(c)
    t.drive(c, 3)
    t.free(c)


@case3()
def with_logging_off_the_logger_is_not_called(t):
    """loggingOn false enables no category (FMI 3.0 section 2.3.1): refusals (an undeclared log category among them)
    and a discarded step say nothing; fmi3SetDebugLogging then enables the categories it names (logAll: every
    message), or all."""
    c = t.initialized(logging=False)
    t.step(c, 1.0, 2e-3, expect="silent-error")
    t.call("fmi3SetDebugLogging", c, False, 1, strings(b"nonsense"), expect="silent-error")
    t.reinitialize(c)
    if is_plant(t.fmu):
        t.step(c, 0.0, 1e9, expect="silent-discard")
    t.set(c, t.fmu.of("parameter")[0], other_value(t.fmu.of("parameter")[0]), expect="silent-error")
    t.call("fmi3SetDebugLogging", c, True, 1, strings(b"logStatusWarning"), expect="ok")
    t.step(c, 1.0, 2e-3, expect="silent-error")
    t.call("fmi3SetDebugLogging", c, True, 1, strings(b"nonsense"), expect="silent-error")  # logStatusError is off
    t.call("fmi3SetDebugLogging", c, True, 0, None, expect="ok")  # every category
    t.reinitialize(c)
    t.step(c, 1.0, 2e-3, expect="refused", mentions="currentCommunicationPoint")
    t.call("fmi3SetDebugLogging", c, False, 1, strings(b"logStatusError"), expect="ok")
    t.step(c, 1.0, 2e-3, expect="refused", mentions="error")  # logAll is still on: everything gets through
    t.call("fmi3SetDebugLogging", c, False, 1, strings(b"logAll"), expect="ok")
    t.step(c, 1.0, 2e-3, expect="silent-error")
    t.call("fmi3SetDebugLogging", c, False, 1, strings(b"nonsense"), expect="silent-error")
    t.reinitialize(c)
    t.call("fmi3SetDebugLogging", c, True, 2, strings(b"logStatusError", b"nonsense"), expect="silent-error")
    t.step(c, 1.0, 2e-3, expect="silent-error")  # the refused call enabled nothing
    t.free(c)
    t.free(t.instantiate(guid=b"", logging=False, expect="silent-null"))


@case3()
def version_visible_and_one_name_twice(t):
    version = t.fmu.functions["fmi3GetVersion"]()
    t.check(version == b"3.0", f"fmi3GetVersion() = {version!r}")
    arguments = list(fmi3_instantiation_arguments(t.fmu, t.host, "fmi3InstantiateCoSimulation", b"twin",
                                                  t.fmu.guid.encode()))
    arguments[3] = True  # visible
    a = t.call("fmi3InstantiateCoSimulation", *arguments, expect="instance")
    b = t.instantiate(name=b"twin", early_return=True)
    t.check(a != b, "two instances of one name are two instances")
    for c in (a, b):
        t.enter(c)
        t.exit(c)
        t.step(c, 0.0, 2e-3)
        t.free(c)


# ==== the life cycle ==================================================================================


@case3()
def enter_initialization_mode_checks_the_experiment(t):
    """NaN or inf start, stop < start, NaN stop, tolerance <= 0 or NaN: refused; undefined tolerance and stop are
    not read; a step may end at stopTime, not beyond; the start time is where stepping starts."""
    c = t.instantiate()
    invalid = [(0, 0.0, math.nan, 0, 0.0), (0, 0.0, math.inf, 0, 0.0), (0, 0.0, 1.0, 1, 0.5),
               (0, 0.0, 0.0, 1, math.nan), (0, 0.0, 0.0, 1, math.inf), (1, math.nan, 0.0, 0, 0.0),
               (1, 0.0, 0.0, 0, 0.0), (1, -1e-6, 0.0, 0, 0.0)]
    for arguments in invalid:
        t.call("fmi3EnterInitializationMode", c, *arguments, expect="refused", mentions="fmi3EnterInitializationMode")
        t.reset(c)
    t.call("fmi3EnterInitializationMode", c, False, math.nan, -3.0, False, math.nan, expect="ok")
    t.exit(c)
    t.check(t.last_time(c) == -3.0, "Step Mode starts at startTime")
    t.step(c, -3.0, 1.0)
    t.reset(c)
    t.enter(c, tolerance=1e-6, start=0.5, stop=0.5 + 4e-3)
    t.exit(c)
    t.step(c, 0.5, 2e-3)
    t.step(c, 0.5 + 2e-3, 2e-3)  # ends at stopTime within rounding
    t.step(c, 0.5 + 4e-3, 2e-3, expect="refused", mentions="stopTime")
    t.free(c)


@case3()
def getters_before_and_during_initialization(t):
    """Instantiated: the start values (FMI 3.0 allows it) and time 0; Initialization Mode: what was set, and the
    time is the start time."""
    c = t.instantiate()
    for variable in t.fmu.of("parameter") + t.fmu.of("input"):
        t.check(t.get(c, variable) == (variable.start if variable.type != "Boolean" else bool(variable.start)),
                f"{variable.name} reads its start value {variable.start!r} in Instantiated")
    t.check(t.last_time(c) == 0.0, "time is 0 in Instantiated")
    changed = t.fmu.of("parameter")[0]
    t.set(c, changed, other_value(changed))
    t.enter(c, start=0.25)
    t.check(t.get(c, changed) == other_value(changed), f"{changed.name} reads as set")
    t.check(t.last_time(c) == 0.25, "time is the start time in Initialization Mode")
    t.reals(c, [v.name for v in t.fmu.of("output", "Real")])
    t.exit(c)
    t.free(c)


# ==== variables ========================================================================================


@case3()
def getters_and_setters_of_every_type(t):
    """Float64, Int32, Boolean, String round-trip; the other FMI 3.0 types (no variable has one): no value
    reference is fmi3OK, any is refused naming the variable's type; nValues other than nValueReferences refused;
    unknown value references refused."""
    c = t.instantiate()
    for variable in t.fmu.of("parameter") + t.fmu.of("input"):
        t.set(c, variable, other_value(variable))
        t.check(t.get(c, variable) == other_value(variable), f"{variable.name} reads back {other_value(variable)!r}")
    first = t.fmu.variables[0]
    for type_name in OTHER_TYPES:
        values = [b"\x01"] if type_name == "Binary" else [1]
        t.typed(c, "get", type_name, [])
        t.typed(c, "set", type_name, [], [])
        t.typed(c, "get", type_name, [first.vr], expect="refused",
                mentions=f"{first.name}, {t.type_text(first.type)}, not {_article(type_name)}")
        t.reset(c)
        t.typed(c, "set", type_name, [first.vr], values, expect="refused", mentions=f"not {_article(type_name)}")
        t.reset(c)
    for type_name in ("Real", "Integer", "Boolean", "String") + OTHER_TYPES:
        if type_name == "Clock":
            continue  # fmi3Get/SetClock take no nValues
        values = [b"\x01"] if type_name == "Binary" else [b"z2"] if type_name == "String" else [1]
        for n_values in (0, 2):
            t.typed(c, "get", type_name, [first.vr], n_values=n_values, expect="refused",
                    mentions=f"nValues = {n_values}, but the 1 value references")
            t.reset(c)
            t.typed(c, "set", type_name, [first.vr], values, n_values=n_values, expect="refused",
                    mentions=f"nValues = {n_values}")
            t.reset(c)
        t.typed(c, "get", type_name, [], n_values=1, expect="refused", mentions="nValues = 1")
        t.reset(c)
    t.typed(c, "get", "Real", [len(t.fmu.variables)], expect="refused", mentions="unknown value reference")
    t.free(c)


@case3()
def time_is_the_fmus_time_and_cannot_be_set(t):
    c = t.instantiate()
    t.check(t.last_time(c) == 0.0, "time 0 in Instantiated")
    t.values_call("fmi3SetFloat64", c, vrs(time_reference(t.fmu)), 1, reals(1.0), expect="refused",
                  mentions="time is the independent variable and cannot be set")
    t.reinitialize(c)
    t.drive(c, 3)
    t.check(t.last_time(c) == 2 * 2e-3 + 2e-3, "time is where the last step ended, t + h")
    value = real_buffer(2)
    t.values_call("fmi3GetFloat64", c, vrs(0, time_reference(t.fmu)), 2, value)
    t.check(value[1] == t.last_time(c), "time among other value references")
    t.free(c)


# ==== fmi3DoStep ========================================================================================


@case3()
def do_step_reports_what_it_did(t):
    """Done: fmi3OK, lastSuccessfulTime = t + h, no event, no termination, no early return, whether
    earlyReturnAllowed or not; an out-pointer NULL: refused before the step, naming it."""
    for early_return in (False, True):
        c = t.initialized(early_return=early_return)
        reports = [t.step(c, 0.0, 2e-3), t.step(c, 2e-3, 3e-3)]
        t.check(reports == [(OK, False, False, False, 2e-3), (OK, False, False, False, 2e-3 + 3e-3)],
                f"the reports of two steps: {reports}")
        t.free(c)
    c = t.initialized()
    for null in DO_STEP_FLAGS:
        t.step(c, 0.0, 2e-3, null=null, expect="refused", mentions=f"{null} is NULL")
        t.check(t.last_time(c) == 0.0, "a refused step did not move the time")
        t.reinitialize(c)
    t.free(c)


@case3(when=lambda fmu: fmu.name in ("FlappingPlant", "PidController"))
def a_step_that_cannot_be_completed_is_undone(t):
    """The plant without damping under a forcing of 1e300 (its state overflows), the PID over a 1e300 s step (its
    outputs overflow): fmi3Discard, terminateSimulation, lastSuccessfulTime the step's start, every value as
    before the step; the instance stays in Step Mode, and a sane step from there succeeds."""
    plant = is_plant(t.fmu)
    c = t.initialized(parameters={"kd1": 0.0, "kd2": 0.0} if plant else None)
    t.drive(c, 5)
    start = t.last_time(c)
    names = [v.name for v in t.fmu.variables if v.type == "Real" and v.causality != "independent"]
    if plant:
        t.set(c, "tau", 1e300)
    before = t.reals(c, names)
    report = t.step(c, start, 1e-3 if plant else 1e300, expect="undone", mentions="finite at t = ")
    t.check(report == (DISCARD, False, True, False, start), f"the report of the step undone: {report}")
    t.check(t.reals(c, names) == before, "every value is as before the step")
    t.check(t.last_time(c) == start, "the time is the step's start")
    if plant:
        t.set(c, "tau", 0.0)
    t.check(t.step(c, start, 1e-3) == (OK, False, False, False, start + 1e-3), "a sane step from there succeeds")
    t.terminate(c)
    t.free(c)


@case3(when=is_plant)
def a_step_too_long_is_discarded_for_a_shorter_one(t):
    """More than 10^6 RK4 substeps: fmi3Discard without terminateSimulation; a shorter step from the same point
    succeeds."""
    c = t.initialized()
    t.drive(c, 2)
    start = t.last_time(c)
    report = t.step(c, start, 1e9, expect="undone", mentions="substeps")
    t.check(report == (DISCARD, False, False, False, start), f"the report of the step too long: {report}")
    t.check(t.step(c, start, 2e-3) == (OK, False, False, False, start + 2e-3), "the shorter step succeeds")
    t.free(c)


# ==== FMU states ========================================================================================


@case3()
def states_of_the_fmi2_twin_and_back_are_refused(t):
    """The FMI 2.0 FMU of the same model carries another token in its bytes: refused both ways, while both run
    side by side in one process, bit for bit alike."""
    twin = Trial(_twin(t), [_twin(t)], Host(t.host.channel, 2), t.work)
    c2, c3 = twin.initialized(), t.initialized()
    t.check(twin.drive(c2, 5) == t.drive(c3, 5), "the FMI 2.0 and FMI 3.0 FMUs give the same outputs")
    data2, data3 = twin.serialize(c2, twin.save(c2)), t.serialize(c3, t.save(c3))
    t.deserialize(c3, data2, expect="refused", mentions="another FMU (instantiationToken differs)")
    twin.deserialize(c2, data3, expect="refused", mentions="another FMU (GUID differs)")
    twin.free(c2)
    twin.host.flush()
    t.free(c3)


# ==== Model Exchange ========================================================================================


@case3(when=has_model_exchange)
def model_exchange_in_every_state(t):
    """FMI 3.0's Model Exchange table: the counts in any state; fmi3SetTime in Continuous-Time Mode only (FMI 2.0
    also in Event Mode; how far back it may go: cases.py), fmi3EnterEventMode from Continuous-Time Mode only, the
    nominals not in Instantiated, the derivatives in Initialization Mode (the initial values);
    fmi3UpdateDiscreteStates' six out-pointers; fmi3EvaluateDiscreteStates in Event Mode; time as set."""
    n, x = len(t.fmu.states), real_buffer(len(t.fmu.states))
    c = t.instantiate(fmu_type=ME)
    t.check([t.count(c, f) for f in COUNTS] == [n, 0], "the numbers of states and event indicators")
    for function, arguments in (("fmi3SetTime", (0.0,)), ("fmi3EnterEventMode", ()),
                                ("fmi3GetNominalsOfContinuousStates", (x, n)),
                                ("fmi3GetContinuousStateDerivatives", (x, n)), ("fmi3EvaluateDiscreteStates", ()),
                                ("fmi3EnterContinuousTimeMode", ())):
        t.call(function, c, *arguments, expect="refused", mentions="Instantiated")
        t.reset(c)
    t.enter(c)
    t.call("fmi3GetContinuousStateDerivatives", c, x, n, expect="ok")
    t.call("fmi3GetNominalsOfContinuousStates", c, x, n, expect="ok")
    t.call("fmi3SetTime", c, 0.0, expect="refused", mentions="Initialization Mode")
    t.reinitialize(c)
    t.call("fmi3EvaluateDiscreteStates", c, expect="ok")
    for function, arguments in (("fmi3SetTime", (0.0,)), ("fmi3EnterEventMode", ()),
                                ("fmi3SetContinuousStates", (x, n))):
        t.call(function, c, *arguments, expect="refused", mentions="Event Mode")
        t.reinitialize(c)
    for null in range(6):
        t.update_discrete_states(c, null=null, expect="refused", mentions="is NULL")
        t.reinitialize(c)
    t.call("fmi3EnterContinuousTimeMode", c, expect="ok")
    for null in (0, 1):
        t.completed_integrator_step(c, null=null, expect="refused", mentions="is NULL")
        t.reinitialize(c)
        t.call("fmi3EnterContinuousTimeMode", c, expect="ok")
    t.call("fmi3SetTime", c, 0.125, expect="ok")
    t.check(t.last_time(c) == 0.125, "time reads as set")
    t.check(t.count(c, COUNTS[0], null=True, expect="refused") == 99, "a NULL pointer for the number is refused")
    t.check([t.count(c, f) for f in COUNTS] == [n, 0], "the numbers in the state 'error'")
    t.call("fmi3GetContinuousStates", c, x, n, expect="ok")
    t.call("fmi3EnterContinuousTimeMode", c, expect="refused", mentions="error")
    t.reinitialize(c)
    t.terminate(c)
    t.call("fmi3GetNominalsOfContinuousStates", c, x, n, expect="ok")
    t.call("fmi3SetTime", c, 1.0, expect="refused", mentions="Terminated")
    t.free(c)


@case3(when=has_model_exchange)
def functions_of_the_other_interface_are_refused(t):
    me, n, x = t.initialized(fmu_type=ME), len(t.fmu.states), real_buffer(len(t.fmu.states))
    step = (0.0, 1e-3, True, *[byref(c_bool()) for _ in range(3)], byref(c_double()))
    for function, arguments in (("fmi3DoStep", step), ("fmi3EnterStepMode", ()),
                                ("fmi3GetOutputDerivatives", not_provided_arguments("fmi3GetOutputDerivatives", 0))):
        t.call(function, me, *arguments, expect="refused", mentions="the instance is a Model Exchange one")
        t.reinitialize(me)
    cs = t.initialized()
    for function, arguments in (("fmi3SetTime", (0.0,)), ("fmi3EnterContinuousTimeMode", ()),
                                ("fmi3GetContinuousStateDerivatives", (x, n)), ("fmi3GetContinuousStates", (x, n)),
                                ("fmi3GetEventIndicators", (None, 0)), ("fmi3GetNominalsOfContinuousStates", (x, n)),
                                ("fmi3GetNumberOfContinuousStates", (byref(c_size_t()),))):
        t.call(function, cs, *arguments, expect="refused", mentions="the instance is a Co-Simulation one")
        t.reinitialize(cs)
    t.call("fmi3EnterEventMode", cs, expect="refused", mentions="hasEventMode is false")
    t.free(cs)
    t.free(me)


# ==== what the FMUs do not have ==========================================================================

NOT_PROVIDED_MESSAGES = {
    "fmi3GetDirectionalDerivative": "providesDirectionalDerivatives is false",
    "fmi3GetAdjointDerivative": "providesAdjointDerivatives is false",
    "fmi3EnterConfigurationMode": "no structural parameters", "fmi3ExitConfigurationMode": "no structural parameters",
    "fmi3GetNumberOfVariableDependencies": "providesPerElementDependencies is false",
    "fmi3GetVariableDependencies": "providesPerElementDependencies is false",
    "fmi3ActivateModelPartition": "not Scheduled Execution", "fmi3EnterStepMode": "hasEventMode is false",
    "fmi3GetOutputDerivatives": "maxOutputDerivativeOrder is 0", **{f: "no clocks" for f in CLOCK_FUNCTIONS},
}


@case3()
def functions_the_fmu_does_not_provide(t):
    """Each refused with a message naming the capability it lacks; fmi3GetOutputDerivatives of nothing, Clocks of
    no value reference and fmi3EvaluateDiscreteStates in Event Mode are fmi3OK; Co-Simulation has no Event Mode."""
    c = t.initialized()
    for function, cause in NOT_PROVIDED_MESSAGES.items():
        if function == "fmi3GetOutputDerivatives" and t.fmu.max_output_derivative_order:
            cause = "not an output"  # an FMU that gives derivatives refuses them of its first variable, a parameter
        t.call(function, c, *not_provided_arguments(function, 1), expect="refused", mentions=cause)
        t.reinitialize(c)
    t.call("fmi3GetOutputDerivatives", c, *not_provided_arguments("fmi3GetOutputDerivatives", 0), expect="ok")
    t.typed(c, "get", "Clock", [])
    t.call("fmi3EvaluateDiscreteStates", c, expect="refused", mentions="Step Mode")
    t.reinitialize(c)
    t.call("fmi3EnterEventMode", c, expect="refused", mentions="no Event Mode in Co-Simulation")
    t.free(c)
    if t.fmu.model_exchange:
        me = t.initialized(fmu_type=ME)
        t.call("fmi3EvaluateDiscreteStates", me, expect="ok")
        t.free(me)
    arguments = fmi3_instantiation_arguments(t.fmu, t.host, "fmi3InstantiateScheduledExecution", b"se",
                                             t.fmu.guid.encode())
    t.call("fmi3InstantiateScheduledExecution", *arguments, expect="null", mentions="no Scheduled Execution")
