"""Export a scenario as an SSP 1.0 archive (``hoverfmu export-ssp``).

The archive holds ``SystemStructure.ssd`` (components, connectors,
connections, every FMU parameter value as a ParameterBinding, units and a
DefaultExperiment) and the FMUs under ``resources/``.  The master's function
blocks become components of their own: a transport delay is the
TransportDelay FMU, noise the GaussianNoise FMU (``fmus/transport_delay``,
``fmus/gaussian_noise``), which run the master's own algorithms
(``fmus/common/blocks.py``), so the exported system means what
``hoverfmu run`` simulates.  :func:`fmu_system` is that system as a
:class:`~hoverfmu.cosim.master.system.SystemDescription`, which our master runs as well.

SSP 1.0 itself has no step size, so the archive carries it in the two vendor
annotations the masters that import SSP read: the Open Simulation Platform's
(``osp:FixedStepAlgorithm baseStepSize`` on the DefaultExperiment, read by
libcosim) and OpenModelica's (``oms:FixedStepMaster stepSize`` on the System,
without which OMSimulator does not add the system at all).  fmpy's
``simulate_ssp`` takes the step as an argument.  The System's description
records the scenario (JSON).
"""

import json
import zipfile
from pathlib import Path
from xml.etree import ElementTree

from fmpy import read_model_description

from hoverfmu.cosim.master.functions import GaussianNoise, TransportDelay
from hoverfmu.cosim.hover.results import atomic_path
from hoverfmu.cosim.hover.scenario import ScenarioError
from hoverfmu.cosim.hover.systems import HOVERFMU_ANNOTATION, HOVERFMU_NS
from hoverfmu.cosim.master.system import Component, Connection, SystemDescription, split_name
from hoverfmu.fmus.common.variables import UNITS, xml_value

NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
      "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
      "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
      "oms": "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd",
      "hoverfmu": HOVERFMU_NS}
for _prefix, _uri in NS.items():
    ElementTree.register_namespace(_prefix, _uri)
FMU_TYPE = "application/x-fmu-sharedlibrary"
SSP_TYPES = {"Float64": "Real", "Int32": "Integer"}
"""SSP 1.0's connector types are FMI 2.0's: an FMI 3.0 FMU's Float64 is a Real, its Int32 an Integer."""


def _ssp_type(variable):
    return SSP_TYPES.get(variable.type, variable.type)


def _block_component(block, name):
    """The FMU component that stands for a master function block."""
    if isinstance(block, TransportDelay):
        return Component(name, "TransportDelay", {"delay": float(block.delay)})
    if isinstance(block, GaussianNoise):
        return Component(name, "GaussianNoise", {"variance": float(block.variance), "seed": int(block.seed)})
    raise ScenarioError(f"export-ssp: the {type(block).__name__} block has no FMU; "
                        "only delay and noise blocks can be exported")


def fmu_system(scenario):
    """The scenario's system with each function block replaced by an FMU component.

    Block components come right after the plant, in the order of the
    blocks, so within a communication point our master sets each one's
    input before reading its output, as it applies the blocks themselves.
    """
    base = scenario.setup.system
    plant, *rest = base.components
    components, connections = [plant], []
    for connection in base.connections:
        if not connection.functions:
            connections.append(connection)
            continue
        source = connection.source
        for i, block in enumerate(connection.functions):
            name = "delay" if isinstance(block, TransportDelay) else "noise" if isinstance(block, GaussianNoise) \
                else f"block{i}"
            components.append(_block_component(block, name))
            connections.append(Connection(source, f"{name}.u"))
            source = f"{name}.y"
        connections.append(Connection(source, connection.target))
    return SystemDescription(components=tuple(components + rest), connections=tuple(connections),
                             observed=base.observed, bounds=base.bounds)


# --- SystemStructure.ssd ---------------------------------------------------------------

def _q(prefix, tag):
    return f"{{{NS[prefix]}}}{tag}"


def _connectors(parent, variables, names, kinds):
    connectors = ElementTree.SubElement(parent, _q("ssd", "Connectors"))
    for name in names:
        variable = variables[name]
        connector = ElementTree.SubElement(connectors, _q("ssd", "Connector"), name=name, kind=kinds[name])
        attributes = {"unit": variable.unit} if _ssp_type(variable) == "Real" and variable.unit else {}
        ElementTree.SubElement(connector, _q("ssc", _ssp_type(variable)), attributes)


def _parameter_binding(parent, component, variables):
    bindings = ElementTree.SubElement(parent, _q("ssd", "ParameterBindings"))
    binding = ElementTree.SubElement(bindings, _q("ssd", "ParameterBinding"))
    values = ElementTree.SubElement(binding, _q("ssd", "ParameterValues"))
    parameter_set = ElementTree.SubElement(values, _q("ssv", "ParameterSet"), version="1.0", name=component.name)
    parameters = ElementTree.SubElement(parameter_set, _q("ssv", "Parameters"))
    for name, value in component.parameters.items():
        parameter = ElementTree.SubElement(parameters, _q("ssv", "Parameter"), name=name)
        attributes = {"value": xml_value(value)}
        if _ssp_type(variables[name]) == "Real" and variables[name].unit:
            attributes["unit"] = variables[name].unit
        ElementTree.SubElement(parameter, _q("ssv", _ssp_type(variables[name])), attributes)


def _component(elements, component, description, connected):
    """One ssd:Component: connectors for what is connected or bound, then the parameter values."""
    variables = {v.name: v for v in description.modelVariables}
    kinds = {name: variables[name].causality for name in connected}
    kinds.update({name: "parameter" for name in component.parameters})
    element = ElementTree.SubElement(elements, _q("ssd", "Component"), name=component.name, type=FMU_TYPE,
                                     source=f"resources/{component.model}.fmu")
    _connectors(element, variables, list(kinds), kinds)
    if component.parameters:
        _parameter_binding(element, component, variables)
    return {variables[n].unit for n in kinds if _ssp_type(variables[n]) == "Real" and variables[n].unit}


def _units(root, used):
    units = ElementTree.SubElement(root, _q("ssd", "Units"))
    for name in sorted(used):
        unit = ElementTree.SubElement(units, _q("ssc", "Unit"), name=name)
        ElementTree.SubElement(unit, _q("ssc", "BaseUnit"), {k: str(v) for k, v in UNITS[name].items()})


def _default_experiment(root, scenario):
    experiment = ElementTree.SubElement(root, _q("ssd", "DefaultExperiment"), startTime="0.0",
                                        stopTime=repr(float(scenario.t_end)))
    annotations = ElementTree.SubElement(experiment, _q("ssd", "Annotations"))
    osp = ElementTree.SubElement(annotations, _q("ssc", "Annotation"), type="com.opensimulationplatform")
    algorithm = ElementTree.SubElement(osp, _q("osp", "Algorithm"))
    ElementTree.SubElement(algorithm, _q("osp", "FixedStepAlgorithm"), baseStepSize=repr(float(scenario.step)))
    oms = _openmodelica_annotation(annotations)
    ElementTree.SubElement(oms, _q("oms", "SimulationInformation"), resultFile="hover_res.mat",
                           loggingInterval=repr(float(scenario.step * scenario.record_every)), bufferSize="10",
                           signalFilter="resultFile")


def _openmodelica_annotation(annotations):
    """An ssc:Annotation of type org.openmodelica in ``annotations``; returns its oms:Annotations."""
    annotation = ElementTree.SubElement(annotations, _q("ssc", "Annotation"), type="org.openmodelica")
    return ElementTree.SubElement(annotation, _q("oms", "Annotations"))


def _system_annotations(ssd_system, scenario, system):
    """OMSimulator's fixed-step master on the System (its tolerances are for variable-step solvers,
    which it does not use here), and hoverfmu's own: the recorded columns and the bounds, which SSP has
    no place for (``hoverfmu run FILE.ssp`` reads them back; other tools skip an annotation they do not know)."""
    annotations = ElementTree.SubElement(ssd_system, _q("ssd", "Annotations"))
    information = ElementTree.SubElement(_openmodelica_annotation(annotations), _q("oms", "SimulationInformation"))
    ElementTree.SubElement(information, _q("oms", "FixedStepMaster"), description="oms-ma",
                           stepSize=repr(float(scenario.step)), absoluteTolerance="0.0001", relativeTolerance="0.0001")
    ours = ElementTree.SubElement(annotations, _q("ssc", "Annotation"), type=HOVERFMU_ANNOTATION)
    record = ElementTree.SubElement(ours, _q("hoverfmu", "Record"))
    for column, variable in system.observed.items():
        ElementTree.SubElement(record, _q("hoverfmu", "Column"), column=column, variable=variable)
    for variable, magnitude in system.bounds.items():
        ElementTree.SubElement(record, _q("hoverfmu", "Bound"), variable=variable, magnitude=repr(float(magnitude)))


def system_structure(scenario, system, descriptions):
    """The SystemStructure.ssd document (bytes) of ``system``; ``descriptions``: model -> ModelDescription."""
    root = ElementTree.Element(_q("ssd", "SystemStructureDescription"), version="1.0", name="hoverfmu")
    ssd_system = ElementTree.SubElement(root, _q("ssd", "System"), name="hover",
                                        description=json.dumps(scenario.to_dict(), sort_keys=True))
    connected = {c.name: [] for c in system.components}
    for connection in system.connections:
        for end in (connection.source, connection.target):
            component, variable = split_name(end)
            if variable not in connected[component]:
                connected[component].append(variable)
    elements = ElementTree.SubElement(ssd_system, _q("ssd", "Elements"))
    used = set()
    for component in system.components:
        used |= _component(elements, component, descriptions[component.model], connected[component.name])
    connections = ElementTree.SubElement(ssd_system, _q("ssd", "Connections"))
    for connection in system.connections:
        (start, start_var), (end, end_var) = split_name(connection.source), split_name(connection.target)
        ElementTree.SubElement(connections, _q("ssd", "Connection"), startElement=start, startConnector=start_var,
                               endElement=end, endConnector=end_var)
    _system_annotations(ssd_system, scenario, system)
    if used:
        _units(root, used)
    _default_experiment(root, scenario)
    ElementTree.indent(root)
    return ElementTree.tostring(root, encoding="UTF-8", xml_declaration=True)


def export_ssp(scenario, out_path, fmu_paths):
    """Write the SSP archive of ``scenario`` to ``out_path`` (atomically); return the path.

    ``fmu_paths`` maps model names to .fmu files and must hold every model of
    :func:`fmu_system` (the block FMUs too).
    """
    system = fmu_system(scenario)
    models = sorted({c.model for c in system.components})
    descriptions = {m: read_model_description(str(fmu_paths[m])) for m in models}
    document = system_structure(scenario, system, descriptions)
    with atomic_path(out_path) as tmp:
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as archive:
            archive.writestr("SystemStructure.ssd", document)
            for model in models:
                archive.write(fmu_paths[model], f"resources/{model}.fmu")
    return Path(out_path)


def models_needed(scenario):
    """Model names of the scenario's exported system (to build the block FMUs on demand)."""
    return sorted({c.model for c in fmu_system(scenario).components})
