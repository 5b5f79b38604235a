"""The variable table of an FMU, declared once per model and read by everything else.

Each model file declares ``VARIABLES``, a tuple of :class:`Var`.  From it come
the pythonfmu registrations (``fmus/common/fmi.py``), both kinds' model
descriptions (``fmus/description.py``), the C table the native FMUs and the
FMI front are compiled with (``fmus/interface_c.py``), the readmes' variable
tables (``fmus/docs.py``) and the scenario layer's parameter checks.  The value
checks here have twins in C (``fmus/c/front_checks.c``) that must say the same thing;
``tests/test_interface.py`` holds the two to the same messages.

Pure Python (``math`` only): FMUs carry this file.
"""

from math import isfinite
from typing import NamedTuple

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
    "rad/s3": {"rad": 1, "s": -3},
    "1/rad": {"rad": -1},
    "m/rad2": {"m": 1, "rad": -2},
    "1/m": {"m": -1},
    "1/m2": {"m": -2},
    "kg": {"kg": 1},
    "kg.m2": {"kg": 1, "m": 2},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N/s": {"kg": 1, "m": 1, "s": -3},
    "N.s": {"kg": 1, "m": 1, "s": -1},
    "m.s": {"m": 1, "s": 1},
    "W": {"kg": 1, "m": 2, "s": -3},
    "W/m2": {"kg": 1, "s": -3},
}

DISPLAY_UNITS = {
    # unit: (display unit, factor): what a person reads in a tool's dialogs and plots
    "rad": ("deg", 57.29577951308232),  # 180/pi
    "m": ("mm", 1000.0),
}

CAUSALITIES = ("parameter", "input", "output", "local")
MAX_OUTPUT_DERIVATIVE_ORDER = 2
"""The highest output derivative order a model may declare (the front's buffers; FMI allows any)."""
CHECKS = ("> 0", ">= 0")
DBL_MAX = 1.7976931348623157e308
DBL_MIN = 2.2250738585072014e-308
"""The largest and the smallest normal double: a Real "> 0" is declared min = DBL_MIN (FMI has no
exclusive bounds, and a subnormal is no value to compute with), any finite Real [-DBL_MAX, DBL_MAX]."""
INT_MAX = 2147483647
INT_MIN = -2147483648


class Var(NamedTuple):
    """One FMI variable.

    ``causality`` is one of :data:`CAUSALITIES`; the Python type of ``start``
    selects the FMI type (float: Real, bool: Boolean, int: Integer, str:
    String).  ``unit`` is a key of :data:`UNITS` or None.

    ``check`` (parameters): ``"> 0"``, ``">= 0"``, or a tuple of labels: for a
    String the allowed strings, for an Integer the names of the codes 1, 2, ...
    (an Integer choice, which tools without String support read); every Real
    must also be finite.  A value that fails is refused when it is set, and the
    old value stays.  :func:`value_range` is the range the model description
    declares (min and max of every parameter).

    ``depends`` (outputs): the inputs, and for Model Exchange the continuous
    states, that the output depends on at the same instant (the model
    description's ModelStructure).  An output that depends on no input
    cannot close an algebraic loop.

    ``derivatives`` (the native kind's Co-Simulation; the pythonfmu kind gives none): for an output the highest
    order of its time derivative the model knows exactly at a communication point
    (fmi2GetRealOutputDerivatives, fmi3GetOutputDerivatives; at most :data:`MAX_OUTPUT_DERIVATIVE_ORDER`);
    for an input 1 when the model's step follows u(t0) + du * (t - t0), du given by
    fmi2SetRealInputDerivatives (canInterpolateInputs).  0: none.
    """

    name: str
    causality: str
    start: object
    unit: str | None
    description: str
    check: object = None
    depends: tuple = ()
    derivatives: int = 0


class State(NamedTuple):
    """A continuous state of the Model Exchange interface (native FMUs).

    ``name`` is a Real output or local of ``VARIABLES``; the FMU adds the local
    ``der(name)`` with unit ``derivative_unit``.  ``depends``: the inputs and
    states the derivative depends on (the ModelStructure's Derivatives).
    """

    name: str
    derivative_unit: str | None
    depends: tuple = ()


FMI_TYPES = {bool: "Boolean", int: "Integer", float: "Real", str: "String"}


def fmi_type(var):
    """'Real', 'Integer', 'Boolean' or 'String' from the type of ``var.start``."""
    return FMI_TYPES[type(var.start)]


def xml_value(value):
    """A start or parameter value as XML writes it (xs:boolean, xs:double by repr, xs:int, xs:string);
    the modelDescription's start values and an SSP's parameter bindings say the same thing."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def short_real(value):
    """A float as the shortest '%g' text that reads back as the same number ('nan', 'inf', '-inf').

    The C front formats numbers in messages the same way, so both kinds of FMU
    say the same thing.
    """
    if value != value:
        return "nan"
    if not isfinite(value):
        return "inf" if value > 0 else "-inf"
    for digits in range(1, 18):
        text = f"{value:.{digits}g}"
        if float(text) == value:
            return text
    return f"{value:.17g}"


def value_range(var):
    """(min, max) of a Real or Integer parameter as the model description declares it, else None.

    Every value in the range is accepted by :func:`value_error`, and no value outside it.
    """
    kind = fmi_type(var)
    if var.causality != "parameter" or kind not in ("Real", "Integer"):
        return None
    if kind == "Real":
        low = {"> 0": DBL_MIN, ">= 0": 0.0}.get(var.check, -DBL_MAX)
        return low, DBL_MAX
    if isinstance(var.check, tuple):
        return 1, len(var.check)
    return {"> 0": 1, ">= 0": 0}.get(var.check, INT_MIN), INT_MAX


def choice_text(var):
    """'1 (z2), 2 (wdot2) or 3 (external)': the codes of an Integer choice, for messages and docs."""
    codes = [f"{code} ({label})" for code, label in enumerate(var.check, start=1)]
    return ", ".join(codes[:-1]) + f" or {codes[-1]}" if len(codes) > 1 else codes[0]


def value_error(var, value):
    """Why ``value`` may not be given to ``var`` (one line), or None when it may."""
    kind = fmi_type(var)
    unit = f" {var.unit}" if var.unit else ""
    if kind == "Real":
        if not isfinite(value):
            return f"{var.name} = {short_real(value)} is not finite"
        if var.check == "> 0" and not value > 0.0:
            return f"{var.name} = {short_real(value)}{unit} must be > 0"
        if var.check == "> 0" and value < DBL_MIN:
            return (f"{var.name} = {short_real(value)}{unit} must be at least {short_real(DBL_MIN)}, "
                    "the smallest normal double")
        if var.check == ">= 0" and not value >= 0.0:
            return f"{var.name} = {short_real(value)}{unit} must be >= 0"
    elif kind == "Integer":
        if isinstance(var.check, tuple) and not 1 <= value <= len(var.check):
            return f"{var.name} = {value} must be {choice_text(var)}"
        if var.check == "> 0" and not value > 0:
            return f"{var.name} = {value} must be > 0"
        if var.check == ">= 0" and not value >= 0:
            return f"{var.name} = {value} must be >= 0"
    elif kind == "String" and isinstance(var.check, tuple) and value not in var.check:
        return f"{var.name} = '{value}' must be one of {', '.join(var.check)}"
    return None


def output_error(name, value, time):
    """Why an output value may not be reported under an OK status (one line), or None.

    Both kinds of FMU check every Real output after each computation (the C
    twin is in fmus/c/native.c): a non-finite output is an error, never a value.
    """
    if isfinite(value):
        return None
    return f"{name} = {short_real(value)} is not finite at t = {time:.9g} s"


def check_table(variables, states=()):
    """Raise ValueError if a model's table is inconsistent (names, causalities, checks, dependencies)."""
    names = [v.name for v in variables]
    if len(set(names)) != len(names):
        raise ValueError(f"duplicate variable names in {names}")
    by_name = dict(zip(names, variables))
    state_names = {s.name for s in states}
    for var in variables:
        if var.causality not in CAUSALITIES:
            raise ValueError(f"{var.name}: causality {var.causality!r}")
        if var.unit is not None and var.unit not in UNITS:
            raise ValueError(f"{var.name}: unknown unit {var.unit!r}")
        if var.check is not None and var.check not in CHECKS and not isinstance(var.check, tuple):
            raise ValueError(f"{var.name}: check {var.check!r}")
        if var.check is not None and var.causality != "parameter":
            raise ValueError(f"{var.name}: only parameters are checked")
        if isinstance(var.check, tuple) and fmi_type(var) not in ("String", "Integer"):
            raise ValueError(f"{var.name}: choices are for String and Integer parameters")
        if isinstance(var.check, tuple) and fmi_type(var) == "Integer" and not 1 <= var.start <= len(var.check):
            raise ValueError(f"{var.name}: start {var.start} is not a code of {var.check}")
        for name in var.depends:
            known = by_name.get(name)
            if known is None or not (known.causality == "input" or name in state_names):
                raise ValueError(f"{var.name} depends on {name!r}, which is neither an input nor a state")
        if var.depends and var.causality != "output":
            raise ValueError(f"{var.name}: only outputs declare dependencies")
        highest = {"output": MAX_OUTPUT_DERIVATIVE_ORDER, "input": 1}.get(var.causality, 0)
        if var.derivatives and (fmi_type(var) != "Real" or not 0 <= var.derivatives <= highest):
            raise ValueError(f"{var.name}: derivatives {var.derivatives!r} (Real outputs 0 to "
                             f"{MAX_OUTPUT_DERIVATIVE_ORDER}, Real inputs 0 or 1)")
    for state in states:
        var = by_name.get(state.name)
        if var is None or fmi_type(var) != "Real" or var.causality not in ("output", "local"):
            raise ValueError(f"state {state.name!r} must be a Real output or local")
        if state.derivative_unit is not None and state.derivative_unit not in UNITS:
            raise ValueError(f"der({state.name}): unknown unit {state.derivative_unit!r}")
        for name in state.depends:
            known = by_name.get(name)
            if known is None or not (known.causality == "input" or name in state_names):
                raise ValueError(f"der({state.name}) depends on {name!r}, which is neither an input nor a state")
