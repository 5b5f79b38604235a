"""One co-simulation FMU instance, FMI 2.0 or FMI 3.0, driven through fmpy with prepared calls.

:class:`FmuSlave` reads the model description and drives the FMU with fmpy's
``FMU2Slave`` or ``FMU3Slave`` as its ``fmiVersion`` says, behind one
interface: instantiate with parameters, set values of any type, step, close.
What differs between the versions is in one call table per version
(hoverfmu.cosim.master.fmi_calls), picked once.  fmpy's ``getReal``/``setReal``
build ctypes arrays on every call; the master's loop prepares each call once
instead (:meth:`FmuSlave.prepared_exchange`, :meth:`FmuSlave.prepared_step`):
every argument is a ctypes object made once, so a call converts nothing, and
each status is checked here.

A failed call raises :class:`~hoverfmu.cosim.master.fmi_calls.FmuCallError`,
which says whether the failure is a divergence of the model (``diverged``): a
value read that is not finite, or one of hoverfmu's FMUs reporting that its
state or an output became non-finite (FMI 2.0: an error status and a
"non-finite" message; FMI 3.0: ``fmi3Discard`` with ``terminateSimulation``).
Any other error is a failure.  A step that ends short of a plain full step
without an error (the FMU asks to end the simulation, discards the step,
returns early or needs Event Mode) raises
:class:`~hoverfmu.cosim.master.fmi_calls.StepInterrupted`, which
hoverfmu.cosim.master.step_recovery completes.
"""

import ctypes
import numbers
import os
from math import isfinite

from fmpy import platform, platform_tuple
from fmpy.fmi2 import fmi2ValueReference

from hoverfmu.cosim.master import fmi_types, fmu_files
from hoverfmu.cosim.master.fmi_calls import CALLS, NON_FINITE, FmuCallError, logger
from hoverfmu.cosim.master.fmi_types import ERROR, FATAL, WARNING, Conversion
from hoverfmu.cosim.master.system import InvalidSystemError


def fmi_version(description, path):
    """2 or 3 from a model description; an FMU the master cannot co-simulate is an InvalidSystemError."""
    version = description.fmiVersion or ""
    fmi = 2 if version == "2.0" else 3 if version.startswith("3.") else None
    if fmi is None:
        raise InvalidSystemError(f"{path}: FMI {version} is not supported; the master runs FMI 2.0 and 3.0 FMUs")
    if description.coSimulation is None:
        raise InvalidSystemError(f"{path}: {description.modelName} offers Model Exchange only; the master "
                                 "co-simulates (it needs an FMU with Co-Simulation)")
    return fmi


def _needed_at_run_time(name):
    """The members of an FMU an instance can use: its description, this platform's binaries (FMI 2.0
    and 3.0 name their folders differently) and its resources; sources, documentation and other
    platforms' binaries stay in the archive."""
    return name == "modelDescription.xml" or name.startswith(
        (f"binaries/{platform}/", f"binaries/{platform_tuple}/", "resources/"))


_GROUPED = frozenset(fmi_types.EXCHANGED)
"""The types whose parameters :meth:`FmuSlave.set_parameters` sets in one call per type (all it can set)."""


def _short(value):
    return f"{value:.17g}" if isinstance(value, float) else str(value)


class FmuSlave:
    """A co-simulation FMU instance (FMI 2.0 or 3.0): load, parameterise, step, free.

    Parameters
    ----------
    path : str or Path
        The .fmu file.
    instance_name : str
        Name used in messages and given to the FMU.
    description : fmpy ModelDescription, optional
        The FMU's model description when already read.
    """

    CALL_TABLES = CALLS
    """{FMI version: call table} of the interface this class runs (Co-Simulation)."""
    version_of = staticmethod(fmi_version)
    """The FMI version of a model description, refusing an FMU without this class's interface."""

    def __init__(self, path, instance_name, description=None):
        self.path = str(path)
        self.name = instance_name
        self.messages = []
        self.errors = []  # messages logged with status Error or Fatal
        self.logged_errors = ctypes.c_int(0)  # their number, for the compiled loop
        self.description = description or fmu_files.model_description(self.path)
        self.fmi = self.version_of(self.description, self.path)
        self.variables = {v.name: v for v in self.description.modelVariables}
        self.from_hoverfmu = (self.description.generationTool or "").startswith("hoverfmu")
        self.calls = self.CALL_TABLES[self.fmi](self, logger(self.messages, self.errors, self.logged_errors))
        self._unzip_dir, self._file_key = fmu_files.unpacked(self.path, _needed_at_run_time,
                                                             f"hoverfmu_{instance_name}_")
        try:
            self.fmu = self.calls.load(self.description, self._unzip_dir, instance_name)
        except Exception as error:
            fmu_files.give_back(self._file_key, self._unzip_dir, None)
            raise FmuCallError(instance_name, "loading the FMU's binary", ERROR, [str(error)]) from None
        self._library_path = self.fmu.dll._name
        self._raw = self.fmu._functions
        self._library = None
        self.component = None  # the instance's fmi2Component / fmi3Instance
        self._initialized = False
        self.fatal = False  # the FMU answered Fatal: call nothing more (see close)
        self._state = ctypes.c_void_p()  # the FMU state saved last (fmi2GetFMUstate / fmi3GetFMUState), or NULL
        self._do_step = None  # DoStep for steps off the prepared grid (step_from), once needed

    # --- checked calls ------------------------------------------------------
    def check(self, function, status):
        """Raise on Discard/Error/Fatal, or on an error logged during the call."""
        if status == FATAL:
            self.fatal = True
        if status > WARNING or self.errors:
            reasons = self.errors or self.messages
            diverged = self.from_hoverfmu and bool(reasons) and bool(NON_FINITE.search(reasons[-1]))
            raise FmuCallError(self.name, function, status, reasons, diverged=diverged)

    def variable(self, name):
        try:
            return self.variables[name]
        except KeyError:
            raise KeyError(f"{self.name} has no variable {name!r}") from None

    def type_of(self, name):
        """The master's name of a variable's type: Float64, Int32, Boolean, String, ... (module fmi_types)."""
        return fmi_types.type_name(self.variable(name), self.fmi)

    # --- life cycle -----------------------------------------------------------
    def instantiate(self, parameters, start_time, stop_time):
        """Instantiate, set ``parameters`` {name: value} and initialize."""
        del self.messages[:], self.errors[:]  # a new instance's; in place: the logger and the calls hold them
        self.logged_errors.value = 0
        try:
            self.calls.instantiate(self.fmu)
        except Exception:
            raise FmuCallError(self.name, self.calls.instantiate_function, ERROR, self.messages) from None
        self.component = self.fmu.component
        self.calls.enter_initialization(self.guarded, self.fmu, start_time, stop_time)
        self.set_parameters(parameters)
        self.guarded(f"{self.calls.prefix}ExitInitializationMode", self.fmu.exitInitializationMode)
        self._initialized = True
        self.calls.after_initialization(self.guarded, self.fmu)

    def guarded(self, function, call, *args, **kwargs):
        """``call(*args, **kwargs)`` (one of fmpy's methods) with its failure or a logged error an FmuCallError."""
        try:
            result = call(*args, **kwargs)
        except Exception as error:
            status = getattr(error, "status", ERROR)
            self.fatal = self.fatal or status == FATAL
            raise FmuCallError(self.name, function, status, self.errors or self.messages) from None
        if self.errors:
            raise FmuCallError(self.name, function, 0, self.errors)
        return result

    def set_value(self, name, value):
        """Set one variable of any type by name, through fmpy (during initialization: a parameter)."""
        type_ = self.type_of(name)
        function = fmi_types.function_name("set", type_, self.fmi)
        setter = getattr(self.fmu, "set" + function[len("fmi2Set"):])
        cast = (float if fmi_types.is_float(type_) else bool if type_ == "Boolean" else str if type_ == "String"
                else bytes.fromhex if type_ == "Binary" else int)
        self.guarded(f"{function}({name})", setter, [self.variable(name).valueReference], [cast(value)])

    def set_parameters(self, parameters):
        """Set ``parameters`` {name: value} (during initialization): the scalar values of one type in one call, as
        fmpy's setter of the type takes them (a call per parameter was most of an instantiation from a pool),
        anything else by :meth:`set_value`.  An FMU rejects a value as it would alone (hoverfmu's name it)."""
        groups = {}  # type -> [(name, value)]
        for name, value in parameters.items():
            type_ = self.type_of(name)
            if type_ in _GROUPED and isinstance(value, (float, int, str, numbers.Number)):  # Number: abc, slower
                groups.setdefault(type_, []).append((name, value))
            else:
                self.set_value(name, value)
        for type_, named in groups.items():
            function = fmi_types.function_name("set", type_, self.fmi)
            setter = getattr(self.fmu, "set" + function[len("fmi2Set"):])
            cast = float if fmi_types.is_float(type_) else bool if type_ == "Boolean" else str if type_ == "String" \
                else int
            names = [name for name, _ in named]
            self.guarded(f"{function}({', '.join(names)})", setter, [self.variable(n).valueReference for n in names],
                         [cast(value) for _, value in named])

    def _references(self, names):
        return (fmi2ValueReference * len(names))(*(self.variable(n).valueReference for n in names))

    def value_count(self, names):
        """How many values the variables ``names`` hold: one for a scalar, every element of an FMI 3.0 array."""
        return sum(fmi_types.size(self.variable(name)) for name in names)

    def element_names(self, names):
        """The names of the values the variables ``names`` hold, in order: 'x', 'y[1]', 'y[2]', ..."""
        return [element for name in names for element in fmi_types.element_names(name, fmi_types.shape(
            self.variable(name)))]

    # --- the master's loop: calls whose arguments are made once ------------------------
    def _prepared_library(self):
        """The FMU's library as a second ctypes handle, for functions the master prepares itself.

        fmpy's function objects keep their argtypes, so fmpy's own calls still work; these
        have none and take only ctypes objects, which ctypes passes without converting.  They
        hold the GIL during the call (ctypes.PyDLL), which saves its release and re-acquisition
        (about a tenth of a short call), except for an FMU that runs Python inside (pythonfmu's
        resources/slavemodule.txt): that one is called as fmpy calls it, GIL released, so a
        Python error its code leaves pending cannot surface in the master.
        """
        if self._library is None:
            runs_python = os.path.isfile(os.path.join(self._unzip_dir, "resources", "slavemodule.txt"))
            loader = ctypes.CDLL if runs_python else ctypes.PyDLL
            self._library = loader(self.fmu.dll._name, handle=self.fmu.dll._handle)
        return self._library

    def _prepared_function(self, name):
        function = self._prepared_library()[name]  # indexing makes a new function object
        function.restype = ctypes.c_int
        function.argtypes = None
        return function

    def prepared_call(self, name):
        """The FMU's function ``name`` taking ctypes objects only (AttributeError when it does not export it)."""
        return self._prepared_function(name)

    def checks_finite(self, type_):
        """Whether values of ``type_`` read from this FMU are checked for being finite: Float values of an
        FMU not from hoverfmu (hoverfmu's FMUs answer a non-finite output with an error themselves)."""
        return fmi_types.is_float(type_) and not self.from_hoverfmu

    def unusable_value(self, function, name, value):
        """The FmuCallError of a value read that the master cannot use: not finite (a divergence), or an
        integer beyond 2^53 that the row of doubles cannot hold exactly (a failure)."""
        if isinstance(value, float):
            return FmuCallError(self.name, function, 0, [f"{name} = {_short(value)} is not finite"],
                                outcome="read a value", diverged=True)
        return FmuCallError(self.name, function, 0, [
            f"{name} = {value} is beyond 2^53 in magnitude: the master's row of doubles cannot hold it exactly"],
            outcome="read a value")

    def prepared_exchange(self, direction, names, type_, row, offset, gather=None):
        """A function that gets (``direction`` "get") or sets ("set") the variables ``names``, all of
        the numeric type ``type_``, with their values in ``row[offset:offset + n]`` (the ctypes double
        array of the algorithm; n = :meth:`value_count`, an array's elements side by side), and checks
        the status.  Valid until :meth:`close`.

        Float64 values are read and written in the row itself; other types through a buffer of their
        C type, converted to and from the row (integers exactly; Booleans as 0.0 and 1.0).  A set with
        ``gather`` (row indices) first copies ``row[gather[i]]`` to ``row[offset + i]``.  A get checks
        what it read: a non-finite Float of an FMU not from hoverfmu, an Int64 or UInt64 beyond 2^53
        (:meth:`unusable_value`).  The function's ``plan`` is what the compiled loop needs; a call of
        arrays has none (the compiled loop passes as many values as variables).
        """
        rep = fmi_types.representation(type_, self.fmi)
        function = fmi_types.function_name(direction, type_, self.fmi)
        call = self._prepared_function(function)
        n = self.value_count(names)  # the values: more than the variables when there are arrays
        end = offset + n
        labels = self.element_names(names) if n != len(names) else names
        component, vrs = ctypes.c_void_p(self.component), self._references(names)
        buffer = None if rep.code == Conversion.F64 else (rep.ctype * n)()
        values = ctypes.byref(row, offset * 8) if buffer is None else ctypes.byref(buffer)
        arguments = self.calls.value_arguments(component, ctypes.byref(vrs), len(names), values, n)
        check, errors = self.check, self.errors
        finite = self.checks_finite(type_)
        exact = rep.code in (Conversion.I64, Conversion.U64)
        limit = fmi_types.EXACT_INTEGER_LIMIT

        def reject(i):
            value = row[offset + i] if buffer is None else buffer[i]
            raise self.unusable_value(function, labels[i], float(value) if finite else value)

        def reject_first(values, usable):
            reject(next(i for i, v in enumerate(values) if not usable(v)))

        warning = WARNING  # a closure's cell: read as fast as a literal

        def checked_call():
            status = call(*arguments)
            if status > warning or errors:
                check(function, status)

        if buffer is None and gather is None and (direction == "set" or not finite):  # Float64 in the row: fast
            exchange = self.calls.plain_exchange(call, arguments, errors, check, function)
        elif direction == "get":
            boolean = rep.code == Conversion.BOOL_INT  # an fmi2Boolean is any int: 0.0 or 1.0 in the row
            in_range = lambda v: -limit <= v <= limit  # noqa: E731

            def exchange():
                checked_call()
                if buffer is not None:
                    values = buffer[:]
                    if exact and (max(values) > limit or min(values) < -limit):
                        reject_first(values, in_range)
                    row[offset:end] = [1.0 if v else 0.0 for v in values] if boolean else values
                if finite:
                    values = row[offset:end]
                    if not all(map(isfinite, values)):
                        reject_first(values, isfinite)
        else:
            cast = None if buffer is None or fmi_types.is_float(type_) else bool if type_ == "Boolean" else int
            sources = list(gather) if gather is not None else None

            def exchange():
                if sources is not None:
                    row[offset:end] = [row[source] for source in sources]
                if buffer is not None:
                    buffer[:] = row[offset:end] if cast is None else list(map(cast, row[offset:end]))
                checked_call()
        exchange.keep = (vrs, buffer)
        exchange.fail = lambda status: check(function, status)
        exchange.reject = reject
        if n != len(names):  # arrays: the compiled loop passes nValues = nvr, so these run in Python
            return exchange
        # for the compiled loop (hoverfmu.cosim.master.compiled): the call's raw arguments and its outcomes
        segment = ctypes.addressof(row) + offset * 8
        exchange.plan = dict(function=ctypes.cast(call, ctypes.c_void_p).value, component=self.component,
                             vr=ctypes.addressof(vrs), n=n,
                             values=segment if buffer is None else ctypes.addressof(buffer), row=segment,
                             gather=None if gather is None else tuple(gather), fmi=self.fmi,
                             set=direction == "set", type=rep.code, check_finite=finite,
                             logged_errors=ctypes.addressof(self.logged_errors))
        return exchange

    def prepared_derivatives(self, direction, names, orders, values):
        """A function that gets (``direction`` "get": fmi2GetRealOutputDerivatives, fmi3GetOutputDerivatives) the
        ``orders``-th time derivatives of the Float outputs ``names`` into the ctypes double array ``values``, or
        sets ("set": fmi2SetRealInputDerivatives) those of the inputs ``names`` from it, and checks the status.
        Its ``plan`` is what the compiled loop needs, its ``fail(status)`` raises what a failed call means."""
        function = (f"{self.calls.prefix}GetRealOutputDerivatives" if self.fmi == 2 else "fmi3GetOutputDerivatives") \
            if direction == "get" else "fmi2SetRealInputDerivatives"
        call = self._prepared_function(function)
        n = len(names)
        vrs, order = self._references(names), (ctypes.c_int * n)(*orders)
        arguments = (ctypes.c_void_p(self.component), ctypes.byref(vrs), ctypes.c_size_t(n), ctypes.byref(order),
                     ctypes.byref(values)) + ((ctypes.c_size_t(n),) if direction == "get" and self.fmi == 3 else ())
        check, errors, warning = self.check, self.errors, WARNING

        def derivatives():
            status = call(*arguments)
            if status > warning or errors:
                check(function, status)
        derivatives.keep = (vrs, order, values)
        derivatives.fail = lambda status: check(function, status)
        derivatives.plan = dict(function=ctypes.cast(call, ctypes.c_void_p).value, component=self.component,
                                vr=ctypes.addressof(vrs), n=n, order=ctypes.addressof(order),
                                values=ctypes.addressof(values), fmi=self.fmi if direction == "get" else 2,
                                logged_errors=ctypes.addressof(self.logged_errors))
        return derivatives

    def prepared_text_exchange(self, direction, names, texts, offset, gather=None):
        """:meth:`prepared_exchange` for String or Binary variables (all of one type), their values in the
        Python list ``texts`` (``str``; ``bytes`` for a Binary).  The compiled loop does not run these: the
        function has no ``plan``."""
        binary = self.type_of(names[0]) == "Binary"
        function = fmi_types.function_name(direction, "Binary" if binary else "String", self.fmi)
        call = self._prepared_function(function)
        n = self.value_count(names)
        references = ctypes.byref(self._references(names))
        component = ctypes.c_void_p(self.component)
        if binary:  # fmi3Get/SetBinary(c, vr, nvr, valueSizes, values, nValues)
            buffer, sizes = (ctypes.c_void_p * n)(), (ctypes.c_size_t * n)()
            arguments = (component, references, ctypes.c_size_t(len(names)), sizes, buffer, ctypes.c_size_t(n))
        else:
            buffer, sizes = (ctypes.c_char_p * n)(), None
            arguments = self.calls.value_arguments(component, references, len(names), buffer, n)
        check, errors, warning = self.check, self.errors, WARNING
        sources = list(gather) if gather is not None else None
        held = []  # the bytes a set points the FMU at, alive until the next set

        def put():
            if sources is not None:
                for i, source in enumerate(sources):
                    texts[offset + i] = texts[source]
            if binary:
                held[:] = [bytes(texts[offset + i]) for i in range(n)]
                sizes[:] = [len(value) for value in held]
                buffer[:] = [ctypes.cast(ctypes.c_char_p(value), ctypes.c_void_p).value for value in held]
            else:
                buffer[:] = [texts[offset + i].encode("utf-8") for i in range(n)]

        def take():  # copied now: the FMU's values are valid until its next call
            if binary:
                texts[offset:offset + n] = [ctypes.string_at(pointer, size) if pointer else b""
                                            for pointer, size in zip(buffer, sizes)]
            else:
                texts[offset:offset + n] = [(v or b"").decode("utf-8", "replace") for v in buffer]

        def exchange():
            if direction == "set":
                put()
            status = call(*arguments)
            if status > warning or errors:
                check(function, status)
            if direction == "get":
                take()
        exchange.keep = (arguments, held)
        return exchange

    def prepared_step(self, start_time, step):
        """A function that calls fmi2DoStep or fmi3DoStep from ``start_time.value`` (a ctypes double the
        caller sets) over ``step`` seconds and checks the status (FMI 3.0: and terminateSimulation and
        earlyReturn).  Its ``plan`` is what the compiled loop needs, its ``fail(status, terminate, early,
        last, t)`` raises what the compiled loop's failed step means.  Valid until :meth:`close`.
        """
        return self.calls.prepared_step(self._prepared_function(f"{self.calls.prefix}DoStep"), start_time, step)

    # --- what a step that did not simply complete needs (hoverfmu.cosim.master.step_recovery) -------------
    @property
    def can_roll_back(self):
        """Whether the FMU can get and set its state (canGetAndSetFMUstate): a discarded step can be retried."""
        return bool(self.description.coSimulation.canGetAndSetFMUstate)

    @property
    def variable_step(self):
        """Whether the FMU takes steps of other lengths than the first (canHandleVariableCommunicationStepSize)."""
        return bool(self.description.coSimulation.canHandleVariableCommunicationStepSize)

    def step_from(self, t, h, no_set_prior=True):
        """One step from ``t`` over ``h`` s outside the prepared grid; raises as the prepared step does."""
        if self._do_step is None:
            self._do_step = self._prepared_function(f"{self.calls.prefix}DoStep")
        self.calls.step_from(self._do_step, t, h, no_set_prior)

    def handle_events(self):
        """FMI 3.0 Event Mode after a step that asked for it; True when the FMU asks to end the simulation."""
        return self.calls.handle_events(self.guarded, self.fmu)

    def _state_function(self, verb):
        return f"{self.calls.prefix}{verb}FMU{'state' if self.fmi == 2 else 'State'}"

    def prepared_save_state(self):
        """A function that saves the FMU state into the slave (fmi2GetFMUstate / fmi3GetFMUState, the same
        memory each time after the first), checked; its ``plan`` is what the compiled loop needs."""
        function = self._state_function("Get")
        call = self._prepared_function(function)
        component, state, errors, check, warning = ctypes.c_void_p(self.component), ctypes.byref(self._state), \
            self.errors, self.check, WARNING

        def save_state():
            status = call(component, state)
            if status > warning or errors:
                check(function, status)
        save_state.plan = dict(function=ctypes.cast(call, ctypes.c_void_p).value,
                               state=ctypes.addressof(self._state))
        save_state.fail = lambda status: check(function, status)
        return save_state

    def restore_state(self):
        """Set the FMU state saved last (fmi2SetFMUstate / fmi3SetFMUState)."""
        function = self._state_function("Set")
        self.check(function, self._prepared_function(function)(ctypes.c_void_p(self.component), self._state))

    @property
    def reusable(self):
        """True unless the FMU answered a Fatal status: then it must not be called again (see :meth:`close`)."""
        return not self.fatal

    def free_instance(self):
        """Terminate (when initialized) and free the instance, keeping the library loaded and the FMU
        extracted, so that :meth:`instantiate` can make a new instance (a run without reloading the
        FMU).  Nothing is called after a Fatal status (see :meth:`close`)."""
        prefix = self.calls.prefix
        if self.fatal:
            self.component = None
            self.fmu = None
        if self.component is not None:
            try:
                if self._state.value:
                    self._prepared_function(self._state_function("Free"))(ctypes.c_void_p(self.component),
                                                                          ctypes.byref(self._state))
                if self._initialized and not self.errors:
                    self._raw[f"{prefix}Terminate"](self.component)
            finally:
                self._raw[f"{prefix}FreeInstance"](self.component)
                self.component = None
        self._state.value = None
        self._initialized = False

    def close(self):
        """Terminate (when initialized) and free the instance and the library; safe to call twice.

        After a Fatal status nothing is called: pythonfmu 0.7 has already released
        the Python model then, and freeing it again would crash this process.
        """
        self.free_instance()
        if self.fmu is not None:
            try:
                self.fmu.freeLibrary()
            except Exception:
                pass
            self.fmu = None
        if self._unzip_dir is not None:  # kept for the next slave of the file once the library is unloaded
            fmu_files.give_back(self._file_key, self._unzip_dir, self._library_path)
            self._unzip_dir = None
