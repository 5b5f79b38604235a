"""modelDescription.xml of every FMU, of either kind and FMI version, generated from the model's variable table.

One :class:`Interface` (variables in value-reference order, states,
dependencies) feeds two generators: :func:`model_description` writes FMI 2.0
(the pythonfmu kind's Co-Simulation; the native kind's Co-Simulation and
Model Exchange with one modelIdentifier), :func:`model_description3` FMI 3.0
(the native kind).  So every FMU declares the same variables with the same
value references, units, display units, ranges, descriptions and start
values.  The native kind adds what Model Exchange needs: a ``der(x)`` local
for every continuous state and the Derivatives (FMI 3.0:
ContinuousStateDerivative) of the ModelStructure.  FMI 3.0 adds the
independent variable ``time``, with the value reference after all the
others, so that every variable keeps its FMI 2.0 value reference.

Value references are the positions in ``VARIABLES`` (pythonfmu numbers its
registrations the same way), the derivatives following.  Output
dependencies come from ``Var.depends``: an output that depends on no input
lets an importer wire the plant and a controller without an algebraic loop.
The GUID (FMI 3.0: instantiationToken) is a hash of what is built into the
FMU; the generation date comes from ``SOURCE_DATE_EPOCH`` when it is set
(the reproducible-builds convention), so identical sources then give
identical FMUs.
"""

import os
import time
import uuid
from xml.etree import ElementTree

from .common.variables import DISPLAY_UNITS, UNITS, check_table, fmi_type, value_range, xml_value
from .errors import InputError
from .models import model_class

GUID_NAMESPACE = uuid.UUID("8b0c2f4e-5d1a-4f7e-9a51-6c0d3e2b7a10")
LOG_CATEGORIES = {
    "logStatusWarning": "Log messages with fmi2Warning status.",
    "logStatusDiscard": "Log messages with fmi2Discard status.",
    "logStatusError": "Log messages with fmi2Error status.",
    "logStatusFatal": "Log messages with fmi2Fatal status.",
    "logAll": "Log all messages.",
}
"""The front's log categories (fmus/c/front.c), one per status; the FMI 3.0 text names fmi3 statuses."""
FMI3_TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean", "String": "String"}


def source_date_epoch():
    """$SOURCE_DATE_EPOCH as seconds since 1970 (None when unset); ValueError when it is not a whole number."""
    epoch = os.environ.get("SOURCE_DATE_EPOCH", "")
    if epoch == "":
        return None
    if not epoch.isdigit():
        raise InputError(f"SOURCE_DATE_EPOCH={epoch!r} is not a whole number of seconds since 1970")
    return int(epoch)


def generation_date():
    """generationDateAndTime (xs:dateTime, UTC): $SOURCE_DATE_EPOCH when set, else now."""
    seconds = source_date_epoch()
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(int(time.time()) if seconds is None else seconds))


def model_guid(name, kind, content_hash):
    """A GUID fixed by the model, the kind and the hash of everything built into the FMU."""
    return "{" + str(uuid.uuid5(GUID_NAMESPACE, f"{name}|{kind}|{content_hash}")) + "}"


class Interface:
    """A model's FMI interface for one kind: variables in value-reference order, states and derivatives.

    ``variables`` holds (Var, extra) pairs; ``extra`` is {'derivative_of': name} for a ``der(x)`` of the
    native kind, else {}.
    """

    def __init__(self, name, kind, cls=None):
        cls = cls or model_class(name)
        check_table(cls.VARIABLES, cls.STATES)
        self.name, self.kind, self.cls = name, kind, cls
        self.model_exchange = kind == "native" and bool(cls.STATES)
        self.states = cls.STATES if self.model_exchange else ()
        self.variables = [(v, {}) for v in cls.VARIABLES]
        from .common.variables import Var

        for state in self.states:
            self.variables.append((Var(f"der({state.name})", "local", 0.0, state.derivative_unit,
                                       f"Derivative of {state.name}"), {"derivative_of": state.name}))
        self.index = {var.name: i + 1 for i, (var, _) in enumerate(self.variables)}  # FMI indices are 1-based

    def vr(self, name):
        return self.index[name] - 1

    def state_names(self):
        return [s.name for s in self.states]

    def derivative_names(self):
        return [f"der({s.name})" for s in self.states]

    def dependencies(self, var):
        """Indices of what an output depends on: its inputs, and with Model Exchange its states."""
        return self._known(var.depends)

    def derivative_dependencies(self, state):
        """Indices of what der(state) depends on: inputs and states."""
        return self._known(state.depends)

    def initial_dependencies(self, var):
        """Indices of the knowns an initial unknown depends on at initialization: the inputs it
        depends on, and every parameter (all of them: a superset is the safe declaration, and no
        parameter closes a loop).  ``var`` is a Var (an output or state) or a State (its derivative)."""
        inputs = [n for n in var.depends if self.cls_var(n).causality == "input"]
        parameters = [v.name for v, _ in self.variables if v.causality == "parameter"]
        return sorted(self.index[n] for n in inputs + parameters)

    def _known(self, names):
        known = set(self.state_names())
        return sorted(self.index[n] for n in names if n in known or self.cls_var(n).causality == "input")

    def cls_var(self, name):
        return self.variables[self.index[name] - 1][0]

    def outputs(self):
        return [var for var, _ in self.variables if var.causality == "output"]

    def initial_unknowns(self):
        """{index: indices of its knowns} of what is calculated at initialization: outputs, and with
        Model Exchange the states and derivatives; each on the inputs it depends on and the parameters,
        so that an importer sees no loop through the plant."""
        initial = {self.index[v.name]: self.initial_dependencies(v) for v in self.outputs()}
        for state in self.states:
            var = self.cls_var(state.name)
            # a local state's start may come from an input (the PID's e_filtered = z - z_desired): it is declared
            # on its derivative's inputs, which a local cannot carry into a loop; an output state on its own
            initial.setdefault(self.index[state.name],
                               self.initial_dependencies(state if var.causality == "local" else var))
            initial[self.index[f"der({state.name})"]] = self.initial_dependencies(state)
        return dict(sorted(initial.items()))

    def derivative_order(self, var):
        """What ``var.derivatives`` declares, for this kind: the pythonfmu kind gives no derivatives (pythonfmu has
        no API for fmi2SetRealInputDerivatives nor fmi2GetRealOutputDerivatives)."""
        return var.derivatives if self.kind == "native" and var.causality in ("input", "output") else 0

    def max_output_derivative_order(self):
        """maxOutputDerivativeOrder: the highest order any output gives."""
        return max((self.derivative_order(v) for v in self.outputs()), default=0)

    def can_interpolate_inputs(self):
        """canInterpolateInputs (FMI 2.0): some input follows its derivative over the step."""
        return any(self.derivative_order(v) for v, _ in self.variables if v.causality == "input")

    def units(self, with_time=False):
        """The units the variables use (and ``s`` for FMI 3.0's time), sorted."""
        return sorted({v.unit for v, _ in self.variables if v.unit} | ({"s"} if with_time else set()))


def _causality_attributes(var, kind):
    attributes = {"causality": var.causality}
    if var.causality == "parameter":
        attributes.update(variability="fixed", initial="exact")
    else:
        attributes["variability"] = "continuous" if kind == "Real" else "discrete"
        if var.causality in ("output", "local"):
            attributes["initial"] = "calculated"
    return attributes


def _typed_attributes(var, kind):
    """unit, displayUnit, min and max (the table's value_range) of a variable."""
    typed = {}
    if kind == "Real" and var.unit:
        typed["unit"] = var.unit
        if var.unit in DISPLAY_UNITS:
            typed["displayUnit"] = DISPLAY_UNITS[var.unit][0]
    valid = value_range(var)
    if valid is not None:
        typed["min"], typed["max"] = (xml_value(float(x) if kind == "Real" else x) for x in valid)
    return typed


def _unit_definitions(root, units):
    if not units:
        return
    definitions = ElementTree.SubElement(root, "UnitDefinitions")
    for unit_name in units:
        unit = ElementTree.SubElement(definitions, "Unit", name=unit_name)
        ElementTree.SubElement(unit, "BaseUnit", {k: str(v) for k, v in UNITS[unit_name].items()})
        if unit_name in DISPLAY_UNITS:
            display, factor = DISPLAY_UNITS[unit_name]
            ElementTree.SubElement(unit, "DisplayUnit", name=display, factor=repr(factor))


def _log_categories(root, version):
    categories = ElementTree.SubElement(root, "LogCategories")
    for category, text in LOG_CATEGORIES.items():
        ElementTree.SubElement(categories, "Category", name=category, description=text.replace("fmi2", version))


def _default_experiment(root, cls):
    ElementTree.SubElement(root, "DefaultExperiment", startTime="0.0", stopTime="10.0",
                           stepSize=repr(cls.DEFAULT_STEP))


def _root(version, name, cls, identity, tool):
    """The fmiModelDescription element; identity: (attribute, value) of the GUID or instantiationToken."""
    attributes = {"fmiVersion": version, "modelName": name, identity[0]: identity[1], "description": _description(cls),
                  "author": "hoverfmu", "license": "MIT", "generationTool": tool,
                  "generationDateAndTime": generation_date(), "variableNamingConvention": "structured"}
    return ElementTree.Element("fmiModelDescription", attributes)


def _document(root):
    ElementTree.indent(root)
    return ElementTree.tostring(root, encoding="UTF-8", xml_declaration=True)


# --- FMI 2.0 -------------------------------------------------------------------------------------------

def _scalar_variable(parent, vr, var, extra, interface):
    kind = fmi_type(var)
    attributes = {"name": var.name, "valueReference": str(vr), "description": var.description,
                  **_causality_attributes(var, kind)}
    element = ElementTree.SubElement(parent, "ScalarVariable", attributes)
    typed = {}
    if var.causality in ("parameter", "input"):
        typed["start"] = xml_value(var.start)
    typed.update(_typed_attributes(var, kind))
    if "derivative_of" in extra:
        typed["derivative"] = str(interface.index[extra["derivative_of"]])
    ElementTree.SubElement(element, kind, typed)


def _interface_element(root, tag, interface, source_files):
    attributes = {"modelIdentifier": interface.name, "canNotUseMemoryManagementFunctions": "true",
                  "canGetAndSetFMUstate": "true", "canSerializeFMUstate": "true",
                  "providesDirectionalDerivative": "false"}
    if tag == "CoSimulation":
        attributes.update(needsExecutionTool="false", canHandleVariableCommunicationStepSize="true",
                          canInterpolateInputs=xml_value(interface.can_interpolate_inputs()),
                          maxOutputDerivativeOrder=str(interface.max_output_derivative_order()),
                          canBeInstantiatedOnlyOncePerProcess="false")
    else:
        attributes.update(completedIntegratorStepNotNeeded="true", canBeInstantiatedOnlyOncePerProcess="false")
    element = ElementTree.SubElement(root, tag, attributes)
    if source_files:
        files = ElementTree.SubElement(element, "SourceFiles")
        for name in source_files:
            ElementTree.SubElement(files, "File", name=name)


def model_description(name, kind, guid, version, source_files=(), cls=None):
    """The FMI 2.0 modelDescription.xml document (bytes) of model ``name`` built as ``kind``.

    ``version`` names the generating tool; ``source_files`` (native kind) are
    the C files under ``sources/`` that compile the FMU; ``cls`` the model class
    to describe (default: the installed one).
    """
    interface = Interface(name, kind, cls)
    cls = interface.cls
    root = _root("2.0", name, cls, ("guid", guid), version)
    root.set("numberOfEventIndicators", "0")
    if interface.model_exchange:
        _interface_element(root, "ModelExchange", interface, source_files)
    _interface_element(root, "CoSimulation", interface, source_files)
    _unit_definitions(root, interface.units())
    _log_categories(root, "fmi2")
    _default_experiment(root, cls)
    variables = ElementTree.SubElement(root, "ModelVariables")
    for vr, (var, extra) in enumerate(interface.variables):
        _scalar_variable(variables, vr, var, extra, interface)
    _model_structure(root, interface)
    return _document(root)


def _unknown(parent, index, dependencies=None):
    attributes = {"index": str(index)}
    if dependencies is not None:
        attributes["dependencies"] = " ".join(map(str, dependencies))
    ElementTree.SubElement(parent, "Unknown", attributes)


def _model_structure(root, interface):
    structure = ElementTree.SubElement(root, "ModelStructure")
    element = ElementTree.SubElement(structure, "Outputs")
    for var in interface.outputs():
        _unknown(element, interface.index[var.name], interface.dependencies(var))
    if interface.model_exchange:
        element = ElementTree.SubElement(structure, "Derivatives")
        for state in interface.states:
            _unknown(element, interface.index[f"der({state.name})"], interface.derivative_dependencies(state))
    element = ElementTree.SubElement(structure, "InitialUnknowns")
    for index, dependencies in interface.initial_unknowns().items():
        _unknown(element, index, dependencies)


# --- FMI 3.0 -------------------------------------------------------------------------------------------

def time_value_reference(interface):
    """FMI 3.0's independent variable follows every variable of the table."""
    return len(interface.variables)


def _variable3(parent, vr, var, extra, interface):
    kind = fmi_type(var)
    attributes = {"name": var.name, "valueReference": str(vr), "description": var.description,
                  **_causality_attributes(var, kind), **_typed_attributes(var, kind)}
    if var.causality in ("parameter", "input") and kind != "String":
        attributes["start"] = xml_value(var.start)
    if "derivative_of" in extra:  # FMI 3.0: the state's value reference
        attributes["derivative"] = str(interface.vr(extra["derivative_of"]))
    element = ElementTree.SubElement(parent, FMI3_TYPES[kind], attributes)
    if var.causality in ("parameter", "input") and kind == "String":
        ElementTree.SubElement(element, "Start", value=var.start)


CAPABILITIES3 = {
    # FMI 3.0 capability flags both interfaces declare (what fmus/c/fmi3.c refuses follows from them)
    "needsExecutionTool": "false", "canBeInstantiatedOnlyOncePerProcess": "false",
    "canGetAndSetFMUState": "true", "canSerializeFMUState": "true", "providesDirectionalDerivatives": "false",
    "providesAdjointDerivatives": "false", "providesPerElementDependencies": "false",
    "providesEvaluateDiscreteStates": "false",
}


def _interface_element3(root, tag, interface):
    attributes = {"modelIdentifier": interface.name, **CAPABILITIES3}
    if tag == "CoSimulation":
        attributes.update(canHandleVariableCommunicationStepSize="true",
                          maxOutputDerivativeOrder=str(interface.max_output_derivative_order()),
                          providesIntermediateUpdate="false", mightReturnEarlyFromDoStep="false",
                          canReturnEarlyAfterIntermediateUpdate="false", hasEventMode="false")
    else:
        attributes.update(needsCompletedIntegratorStep="false")
    ElementTree.SubElement(root, tag, attributes)


def model_description3(name, kind, token, version, cls=None):
    """The FMI 3.0 modelDescription.xml document (bytes) of model ``name`` built as ``kind`` (native).

    ``token`` is the instantiationToken, ``version`` names the generating tool;
    the sources are listed in ``sources/buildDescription.xml``
    (:func:`build_description`).
    """
    interface = Interface(name, kind, cls)
    cls = interface.cls
    root = _root("3.0", name, cls, ("instantiationToken", token), version)
    if interface.model_exchange:
        _interface_element3(root, "ModelExchange", interface)
    _interface_element3(root, "CoSimulation", interface)
    _unit_definitions(root, interface.units(with_time=True))
    _log_categories(root, "fmi3")
    _default_experiment(root, cls)
    variables = ElementTree.SubElement(root, "ModelVariables")
    for vr, (var, extra) in enumerate(interface.variables):
        _variable3(variables, vr, var, extra, interface)
    ElementTree.SubElement(variables, "Float64", name="time", valueReference=str(time_value_reference(interface)),
                           description="Simulation time", causality="independent", variability="continuous",
                           unit="s")
    _model_structure3(root, interface)
    return _document(root)


def _unknown3(parent, tag, interface, index, dependencies):
    vrs = " ".join(str(i - 1) for i in dependencies)  # indices are 1-based, value references positions
    ElementTree.SubElement(parent, tag, valueReference=str(index - 1), dependencies=vrs)


def _model_structure3(root, interface):
    structure = ElementTree.SubElement(root, "ModelStructure")
    for var in interface.outputs():
        _unknown3(structure, "Output", interface, interface.index[var.name], interface.dependencies(var))
    for state in interface.states:
        _unknown3(structure, "ContinuousStateDerivative", interface, interface.index[f"der({state.name})"],
                  interface.derivative_dependencies(state))
    for index, dependencies in interface.initial_unknowns().items():
        _unknown3(structure, "InitialUnknown", interface, index, dependencies)


def build_description(name, source_files):
    """sources/buildDescription.xml (FMI 3.0 section 2.4.9): one build configuration of C99 sources.

    The FMI 3.0 headers are the importer's (section 2.4.9: "not included in the FMU"); the C maths
    library, separate from the C library on POSIX systems, is named in the description rather than as a
    <Library>, which would have to exist on every platform."""
    root = ElementTree.Element("fmiBuildDescription", fmiVersion="3.0")
    configuration = ElementTree.SubElement(root, "BuildConfiguration", modelIdentifier=name, description=(
        "ISO C99, every file below (the headers are beside them); link the C maths library where it is separate "
        "from the C library (-lm on Linux)"))
    files = ElementTree.SubElement(configuration, "SourceFileSet", language="C99")
    for file_name in source_files:
        ElementTree.SubElement(files, "SourceFile", name=file_name)
    return _document(root)


def _description(cls):
    from .common.fmi import description_of

    return description_of(cls)
