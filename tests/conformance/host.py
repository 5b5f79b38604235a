"""The FMUs under test and the recording host, of FMI 2.0 and FMI 3.0.

``Fmu`` is one FMU, extracted once and its binary loaded in the runner before
any child is forked.  Its ``functions`` are the raw ctypes functions of
``fmpy.fmi2.FMU2Slave`` and ``FMU2Model`` (FMI 3.0: ``fmpy.fmi3.FMU3Slave``,
``FMU3Model`` and ``FMU3ScheduledExecution``), fmpy's own argument types, no
status check, so a case can pass anything, NULL included.  Its variables carry
the FMI 2.0 type names (Real, Integer, Boolean, String) for both versions, so
that one oracle serves both; FMI 3.0's ``time`` is the last of them.

``Host`` is the importer in a child: its own logger (FMI 2.0's callbacks or
FMI 3.0's ``fmi3LogMessageCallback``), and ``call`` records per call the
status, the messages logged during it, and whether that is what the case
expected (``EXPECTATIONS``).
"""

import os
import zipfile
from ctypes import (
    POINTER,
    byref,
    c_bool,
    c_char_p,
    c_double,
    c_float,
    c_int,
    c_int8,
    c_int16,
    c_int32,
    c_int64,
    c_size_t,
    c_uint,
    c_uint8,
    c_uint16,
    c_uint32,
    c_uint64,
    c_void_p,
    cast,
    create_string_buffer,
)
from dataclasses import dataclass
from pathlib import Path

from fmpy import calloc, free, read_model_description
from fmpy.fmi2 import (
    FMU2Model,
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2EventInfo,
)
from fmpy.fmi3 import (
    FMU3Model,
    FMU3ScheduledExecution,
    FMU3Slave,
    fmi3ClockUpdateCallback,
    fmi3IntermediateUpdateCallback,
    fmi3LockPreemptionCallback,
    fmi3LogMessageCallback,
    fmi3UnlockPreemptionCallback,
)

from hoverfmu.fmus.models import model_class

OK, WARNING, DISCARD, ERROR, FATAL, PENDING = range(6)
STATUS_NAMES = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")
ME, CS = 0, 1
DO_STEP_STATUS, PENDING_STATUS, LAST_SUCCESSFUL_TIME, TERMINATED = range(4)
INSTANTIATE = ("fmi2Instantiate", "fmi3InstantiateCoSimulation", "fmi3InstantiateModelExchange",
               "fmi3InstantiateScheduledExecution")
FMI3_TYPES = {"Float64": "Real", "Int32": "Integer", "Boolean": "Boolean", "String": "String"}
"""FMI 3.0's names of the four types the FMUs have, to FMI 2.0's (the names Fmu.variables use)."""

EXPECTATIONS = {
    # expectation: what it means (statuses fmi2* and fmi3* alike; "instantiate": the version's instantiation)
    "ok": "status OK",
    "allowed": "status OK or Warning (an allowed call with valid arguments)",
    "warning": "status Warning and a message",
    "discard": "status Discard and a one-line message naming the call",
    "undone": "status Discard and a one-line Discard message (FMI 3.0: the step could not be completed, undone)",
    "refused": "status Error and a one-line error message naming the call (state or argument refused)",
    "error": "status Error and a one-line error message (the model could not complete the call)",
    "silent-error": "status Error without a message (no live instance to log through; FMI 3.0: or the "
                    "instance's logging is off for errors)",
    "silent-warning": "status Warning without a message (FMI 3.0: logging off for warnings)",
    "silent-discard": "status Discard without a message (FMI 3.0: logging off for discards)",
    "instance": "the instantiation returns an instance",
    "null": "the instantiation returns NULL and logs a one-line error message naming the function",
    "silent-null": "the instantiation returns NULL without a message (no logger to say why; FMI 3.0: or "
                   "loggingOn false)",
    "void": "a void function returns",
}


@dataclass(frozen=True)
class Variable:
    vr: int
    name: str
    type: str         # Real, Integer, Boolean, String
    causality: str    # parameter, input, output, local
    start: object     # the Python start value (None for outputs and derivatives)
    check: object     # "> 0", ">= 0", a tuple of choices, or None


class Fmu:
    """One FMU of one kind: extracted into ``folder``, its binary loaded once."""

    def __init__(self, kind, name, archive, folder):
        folder = Path(folder)
        with zipfile.ZipFile(archive) as packed:
            packed.extractall(folder)
        description = read_model_description(str(archive))
        self.kind, self.name, self.archive, self.folder = kind, name, Path(archive), folder
        self.version = int(description.fmiVersion.split(".")[0])
        self.guid = description.guid
        self.model_exchange = description.modelExchange is not None
        self.max_output_derivative_order = description.coSimulation.maxOutputDerivativeOrder or 0
        self.can_interpolate_inputs = bool(description.coSimulation.canInterpolateInputs)
        declared = {v.name: v for v in model_class(name).VARIABLES}
        self.variables = [Variable(v.valueReference, v.name, FMI3_TYPES.get(v.type, v.type), v.causality,
                                   declared[v.name].start if v.name in declared else None,
                                   declared[v.name].check if v.name in declared else None)
                          for v in description.modelVariables]
        assert [v.vr for v in self.variables] == list(range(len(self.variables)))
        by_name = {v.name: v.valueReference for v in description.modelVariables}
        self.derivatives = [d.variable.valueReference for d in description.derivatives]
        self.states = [by_name[d.variable.name[len("der("):-1]] for d in description.derivatives]
        identifier = description.coSimulation.modelIdentifier
        classes = (FMU2Model, FMU2Slave) if self.version == 2 else (FMU3Model, FMU3Slave, FMU3ScheduledExecution)
        self.loaded = [cls(guid=self.guid, modelIdentifier=identifier, unzipDirectory=str(folder))
                       for cls in classes]
        self.functions = {name: f for fmu in self.loaded for name, f in fmu._functions.items()}
        self.resources = folder / "resources"
        self.resource_uri = self.resources.as_uri()
        self.resource_path = str(self.resources) + os.sep  # FMI 3.0: a native path, a trailing separator

    @property
    def label(self):
        return f"{self.kind}/{self.name}"

    def vr(self, name):
        return next(v.vr for v in self.variables if v.name == name)

    def variable(self, name):
        return self.variables[self.vr(name)]

    def of(self, causality, type_=None):
        return [v for v in self.variables if v.causality == causality and (type_ is None or v.type == type_)]


def text_of(message, version=2):
    """A message as the logger got it: FMI 2.0's is a printf format, '%' doubled; FMI 3.0 doubles '#' (a
    variable is named #<value reference>#)."""
    escape = "%" if version == 2 else "#"
    return (message or b"").decode("utf-8", "replace").replace(2 * escape, escape)


def summary(value):
    """A short description of one argument of a call."""
    if isinstance(value, bytes):
        return repr(value[:40]) + ("..." if len(value) > 40 else "")
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (int, str)) or value is None:
        return repr(value)
    if hasattr(value, "_length_") and hasattr(value, "_type_"):  # a ctypes array
        items = list(value)[:4]
        return "[" + ", ".join(summary(v) for v in items) + (", ...]" if len(value) > 4 else "]")
    return type(value).__name__


def judge(function, expect, result, messages, mentions=None):
    """'' when the call did what ``expect`` says (see EXPECTATIONS), else what went wrong."""
    if expect is None or expect == "void":
        return ""
    if function in INSTANTIATE:
        if expect == "instance":
            return "" if result else f"{function} returned NULL"
        if result:
            return f"expected {expect}, got an instance"
        if expect == "silent-null":
            return "" if not messages else f"expected no message, got {messages[0][2]!r}"
        return _message_problem(messages, ERROR, function, mentions)
    got = STATUS_NAMES[result] if 0 <= result < len(STATUS_NAMES) else f"status {result}"
    wanted = {"ok": (OK,), "allowed": (OK, WARNING), "warning": (WARNING,), "discard": (DISCARD,),
              "undone": (DISCARD,), "refused": (ERROR,), "error": (ERROR,), "silent-error": (ERROR,),
              "silent-warning": (WARNING,), "silent-discard": (DISCARD,)}[expect]
    if result not in wanted:
        said = f" ({messages[0][2][:300]})" if messages else ""
        return f"expected {expect}, got {got}{said}"
    if expect.startswith("silent-"):
        return "" if not messages else f"expected no message, got {messages[0][2]!r}"
    if expect in ("warning", "discard"):
        return _message_problem(messages, result, function, mentions)
    if expect == "undone":
        return _message_problem(messages, DISCARD, None, mentions)
    if expect == "refused":
        return _message_problem(messages, ERROR, function, mentions)
    if expect == "error":
        return _message_problem(messages, ERROR, None, mentions)
    return ""


def _message_problem(messages, status, function, mentions):
    matching = [text for level, _, text in messages if level == status]
    if not matching:
        return f"no message with status {STATUS_NAMES[status]} was logged"
    text = matching[0]
    if "\n" in text:
        return f"the message is not one line: {text!r}"
    for word in ([function] if function else []) + ([mentions] if isinstance(mentions, str) else list(mentions or ())):
        if word not in text:
            return f"the message does not mention {word!r}: {text!r}"
    return ""


class Host:
    """The importing tool of one case: callbacks, a logger that keeps every message, recorded calls.

    ``channel`` (runner.Channel) is marked with each call before it is made, so
    that a crash or a hang names it; ``flush`` sends the records to the runner.
    ``context`` (fuzz: the action) prefixes the marks.  ``version`` 3: the logger
    is ``log_message`` (fmi3LogMessageCallback), the environment to give it ``environment``.
    """

    def __init__(self, channel, version=2):
        self.channel, self.version = channel, version
        self.context = ""
        self.messages = []
        self.records = []
        self._logger = fmi2CallbackLoggerTYPE(self._log)
        self._allocate = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._free = fmi2CallbackFreeMemoryTYPE(free)
        self.callbacks = self.make_callbacks()
        self.log_message = fmi3LogMessageCallback(self._log_message)
        self.environment = create_string_buffer(b"instance environment", 32)  # what the FMU passes back
        self.environments = []  # the instanceEnvironment of each FMI 3.0 message

    def make_callbacks(self, logger=True):
        callbacks = fmi2CallbackFunctions()
        if logger:
            callbacks.logger = self._logger
        callbacks.allocateMemory = self._allocate
        callbacks.freeMemory = self._free
        return callbacks

    def _log(self, environment, instance, status, category, message):
        self.messages.append((status, (category or b"").decode("utf-8", "replace"), text_of(message)))

    def _log_message(self, environment, status, category, message):
        self.messages.append((status, (category or b"").decode("utf-8", "replace"), text_of(message, 3)))
        self.environments.append(environment)

    def call(self, fmu, function, *args, expect=None, mentions=None, label=None):
        """Call ``function`` of ``fmu`` with ``args`` (ctypes values), record and judge it; its result."""
        name = label or (_instantiation_label(function, args) if function in INSTANTIATE else
                         f"{function}({', '.join(summary(a) for a in args[1:])})")
        self.channel.mark(f"{self.context}: {name}" if self.context else name)
        before = len(self.messages)
        result = fmu.functions[function](*args)
        messages = self.messages[before:]
        problem = judge(function, expect, result, messages, mentions)
        status = ("instance" if result else "NULL") if function in INSTANTIATE else \
            "void" if result is None else STATUS_NAMES[result] if 0 <= result < 6 else str(result)
        record = {"call": name, "fmu": fmu.label, "status": status, "logged": len(messages),
                  "expect": expect, "problem": problem}
        if messages:
            record["message"] = messages[0][2][:300]
        self.records.append(record)
        return result

    def check(self, condition, what):
        """A check of values (not of a status), recorded like a call."""
        record = {"call": f"check: {what}", "fmu": "", "status": "", "logged": 0, "expect": "check",
                  "problem": "" if condition else f"failed: {what}"}
        self.records.append(record)
        return condition

    def flush(self):
        """Send the records so far to the runner."""
        if self.records:
            self.channel.emit({"records": self.records})
            self.records = []


def _instantiation_label(function, args):
    if function == "fmi2Instantiate":
        return f"fmi2Instantiate({summary(args[0])}, type {args[1]}, guid {summary(args[2])}, " \
               f"resources {summary(args[3])})"
    return f"{function}({summary(args[0])}, token {summary(args[1])}, resources {summary(args[2])}, " \
           f"loggingOn {args[4]!r})"


# ---- ctypes arguments ---------------------------------------------------------------


def vrs(*references):
    return (c_uint * len(references))(*references)


def reals(*values):
    return (c_double * len(values))(*values)


def integers(*values):
    return (c_int * len(values))(*values)


def strings(*values):
    return (c_char_p * len(values))(*values)


def real_buffer(n):
    return (c_double * max(n, 1))()


def integer_buffer(n):
    return (c_int * max(n, 1))()


def string_buffer(n):
    return (c_char_p * max(n, 1))()


FMI3_CTYPES = {"Real": c_double, "Integer": c_int32, "Boolean": c_bool, "String": c_char_p, "Float32": c_float,
               "Int8": c_int8, "UInt8": c_uint8, "Int16": c_int16, "UInt16": c_uint16, "UInt32": c_uint32,
               "Int64": c_int64, "UInt64": c_uint64, "Clock": c_bool}
"""The C type of each fmi3Get/Set{type}'s values (by the type names the oracle uses; Binary apart)."""


def fmi3_array(type_name, values):
    """An FMI 3.0 values array of type_name holding values (bytes for Strings)."""
    return (FMI3_CTYPES[type_name] * max(len(values), 1))(*values)


def fmi3_setter_arguments(type_name, references, values, null=None, n_values=None):
    """The arguments after the instance of fmi3Set{type} (null: "vr" or "value" to pass that array as NULL;
    n_values: the nValues to pass if not the number of references).  Binary values (bytes) come with their
    valueSizes; fmi3SetClock takes no nValues."""
    if type_name == "Binary":
        data = [create_string_buffer(v, len(v)) for v in values]
        array = (POINTER(c_uint8) * max(len(data), 1))(*[cast(d, POINTER(c_uint8)) for d in data])
        array.keep = data  # the bytes live as long as the array
        extra = ((c_size_t * max(len(data), 1))(*[len(v) for v in values]),)
    else:
        array, extra = fmi3_array(type_name, values), ()
    return _typed_arguments(type_name, references, extra, array, null, n_values)


def fmi3_getter_arguments(type_name, references, null=None, n_values=None):
    """(the arguments after the instance of fmi3Get{type}, the values buffer they hold)."""
    n = max(len(references), 1)
    if type_name == "Binary":
        buffer, extra = (POINTER(c_uint8) * n)(), ((c_size_t * n)(),)
    else:
        buffer, extra = (FMI3_CTYPES[type_name] * n)(), ()
    return _typed_arguments(type_name, references, extra, buffer, null, n_values), buffer


def _typed_arguments(type_name, references, extra, values, null, n_values):
    arguments = (None if null == "vr" else vrs(*references), len(references)) + extra + \
        (None if null == "value" else values,)
    if type_name == "Clock":
        return arguments
    return arguments + (len(references) if n_values is None else n_values,)


def fmi3_instantiation_arguments(fmu, host, function, name, token, resources="fmu", logging=True, logger=True,
                            environment="host", event_mode_used=False, early_return=False, required=()):
    """The arguments of fmi3Instantiate{CoSimulation,ModelExchange,ScheduledExecution}: resources the FMU's
    resource path by default, environment the instanceEnvironment (by default the host's buffer), logger False
    for no logMessage callback; required: the requiredIntermediateVariables."""
    resources = fmu.resource_path.encode() if resources == "fmu" else resources
    environment = address_of(host.environment) if environment == "host" else environment
    log = host.log_message if logger else fmi3LogMessageCallback()  # a NULL callback
    common = (name, token, resources, False, logging)
    if function == "fmi3InstantiateCoSimulation":
        return common + (event_mode_used, early_return, vrs(*required) if required else None, len(required),
                         environment, log, fmi3IntermediateUpdateCallback())
    if function == "fmi3InstantiateModelExchange":
        return common + (environment, log)
    return common + (environment, log, fmi3ClockUpdateCallback(), fmi3LockPreemptionCallback(),
                     fmi3UnlockPreemptionCallback())


def byte_buffer(data):
    """A writable or readable fmi2Byte[] holding ``data`` (bytes) or of ``data`` (int) bytes."""
    return create_string_buffer(data, len(data)) if isinstance(data, bytes) else create_string_buffer(max(data, 1))


def serialized(fmu, buffer):
    """A byte_buffer as the serialization functions of the FMU's version take it (FMI 3.0's fmi3Byte is an
    unsigned char: a pointer to the same bytes)."""
    return buffer if buffer is None or fmu.version == 2 else cast(buffer, POINTER(c_uint8))


def address_of(buffer):
    """A pointer that is valid memory but no FMU state or instance of anyone's."""
    return cast(buffer, c_void_p).value


__all__ = ["CS", "ME", "OK", "WARNING", "DISCARD", "ERROR", "FATAL", "DO_STEP_STATUS", "PENDING_STATUS",
           "LAST_SUCCESSFUL_TIME", "TERMINATED", "Fmu", "Host", "Variable", "vrs", "reals", "integers", "strings",
           "real_buffer", "integer_buffer", "string_buffer", "byte_buffer", "serialized", "address_of", "byref",
           "c_void_p", "c_size_t", "c_int", "c_double", "c_char_p", "c_bool", "c_uint8", "POINTER", "fmi2EventInfo",
           "STATUS_NAMES", "INSTANTIATE", "FMI3_CTYPES", "fmi3_array", "fmi3_setter_arguments",
           "fmi3_getter_arguments", "fmi3_instantiation_arguments"]
