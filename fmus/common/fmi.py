"""FMI plumbing shared by every hoverfmu FMU (registration, validation, status).

An FMU model file declares its variables once, as a tuple of :class:`Var`, and
implements only the physics (:meth:`HoverSlave.step` and
:meth:`HoverSlave.update_outputs`).  This module turns that table into
pythonfmu registrations, checks every value that crosses the FMI boundary,
keeps the FMU state complete for ``fmi2Get/SetFMUstate`` and reports errors.

Error reporting
    A Python exception must never reach pythonfmu 0.7: its binary answers it
    with ``fmi2Fatal`` and releases the Python model, after which the
    ``fmi2FreeInstance`` that the FMI standard still allows would crash the
    importing process.  So every check here logs a one-line message with
    status ``fmi2Error`` and returns normally: a rejected ``fmi2SetReal``
    keeps the old value, a failed initialization or a non-finite state makes
    every following ``fmi2DoStep`` return ``fmi2Discard``, and the instance
    stays valid for ``fmi2Terminate``/``fmi2FreeInstance``.  The status
    shim that ``fmus.build`` links in front of pythonfmu's binary turns a call
    that logged an error into an ``fmi2Error`` return; without it the
    importer sees the logged error (with logging on) and the Discard.
"""

from copy import deepcopy
from math import isfinite
from typing import NamedTuple

from pythonfmu import (Boolean, Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability,
                       Integer, Real, String)
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Status

UNITS = {
    # name: exponents of the SI base units (FMI 2.0 BaseUnit attributes)
    "m": {"m": 1},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "m2": {"m": 2},
    "s": {"s": 1},
    "Hz": {"s": -1},
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "rad/s2": {"rad": 1, "s": -2},
    "1/rad": {"rad": -1},
    "m/rad2": {"m": 1, "rad": -2},
    "1/m": {"m": -1},
    "kg.m2": {"kg": 1, "m": 2},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N/s": {"kg": 1, "m": 1, "s": -3},
    "N.s": {"kg": 1, "m": 1, "s": -1},
    "m.s": {"m": 1, "s": 1},
}


class Var(NamedTuple):
    """One FMI variable: declared once, used for registration, docs and checks.

    ``causality`` is ``"parameter"``, ``"input"`` or ``"output"``; the Python
    type of ``start`` selects the FMI type (float: Real, bool: Boolean,
    int: Integer, str: String).  ``unit`` must be a key of :data:`UNITS` or None.
    """

    name: str
    causality: str
    start: object
    unit: str | None
    description: str


class FmuError(Exception):
    """A model error: logged as fmi2Error by :class:`HoverSlave`, never passed to pythonfmu."""


_FMI_TYPES = {bool: Boolean, int: Integer, float: Real, str: String}
_CAUSALITY = {"parameter": Fmi2Causality.parameter, "input": Fmi2Causality.input,
              "output": Fmi2Causality.output}


def _register(slave, var):
    kind = _FMI_TYPES[type(var.start)]
    if var.causality == "parameter":
        extra = dict(variability=Fmi2Variability.fixed, initial=Fmi2Initial.exact)
    else:
        extra = dict(variability=Fmi2Variability.continuous if kind is Real else Fmi2Variability.discrete)
    slave.register_variable(kind(var.name, causality=_CAUSALITY[var.causality],
                                 description=var.description, **extra))


class HoverSlave(Fmi2Slave):
    """Base class of the hoverfmu FMUs.

    Subclasses set :attr:`VARIABLES`, list their internal (non-FMI) state
    attributes in :attr:`INTERNAL_STATE`, and implement :meth:`validate`,
    :meth:`initialize`, :meth:`step`, :meth:`update_outputs` and
    :meth:`state_values`.
    """

    VARIABLES: tuple = ()
    INTERNAL_STATE: tuple = ()
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=2e-3)
    author = "hoverfmu"
    license = "MIT"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.description = (self.__class__.__doc__ or "").strip().splitlines()[0]
        self._names = {}
        for var in self.VARIABLES:
            setattr(self, var.name, var.start)
            _register(self, var)
        for vr, var in self.vars.items():
            self._names[vr] = var.name
        for name in self.INTERNAL_STATE:
            setattr(self, name, None)  # set by initialize(); None keeps an early state save valid
        self.time = 0.0
        self.initialized = False
        self.error = ""  # set once the instance can no longer step

    # --- checks -----------------------------------------------------------
    def fail(self, message):
        """Abort the current call: :meth:`_report` logs ``message`` as an error."""
        raise FmuError(message)

    def require(self, condition, message):
        if not condition:
            self.fail(message)

    def require_finite(self, **values):
        for name, value in values.items():
            if not isfinite(value):
                self.fail(f"{name} = {value!r} is not finite")

    def _report(self, error):
        # pythonfmu hands the text to the importer's logger as a printf format: no '%'
        message = f"{self.modelName} '{self.instance_name}': {error}".replace("%", " percent")
        self.log(message, Fmi2Status.error)
        return message

    def set_real(self, vrs, values):
        try:
            for vr, value in zip(vrs, values):
                self.require(isfinite(value), f"{self._names.get(vr, vr)} = {value!r} is not finite")
        except FmuError as error:
            self._report(error)  # the old values stay
            return
        super().set_real(vrs, values)
        if self.initialized:
            self._guarded(self.update_outputs)

    def _guarded(self, function, *args):
        """Run a model function; on any error log it, stop the instance and return False."""
        try:
            function(*args)
            return True
        except FmuError as error:
            self.error = self._report(error)
        except Exception as error:  # a model bug must not reach pythonfmu either
            self.error = self._report(f"{type(error).__name__}: {error} at t = {self.time:.9g} s")
        return False

    # --- FMI life cycle ---------------------------------------------------
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self.time = float(start_time)

    def exit_initialization_mode(self):
        if self._guarded(self._initialize_checked):
            self.initialized = True
            self._guarded(self.update_outputs)

    def _initialize_checked(self):
        for var in self.VARIABLES:
            value = getattr(self, var.name)
            if isinstance(value, float):
                self.require_finite(**{var.name: value})
        self.validate()
        self.initialize()

    def do_step(self, current_time, step_size):
        if self.error or not self.initialized:
            self.log(self.error or f"{self.modelName} '{self.instance_name}': not initialized",
                     Fmi2Status.error)
            return False
        return self._guarded(self._step_checked, current_time, step_size)

    def _step_checked(self, current_time, step_size):
        self.require(isfinite(step_size) and step_size > 0.0,
                     f"communication step {step_size!r} must be finite and > 0")
        self.step(current_time, step_size)
        self.time = current_time + step_size
        if not all(isfinite(v) for v in self.state_values()):
            self.fail(f"state became non-finite at t = {self.time:.9g} s")
        self.update_outputs()

    # --- FMU state (fmi2Get/SetFMUstate, serialization) -------------------
    # Internal state must be plain data (numbers, strings, None, lists):
    # pythonfmu serializes the state as JSON.  It is copied both ways, so a
    # saved state is never changed by stepping on, and can be restored twice.
    def _get_fmu_state(self):
        state = super()._get_fmu_state()
        for name in ("time", "initialized", "error") + self.INTERNAL_STATE:
            state[name] = deepcopy(getattr(self, name))
        return state

    def _set_fmu_state(self, state):
        super()._set_fmu_state(deepcopy(state))
        self.restored()

    # --- to be implemented by each model ----------------------------------
    def validate(self):
        """Check the parameters; call :meth:`fail` on an invalid one."""

    def initialize(self):
        """Set the internal state from the parameters (end of initialization)."""

    def step(self, t, h):
        raise NotImplementedError

    def update_outputs(self):
        """Recompute the outputs from state and inputs (called after each change)."""

    def state_values(self):
        """The continuous state, checked for finiteness after every step."""
        return ()

    def restored(self):
        """Rebuild anything derived from the internal state after fmi2SetFMUstate."""
