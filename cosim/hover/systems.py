"""Systems of any FMUs from a file: a TOML system written by hand, or an SSP 1.0 file another tool made.

``hoverfmu run SYSTEM.toml`` and ``hoverfmu run SYSTEM.ssp`` load the file
into a :class:`LoadedSystem` (a :class:`~hoverfmu.cosim.master.system.SystemDescription`,
the .fmu file of each component, the step and the stop time) and co-simulate it
with the master, as a scenario is.  Everything that can be checked before an FMU
is loaded is checked here, with one line naming the file's part that is wrong
(:class:`SystemFileError`); the master then checks the system against the FMUs'
model descriptions (hoverfmu.cosim.master.checks).

A TOML system file::

    [experiment]
    stop_time = 2.0          # s; the run starts at 0
    step = 2e-3              # s, the communication step
    record_every = 1         # optional

    [components.plant]       # evaluated in the order listed
    fmu = "fmus/FlappingPlant.fmu"          # relative to this file
    parameters = { w0 = 0.3 }

    [components.controller]
    fmu = "fmus/EsController.fmu"

    [[connections]]
    from = "plant.z"
    to = "controller.z"
    delay = 0.01                            # optional: a transport delay, s
    noise = { variance = 1e-8, seed = 1 }   # optional: additive Gaussian noise

    [record]                 # optional, column = "component.variable"; default: every output
    z = "plant.z"

    [bounds]                 # optional: a recorded variable's magnitude beyond which the run diverged
    "plant.z" = 1e3

An SSP file is read as fmpy's ``simulate_ssp`` and libcosim's loader read one
(docs/master.md: what is read, what is refused, and where fmpy runs it otherwise).
"""

import math
import os
import shutil
import tempfile
import zipfile
from dataclasses import dataclass, field, replace
from pathlib import Path
from xml.etree import ElementTree

from hoverfmu.cosim.master import fmi_types
from hoverfmu.cosim.master.functions import GaussianNoise, TransportDelay
from hoverfmu.cosim.master.system import Component, Connection, InvalidSystemError, SystemDescription, split_name

SSD = "SystemStructure.ssd"
NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
      "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues"}
HOVERFMU_ANNOTATION = "org.hoverfmu"
"""The ssc:Annotation type under which export-ssp records the recorded columns and bounds."""
HOVERFMU_NS = "urn:hoverfmu:ssp:1"
FMU_TYPES = ("application/x-fmu-sharedlibrary", None)
PARAMETER_TYPES = ("Real", "Float64", "Float32", "Integer", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32",
                   "Int64", "UInt64", "Boolean", "String", "Enumeration")


class SystemFileError(ValueError):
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
    _folder: str | None = field(default=None, repr=False)

    def close(self):
        if self._folder is not None:
            shutil.rmtree(self._folder, ignore_errors=True)
            self._folder = None

    def __enter__(self):
        return self

    def __exit__(self, *_):
        self.close()


def is_system_file(path):
    """True for an .ssp file, or a TOML file with a [components] table (a scenario file has none)."""
    path = Path(path)
    if path.suffix.lower() in (".ssp", ".ssd"):
        return True
    if path.suffix.lower() != ".toml" or not path.is_file():
        return False
    from hoverfmu.cosim.hover.scenario import ScenarioError, read_toml

    try:
        return "components" in read_toml(path, "system", ScenarioError)
    except ScenarioError:
        return False


def load_system(path, step=None, t_end=None, record_every=None, params=()):
    """The :class:`LoadedSystem` of a TOML or SSP file; ``step``, ``t_end`` and ``record_every`` (the
    command line's) win over the file's, ``params`` [("component.name", text)] over its parameters.

    Raises :class:`SystemFileError` when the file is wrong or incomplete (no step, no stop time).
    """
    path = Path(path)
    loaded = load_ssp(path) if path.suffix.lower() in (".ssp", ".ssd") else load_toml_system(path)
    try:
        loaded.step = step if step is not None else loaded.step
        loaded.t_end = t_end if t_end is not None else loaded.t_end
        loaded.record_every = record_every if record_every is not None else loaded.record_every
        _check_experiment(loaded)
        if params:
            loaded.system = with_parameters(loaded.system, loaded.fmu_paths, params)
        return loaded
    except BaseException:
        loaded.close()
        raise


def _check_experiment(loaded):
    where = loaded.source.name
    if loaded.step is None:
        raise SystemFileError(f"{where} gives no communication step (no OSP or OpenModelica step annotation, no "
                              "[experiment] step): give --step H")
    if loaded.t_end is None:
        raise SystemFileError(f"{where} gives no stop time: give --t-end T")
    for name, value in (("step", loaded.step), ("stop time", loaded.t_end)):
        if not (isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
                and value > 0):
            raise SystemFileError(f"{where}: the {name} must be a number > 0, got {value!r}")
    n = round(loaded.t_end / loaded.step)
    if n < 1 or abs(n * loaded.step - loaded.t_end) > 1e-9 * loaded.t_end:
        raise SystemFileError(f"{where}: the stop time {loaded.t_end!r} s is not a whole number of steps of "
                              f"{loaded.step!r} s")
    if isinstance(loaded.record_every, bool) or not isinstance(loaded.record_every, int) or loaded.record_every < 1:
        raise SystemFileError(f"{where}: record_every must be an integer >= 1, got {loaded.record_every!r}")


# --- values from text ------------------------------------------------------------------------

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
    from hoverfmu.cosim.master.execution import read_descriptions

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


def _descriptions(components, fmu_paths):
    from hoverfmu.cosim.master.execution import read_descriptions

    return read_descriptions(SystemDescription(tuple(components), (), {}), fmu_paths)


# --- TOML ------------------------------------------------------------------------------------

TOML_TABLES = ("experiment", "components", "connections", "record", "bounds")
EXPERIMENT_KEYS = ("start_time", "stop_time", "step", "record_every")
COMPONENT_KEYS = ("fmu", "parameters")
CONNECTION_KEYS = ("from", "to", "delay", "noise")
NOISE_KEYS = ("variance", "seed")


def _unknown(where, table, known):
    unknown = sorted(set(table) - set(known))
    if unknown:
        raise SystemFileError(f"unknown key(s) {', '.join(unknown)} in {where}; it takes {', '.join(known)}")


def _table(value, where):
    if not isinstance(value, dict):
        raise SystemFileError(f"{where} must be a table")
    return value


def _number(value, where, positive=False):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
            or (value <= 0 if positive else value < 0):
        raise SystemFileError(f"{where} must be a number {'> 0' if positive else '>= 0'}, got {value!r}")
    return float(value)


def _blocks(connection, where):
    blocks = []
    if "delay" in connection:
        delay = _number(connection["delay"], f"{where}: delay")
        if delay > 0:
            blocks.append(TransportDelay(delay))
    if "noise" in connection:
        noise = _table(connection["noise"], f"{where}: noise")
        _unknown(f"{where}: noise", noise, NOISE_KEYS)
        if "variance" not in noise:
            raise SystemFileError(f"{where}: noise needs a variance")
        seed = noise.get("seed", 0)
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise SystemFileError(f"{where}: noise seed must be an integer >= 0, got {seed!r}")
        variance = _number(noise["variance"], f"{where}: noise variance")
        if variance > 0:
            blocks.append(GaussianNoise(variance, seed))
    return tuple(blocks)


def load_toml_system(path):
    """The :class:`LoadedSystem` of a TOML system file (module docstring)."""
    from hoverfmu.cosim.hover.scenario import ScenarioError, read_toml

    path = Path(path)
    try:
        table = read_toml(path, "system", ScenarioError)
    except ScenarioError as error:
        raise SystemFileError(str(error)) from None
    name = path.name
    _unknown(name, table, TOML_TABLES)
    experiment = _table(table.get("experiment", {}), f"[experiment] of {name}")
    _unknown(f"[experiment] of {name}", experiment, EXPERIMENT_KEYS)
    if experiment.get("start_time", 0.0) != 0:
        raise SystemFileError(f"[experiment] of {name}: start_time {experiment['start_time']!r}: the master runs "
                              "from t = 0")
    components, paths = [], {}
    for component_name, entry in _table(table.get("components"), f"[components] of {name}").items():
        where = f"[components.{component_name}] of {name}"
        entry = _table(entry, where)
        _unknown(where, entry, COMPONENT_KEYS)
        if not isinstance(entry.get("fmu"), str):
            raise SystemFileError(f"{where} needs fmu = \"PATH.fmu\" (relative to the file)")
        fmu = (path.parent / entry["fmu"]).resolve()
        if not fmu.is_file():
            raise SystemFileError(f"{where}: FMU not found: {fmu}")
        paths[str(fmu)] = fmu
        parameters = _table(entry.get("parameters", {}), f"{where}: parameters")
        components.append(Component(component_name, str(fmu), dict(parameters)))
    if not components:
        raise SystemFileError(f"[components] of {name} is empty")
    entries = table.get("connections", [])
    if not isinstance(entries, list):
        raise SystemFileError(f"connections in {name} must be an array of tables ([[connections]])")
    connections = []
    for i, entry in enumerate(entries, start=1):
        where = f"connection {i} of {name}"
        entry = _table(entry, where)
        _unknown(where, entry, CONNECTION_KEYS)
        if not isinstance(entry.get("from"), str) or not isinstance(entry.get("to"), str):
            raise SystemFileError(f"{where} needs from = \"component.output\" and to = \"component.input\"")
        connections.append(Connection(entry["from"], entry["to"], _blocks(entry, where)))
    record = _table(table.get("record", {}), f"[record] of {name}")
    bounds = {variable: _number(bound, f"bound on {variable} in {name}", positive=True)
              for variable, bound in _table(table.get("bounds", {}), f"[bounds] of {name}").items()}
    if not record:
        record = default_record(components, _descriptions(components, paths))
    try:
        system = SystemDescription(tuple(components), tuple(connections), dict(record), bounds)
    except InvalidSystemError as error:
        raise SystemFileError(f"{name}: {error}") from None
    return LoadedSystem(path, system, paths, experiment.get("step"), experiment.get("stop_time"),
                        experiment.get("record_every", 1))


# --- SSP -------------------------------------------------------------------------------------

def _local(element):
    return element.tag.rsplit("}", 1)[-1]


def _find_local(root, name, attribute):
    """The first ``attribute`` of an element named ``name`` (any namespace) below ``root``, or None."""
    for element in root.iter():
        if _local(element) == name and element.get(attribute) is not None:
            return element.get(attribute)
    return None


class _Archive:
    """An .ssp archive (or a bare .ssd file beside its FMUs): its members by path relative to the SSD."""

    def __init__(self, path):
        self.path = path
        self.zip = None
        if path.suffix.lower() == ".ssd":
            return
        try:
            self.zip = zipfile.ZipFile(path)
        except FileNotFoundError:
            raise SystemFileError(f"SSP file not found: {path}") from None
        except (zipfile.BadZipFile, OSError) as error:
            raise SystemFileError(f"{path} is not an SSP archive: {error}") from None

    @staticmethod
    def _member(name):
        name = name.strip()
        if name.startswith("file:"):
            name = name[len("file:"):]
        return os.path.normpath(name.lstrip("/") if not name.startswith("./") else name[2:]).replace(os.sep, "/")

    def read(self, name, what):
        member = self._member(name)
        try:
            if self.zip is None:
                return (self.path.parent / member).read_bytes()
            return self.zip.read(member)
        except (KeyError, FileNotFoundError):
            raise SystemFileError(f"{self.path.name}: {what} {name} is not in the {'archive' if self.zip else 'folder'}") \
                from None

    def xml(self, name, what):
        try:
            return ElementTree.fromstring(self.read(name, what))
        except ElementTree.ParseError as error:
            raise SystemFileError(f"{self.path.name}: {what} {name} is not well-formed XML: {error}") from None

    def close(self):
        if self.zip is not None:
            self.zip.close()


def _parameter_set(element, where):
    """[(name, (type, text, unit))] of an ssv:ParameterSet element."""
    found = []
    for parameter in element.findall("ssv:Parameters/ssv:Parameter", NS):
        value = next(iter(parameter), None)
        kind = _local(value) if value is not None else None
        if kind not in PARAMETER_TYPES:
            raise SystemFileError(f"{where}: parameter {parameter.get('name')} is of type {kind}, which is not applied "
                                  "(Real, Integer, Boolean, String and Enumeration values are)")
        found.append((parameter.get("name"), (kind, value.get("value"), value.get("unit"))))
    return found


def _bindings(element, archive, where):
    """[(name, (type, text, unit))] of an element's ParameterBindings, in order (a later one wins)."""
    found = []
    for binding in element.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS):
        if binding.find("ssd:ParameterMapping", NS) is not None:
            raise SystemFileError(f"{where}: a parameter binding with a ParameterMapping (.ssm), which hoverfmu "
                                  "does not apply")
        sets = []
        if binding.get("source") is not None:
            root = archive.xml(binding.get("source"), "parameter values file")
            if _local(root) != "ParameterSet":
                raise SystemFileError(f"{where}: {binding.get('source')} is not an ssv:ParameterSet")
            sets.append(root)
        sets += binding.findall("ssd:ParameterValues/ssv:ParameterSet", NS)
        prefix = binding.get("prefix") or ""
        for parameter_set in sets:
            for name, value in _parameter_set(parameter_set, where):
                if name.startswith(prefix):
                    found.append((name[len(prefix):], value))
    return found


def _ssp_step(root):
    """The step of the OSP annotation (libcosim's) or of OpenModelica's fixed-step master, or None."""
    for name, attribute in (("FixedStepAlgorithm", "baseStepSize"), ("FixedStepMaster", "stepSize")):
        text = _find_local(root, name, attribute)
        if text is not None:
            try:
                return float(text)
            except ValueError:
                raise SystemFileError(f"{SSD}: {name} {attribute}={text!r} is not a number") from None
    return None


def _hoverfmu_record(system):
    """(observed, bounds) of export-ssp's own annotation on the System, or (None, {})."""
    for annotation in system.findall("ssd:Annotations/ssc:Annotation", NS):
        if annotation.get("type") == HOVERFMU_ANNOTATION:
            observed = {e.get("column"): e.get("variable") for e in annotation.iter(f"{{{HOVERFMU_NS}}}Column")}
            bounds = {e.get("variable"): float(e.get("magnitude"))
                      for e in annotation.iter(f"{{{HOVERFMU_NS}}}Bound")}
            return observed, bounds
    return None, {}


def _ssp_components(system, archive, folder, where):
    """(components, {model: .fmu path}, {component: [(name, value)]}) of an SSP System."""
    components, paths, bindings, sources = [], {}, {}, {}
    for element in system.findall("ssd:Elements/ssd:Component", NS):
        name = element.get("name")
        context = f"{where}: component {name}"
        if element.get("type") not in FMU_TYPES:
            raise SystemFileError(f"{context} is of type {element.get('type')}; hoverfmu runs FMU components "
                                  "(application/x-fmu-sharedlibrary)")
        if element.get("implementation") == "ModelExchange":
            raise SystemFileError(f"{context} asks for Model Exchange; the master co-simulates")
        source = element.get("source")
        if not source:
            raise SystemFileError(f"{context} has no source")
        if source not in sources:
            data = archive.read(source, f"component {name}'s FMU")
            stem = Path(_Archive._member(source)).stem
            model = stem if stem not in sources.values() else source
            fmu = Path(folder) / f"{len(sources)}_{Path(source).name}"
            fmu.write_bytes(data)
            sources[source] = model
            paths[model] = fmu
        components.append(Component(name, sources[source]))
        bindings[name] = _bindings(element, archive, context)
    if not components:
        raise SystemFileError(f"{where} has no FMU component")
    return components, paths, bindings


def _ssp_connections(system, names, where):
    connections = []
    for element in system.findall("ssd:Connections/ssd:Connection", NS):
        start, end = element.get("startElement"), element.get("endElement")
        text = f"{start}.{element.get('startConnector')} -> {end}.{element.get('endConnector')}"
        if start is None or end is None:
            raise SystemFileError(f"{where}: connection {text} joins the system's own connector; hoverfmu runs "
                                  "systems whose connections join components")
        for component in (start, end):
            if component not in names:
                raise SystemFileError(f"{where}: connection {text}: the system has no component {component!r}")
        if len(element):
            raise SystemFileError(f"{where}: connection {text} carries a {_local(element[0])}, which hoverfmu does "
                                  "not apply")
        connections.append(Connection(f"{start}.{element.get('startConnector')}",
                                      f"{end}.{element.get('endConnector')}"))
    return connections


def _typed_parameters(components, descriptions, bindings, system_bindings, where):
    """Components with their bound parameter values, typed by their FMUs' variables."""
    by_component = {c.name: list(bindings[c.name]) for c in components}
    for name, value in system_bindings:
        component, dot, variable = name.partition(".")
        if not dot or component not in by_component:
            raise SystemFileError(f"{where}: the System's parameter {name} names no component's variable")
        by_component[component].append((variable, value))
    typed = []
    for component in components:
        fmi, description = descriptions[component.name]
        variables = {v.name: v for v in description.modelVariables}
        values = {}
        for name, (_, text, unit) in by_component[component.name]:
            variable = variables.get(name)
            if variable is None:
                raise SystemFileError(f"{where}: component {component.name}: a parameter binding names {name!r}, "
                                      f"which {description.modelName} has no variable of")
            if unit and getattr(variable, "unit", None) and unit != variable.unit:
                raise SystemFileError(f"{where}: component {component.name}: parameter {name} is given in {unit}, "
                                      f"the FMU's unit is {variable.unit}; hoverfmu converts no units")
            try:
                values[name] = typed_value(text, variable, fmi)
            except InvalidSystemError as error:
                raise SystemFileError(f"{where}: component {component.name}: {error}") from None
        typed.append(replace(component, parameters=values))
    return typed


def load_ssp(path):
    """The :class:`LoadedSystem` of an SSP 1.0 archive (.ssp) or a bare SystemStructure.ssd beside its FMUs.

    Read: the FMU components of the top-level System and their connections, ParameterBindings with inline
    ParameterValues and with parameter values files (``source=``, .ssv; ``prefix`` honoured), bindings on
    the System (names ``component.variable``), the DefaultExperiment's stop time, the step of the OSP
    annotation (libcosim) or OpenModelica's FixedStepMaster, and export-ssp's own record of the recorded
    columns and bounds.  Refused with one line: nested systems, connections to the system's own
    connectors or with a transformation, parameter mappings, a start time other than 0, parameters in
    another unit than the FMU's.
    """
    path = Path(path)
    archive = _Archive(path)
    folder = tempfile.mkdtemp(prefix="hoverfmu_ssp_")
    try:
        root = archive.xml(SSD if archive.zip is not None else path.name, "the system structure")
        where = path.name
        system = root.find("ssd:System", NS)
        if _local(root) != "SystemStructureDescription" or system is None:
            raise SystemFileError(f"{where}: {SSD} holds no ssd:System (is it SSP 1.0?)")
        if system.find("ssd:Elements/ssd:System", NS) is not None:
            raise SystemFileError(f"{where}: nested systems are not supported; hoverfmu runs a flat system of FMUs")
        components, paths, bindings = _ssp_components(system, archive, folder, where)
        connections = _ssp_connections(system, {c.name for c in components}, where)
        descriptions = _descriptions(components, paths)
        components = _typed_parameters(components, descriptions, bindings, _bindings(system, archive, where), where)
        experiment = root.find("ssd:DefaultExperiment", NS)
        t_end = None
        if experiment is not None:
            if float(experiment.get("startTime", "0") or 0) != 0:
                raise SystemFileError(f"{where}: the DefaultExperiment starts at {experiment.get('startTime')} s; "
                                      "the master runs from t = 0")
            t_end = float(experiment.get("stopTime")) if experiment.get("stopTime") else None
        observed, bounds = _hoverfmu_record(system)
        if observed is None:
            observed = default_record(components, descriptions)
        connections = _oriented(connections, descriptions)
        try:
            description = SystemDescription(tuple(components), tuple(connections), observed, bounds)
        except InvalidSystemError as error:
            raise SystemFileError(f"{where}: {error}") from None
        origins = {e.get("name"): f"{path}:{e.get('source')}" for e in system.findall("ssd:Elements/ssd:Component", NS)}
        return LoadedSystem(path, description, paths, _ssp_step(root), t_end, origins=origins, _folder=folder)
    except BaseException:
        shutil.rmtree(folder, ignore_errors=True)
        raise
    finally:
        archive.close()


def _oriented(connections, descriptions):
    """Connections from output to input: SSP lets a tool write a connection from its input end (fmpy reads
    either way round)."""
    def causality(qualified):
        component, name = split_name(qualified)
        variable = next((v for v in descriptions[component][1].modelVariables if v.name == name), None)
        return variable.causality if variable is not None else None

    return [Connection(c.target, c.source, c.functions)
            if causality(c.source) == "input" and causality(c.target) == "output" else c for c in connections]


# --- results ---------------------------------------------------------------------------------

def summary_of(result, loaded):
    """summary.json of a system run: how it ended, the experiment, and every numeric column's final value."""
    final = {}
    for column in result.columns[1:]:
        values = result.column(column)
        if len(values) and column not in result.texts:
            value = float(values[-1])
            final[column] = value if math.isfinite(value) else None
    return {"status": result.status, "message": result.message, "failed_at_s": result.failed_at_s,
            "component": result.component, "steps": result.steps, "wall_time_s": result.wall_time_s,
            "system": str(loaded.source), "t_end": loaded.t_end, "step": loaded.step,
            "record_every": loaded.record_every,
            "components": {c.name: loaded.origins.get(c.name, str(loaded.fmu_paths.get(c.model, c.model)))
                           for c in loaded.system.components},
            "final": final}


PLOT_PANELS = 8


def write_system_run(out, result, summary, title, plot=False):
    """trace.csv (numeric columns; a String column as its text), summary.json and, with ``plot``, plot.png
    (a panel for each of the first PLOT_PANELS numeric columns) into ``out``, each atomically."""
    from hoverfmu.cosim.hover.results import atomic_path, write_json, write_trace

    out = Path(out)
    if result.texts:
        import csv

        with atomic_path(out / "trace.csv") as tmp, open(tmp, "w", newline="") as handle:
            writer = csv.writer(handle)
            writer.writerow(result.columns)
            columns = [result.column(c) for c in result.columns]
            for row in zip(*columns):
                writer.writerow([v if isinstance(v, str) else f"{v:.10g}" for v in row])
    else:
        write_trace(out / "trace.csv", result.columns, result.data)
    write_json(out / "summary.json", summary)
    if plot:
        write_columns_plot(out / "plot.png", result, title)


def write_columns_plot(path, result, title):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from hoverfmu.cosim.hover.results import save_figure

    columns = [c for c in result.columns[1:] if c not in result.texts][:PLOT_PANELS]
    t = result.column("time")
    figure, axes = plt.subplots(max(len(columns), 1), 1, sharex=True, figsize=(8, 1.6 + 1.3 * len(columns)),
                                squeeze=False)
    for axis, column in zip(axes[:, 0], columns):
        axis.plot(t, result.column(column), lw=0.8)
        axis.set_ylabel(column, fontsize=8)
        axis.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("time [s]")
    hidden = len(result.columns) - 1 - len(columns)
    axes[0, 0].set_title(title + (f" (first {len(columns)} columns; {hidden} more in trace.csv)" if hidden else ""),
                         fontsize=9)
    figure.tight_layout()
    save_figure(figure, path)
