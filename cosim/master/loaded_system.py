"""A system read from a file, and what the TOML and the SSP reader share: typed parameter values from
text, the default record.  The readers: hoverfmu.cosim.master.system_files (TOML, and the entry point) and
hoverfmu.cosim.master.ssp."""

import math
import shutil
from dataclasses import dataclass, field, replace
from pathlib import Path

from hoverfmu.cosim.master import fmi_types
from hoverfmu.cosim.master.execution import read_descriptions
from hoverfmu.cosim.master.system import InvalidSystemError, SystemDescription, split_name
from hoverfmu.fmus.errors import InputError


class SystemFileError(InputError):
    """A system file (TOML or SSP) that cannot be run as written; the message is one line."""


@dataclass
class LoadedSystem:
    """A system read from a file, ready for :func:`hoverfmu.cosim.master.execution.simulate`.

    ``fmu_paths`` maps each component's ``model`` to its .fmu file (an SSP's are extracted into a
    temporary folder that :meth:`close` removes).  ``step`` or ``t_end`` is None when the file does
    not say it.
    """

    source: Path
    system: SystemDescription
    fmu_paths: dict
    step: float | None
    t_end: float | None
    record_every: int = 1
    origins: dict = field(default_factory=dict)  # component -> where its FMU came from (file, or archive member)
    step_from: str = "the file"  # where ``step`` comes from: the file, --step, or a default (system_files)
    tolerance: float | None = None  # the adaptive step's (hoverfmu.cosim.master.step_control); None: fixed step
    tolerance_derivatives: bool = False  # the adaptive step's input extrapolation: the FMUs' derivatives
    _folder: str | None = field(default=None, repr=False)

    def close(self):
        if self._folder is not None:
            shutil.rmtree(self._folder, ignore_errors=True)
            self._folder = None

    def __enter__(self):
        return self

    def __exit__(self, *_):
        self.close()


def typed_value(text, variable, fmi):
    """A parameter value given as text (an SSP binding, ``--param``) as the Python value of the variable's
    type; a value that is not of the type is an InvalidSystemError naming it."""
    type_ = fmi_types.type_name(variable, fmi)
    text = str(text).strip()
    try:
        if fmi_types.is_float(type_):
            value = float(text)
            if not math.isfinite(value):
                raise ValueError
            return value
        if type_ == "Boolean":
            if text.lower() not in ("true", "false", "1", "0"):
                raise ValueError
            return text.lower() in ("true", "1")
        if type_ == "String":
            return text
        if type_ == "Enumeration":
            items = getattr(getattr(variable, "declaredType", None), "items", None) or []
            named = {item.name: int(item.value) for item in items}
            return named[text] if text in named else int(text)
        return int(text)
    except (ValueError, TypeError):
        raise InvalidSystemError(f"parameter {variable.name} ({type_}): {text!r} is not a value of its type") \
            from None


def with_parameters(system, fmu_paths, params):
    """``system`` with the ``params`` [("component.name", text)] set on its components, typed by their FMUs'
    model descriptions."""
    descriptions = read_descriptions(system, fmu_paths)
    components = {c.name: dict(c.parameters) for c in system.components}
    for qualified, text in params:
        component, name = split_name(qualified)
        if component not in components:
            raise InvalidSystemError(f"--param {qualified}: the system has no component {component!r} "
                                     f"(it has {', '.join(components)})")
        fmi, description = descriptions[component]
        variable = next((v for v in description.modelVariables if v.name == name), None)
        if variable is None:
            raise InvalidSystemError(f"--param {qualified}: {component} has no variable {name!r}")
        components[component][name] = typed_value(text, variable, fmi)
    return replace(system, components=tuple(replace(c, parameters=components[c.name]) for c in system.components))


def default_record(components, descriptions):
    """{"component.variable": "component.variable"} of every scalar output of every component that the master
    records in a trace (numbers, Booleans, Enumerations; not Strings, Binary or Clock values)."""
    observed = {}
    for component in components:
        fmi, description = descriptions[component.name]
        for variable in description.modelVariables:
            type_ = fmi_types.type_name(variable, fmi)
            recordable = fmi_types.is_numeric(type_) or type_ == "Boolean"
            if variable.causality == "output" and recordable and not getattr(variable, "dimensions", None):
                observed[f"{component.name}.{variable.name}"] = f"{component.name}.{variable.name}"
    return observed


def component_descriptions(components, fmu_paths):
    """{component: (FMI version, fmpy ModelDescription)} of ``components`` (their models in ``fmu_paths``)."""
    return read_descriptions(SystemDescription(tuple(components), (), {}), fmu_paths)
