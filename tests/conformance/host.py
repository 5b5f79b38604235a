"""The FMUs under test and the recording host.

``Fmu`` is one FMU, extracted once and its binary loaded in the runner before
any child is forked.  Its ``functions`` are the raw ctypes functions of
``fmpy.fmi2.FMU2Slave`` and ``FMU2Model`` (fmpy's own argument types, no
status check), so a case can pass anything, NULL included.

``Host`` is the importer in a child: callbacks with its own logger, and
``call`` records per call the status, the messages logged during it, and
whether that is what the case expected (``EXPECTATIONS``).
"""

import zipfile
from ctypes import POINTER, byref, c_char_p, c_double, c_int, c_size_t, c_uint, c_void_p, cast, create_string_buffer
from dataclasses import dataclass
from pathlib import Path

from fmpy import calloc, free, read_model_description
from fmpy.fmi2 import (FMU2Model, FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2EventInfo)

from hoverfmu.fmus.models import model_class

OK, WARNING, DISCARD, ERROR, FATAL, PENDING = range(6)
STATUS_NAMES = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")
ME, CS = 0, 1
DO_STEP_STATUS, PENDING_STATUS, LAST_SUCCESSFUL_TIME, TERMINATED = range(4)

EXPECTATIONS = {
    # expectation: (what it means, the test of (status or pointer, messages of the call))
    "ok": "status fmi2OK",
    "allowed": "status fmi2OK or fmi2Warning (an allowed call with valid arguments)",
    "warning": "status fmi2Warning and a message",
    "discard": "status fmi2Discard and a one-line message naming the call",
    "refused": "status fmi2Error and a one-line error message naming the call (state or argument refused)",
    "error": "status fmi2Error and a one-line error message (the model could not complete the call)",
    "silent-error": "status fmi2Error without a message (no live instance to log through)",
    "instance": "fmi2Instantiate returns an instance",
    "null": "fmi2Instantiate returns NULL and logs a one-line error message naming fmi2Instantiate",
    "silent-null": "fmi2Instantiate returns NULL (no logger to say why)",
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
        self.guid = description.guid
        self.model_exchange = description.modelExchange is not None
        declared = {v.name: v for v in model_class(name).VARIABLES}
        self.variables = [Variable(v.valueReference, v.name, v.type, v.causality,
                                   declared[v.name].start if v.name in declared else None,
                                   declared[v.name].check if v.name in declared else None)
                          for v in description.modelVariables]
        assert [v.vr for v in self.variables] == list(range(len(self.variables)))
        by_name = {v.name: v.valueReference for v in description.modelVariables}
        self.derivatives = [d.variable.valueReference for d in description.derivatives]
        self.states = [by_name[d.variable.name[len("der("):-1]] for d in description.derivatives]
        identifier = description.coSimulation.modelIdentifier
        self.loaded = [cls(guid=self.guid, modelIdentifier=identifier, unzipDirectory=str(folder))
                       for cls in (FMU2Model, FMU2Slave)]
        self.functions = {name: f for fmu in self.loaded for name, f in fmu._functions.items()}
        self.resources = folder / "resources"
        self.resource_uri = self.resources.as_uri()

    @property
    def label(self):
        return f"{self.kind}/{self.name}"

    def vr(self, name):
        return next(v.vr for v in self.variables if v.name == name)

    def variable(self, name):
        return self.variables[self.vr(name)]

    def of(self, causality, type_=None):
        return [v for v in self.variables if v.causality == causality and (type_ is None or v.type == type_)]


def text_of(message):
    """A message as the logger got it: the front passes its text as a printf format, '%' doubled."""
    return (message or b"").decode("utf-8", "replace").replace("%%", "%")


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
    if function == "fmi2Instantiate":
        got = "instance" if result else "NULL"
        if expect == "instance":
            return "" if result else "fmi2Instantiate returned NULL"
        if result:
            return f"expected {expect}, got an instance"
        if expect == "silent-null":
            return "" if not messages else f"expected no message, got {messages[0][2]!r}"
        return _message_problem(messages, ERROR, "fmi2Instantiate", mentions)
    got = STATUS_NAMES[result] if 0 <= result < len(STATUS_NAMES) else f"status {result}"
    wanted = {"ok": (OK,), "allowed": (OK, WARNING), "warning": (WARNING,), "discard": (DISCARD,),
              "refused": (ERROR,), "error": (ERROR,), "silent-error": (ERROR,)}[expect]
    if result not in wanted:
        said = f" ({messages[0][2][:300]})" if messages else ""
        return f"expected {expect}, got {got}{said}"
    if expect == "silent-error":
        return "" if not messages else f"expected no message, got {messages[0][2]!r}"
    if expect in ("warning", "discard"):
        return _message_problem(messages, result, function, mentions)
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
    ``context`` (fuzz: the action) prefixes the marks.
    """

    def __init__(self, channel):
        self.channel = channel
        self.context = ""
        self.messages = []
        self.records = []
        self._logger = fmi2CallbackLoggerTYPE(self._log)
        self._allocate = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._free = fmi2CallbackFreeMemoryTYPE(free)
        self.callbacks = self.make_callbacks()

    def make_callbacks(self, logger=True):
        callbacks = fmi2CallbackFunctions()
        if logger:
            callbacks.logger = self._logger
        callbacks.allocateMemory = self._allocate
        callbacks.freeMemory = self._free
        return callbacks

    def _log(self, environment, instance, status, category, message):
        self.messages.append((status, (category or b"").decode("utf-8", "replace"), text_of(message)))

    def call(self, fmu, function, *args, expect=None, mentions=None, label=None):
        """Call ``function`` of ``fmu`` with ``args`` (ctypes values), record and judge it; its result."""
        name = label or f"{function}({', '.join(summary(a) for a in args[1:] if function != 'fmi2Instantiate')})"
        if function == "fmi2Instantiate":
            name = label or f"fmi2Instantiate({summary(args[0])}, type {args[1]}, guid {summary(args[2])}, " \
                            f"resources {summary(args[3])})"
        self.channel.mark(f"{self.context}: {name}" if self.context else name)
        before = len(self.messages)
        result = fmu.functions[function](*args)
        messages = self.messages[before:]
        problem = judge(function, expect, result, messages, mentions)
        status = ("instance" if result else "NULL") if function == "fmi2Instantiate" else \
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


def byte_buffer(data):
    """A writable or readable fmi2Byte[] holding ``data`` (bytes) or of ``data`` (int) bytes."""
    return create_string_buffer(data, len(data)) if isinstance(data, bytes) else create_string_buffer(max(data, 1))


def address_of(buffer):
    """A pointer that is valid memory but no FMU state or instance of anyone's."""
    return cast(buffer, c_void_p).value


__all__ = ["CS", "ME", "OK", "WARNING", "DISCARD", "ERROR", "FATAL", "DO_STEP_STATUS", "PENDING_STATUS",
           "LAST_SUCCESSFUL_TIME", "TERMINATED", "Fmu", "Host", "Variable", "vrs", "reals", "integers", "strings",
           "real_buffer", "integer_buffer", "string_buffer", "byte_buffer", "address_of", "byref", "c_void_p",
           "c_size_t", "c_int", "c_double", "c_char_p", "POINTER", "fmi2EventInfo", "STATUS_NAMES"]
