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
    tolerance = 1e-4         # optional: the adaptive step, recorded on the grid of step
    tolerance_derivatives = true  # optional, with tolerance: the FMUs' input and output derivatives (default false)

    [components.plant]       # evaluated in the order listed
    fmu = "fmus/FlappingPlant.fmu"          # relative to this file
    parameters = { w0 = 0.3 }
    interface = "me"         # optional: Model Exchange, integrated by the master; "cs" (default where offered)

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
(hoverfmu.cosim.master.ssp; docs/master.md: what is read, what is refused, and where fmpy runs it
otherwise).  Writing a run's results is the layer above's (hoverfmu.cosim.hover.results).
"""

import math
import tomllib
from collections.abc import Iterable
from pathlib import Path

from hoverfmu.cosim.master.functions import GaussianNoise, TransportDelay
from hoverfmu.cosim.master.loaded_system import (
    LoadedSystem,
    SystemFileError,
    component_descriptions,
    default_record,
    with_parameters,
)
from hoverfmu.cosim.master.ssp import load_ssp
from hoverfmu.cosim.master.step_control import check_tolerance
from hoverfmu.cosim.master.system import Component, Connection, InvalidSystemError, SystemDescription
from hoverfmu.fmus.errors import InputError


def read_toml(path, what):
    """The table of a TOML file (``what``: "scenario", "sweep", "system": its kind, for the message); any problem
    is an :class:`~hoverfmu.fmus.errors.InputError` with a one-line message."""
    try:
        with open(path, "rb") as handle:
            return tomllib.load(handle)
    except FileNotFoundError:
        raise InputError(f"{what} file not found: {path}") from None
    except IsADirectoryError:
        raise InputError(f"{what} file is a folder: {path}") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as error:
        raise InputError(f"malformed {what} file {path}: {error}") from None
    except OSError as error:
        raise InputError(f"cannot read {what} file {path}: {error.strerror}") from None


def is_system_file(path: str | Path) -> bool:
    """True for an .ssp file, or a TOML file with a [components] table (a scenario file has none)."""
    path = Path(path)
    if path.suffix.lower() in (".ssp", ".ssd"):
        return True
    if path.suffix.lower() != ".toml" or not path.is_file():
        return False
    try:
        return "components" in read_toml(path, "system")
    except InputError:
        return False


def load_system(path: str | Path, step: float | None = None, t_end: float | None = None,
                record_every: int | None = None, params: Iterable[tuple[str, str]] = (),
                tolerance: float | None = None, tolerance_derivatives: bool | None = None) -> LoadedSystem:
    """The :class:`LoadedSystem` of a TOML or SSP file; ``step``, ``t_end``, ``record_every``, ``tolerance`` and
    ``tolerance_derivatives`` (the command line's) win over the file's, ``params`` [("component.name", text)] over
    its parameters.

    Raises :class:`SystemFileError` when the file is wrong or incomplete (no step, no stop time).
    """
    path = Path(path)
    loaded = load_ssp(path) if path.suffix.lower() in (".ssp", ".ssd") else load_toml_system(path)
    try:
        if step is not None:
            loaded.step, loaded.step_from = step, "--step"
        loaded.t_end = t_end if t_end is not None else loaded.t_end
        loaded.record_every = record_every if record_every is not None else loaded.record_every
        if tolerance is not None:
            loaded.tolerance = _tolerance(tolerance, "--tolerance")
        if tolerance_derivatives is not None:
            loaded.tolerance_derivatives = tolerance_derivatives
        if loaded.tolerance_derivatives and loaded.tolerance is None:
            raise SystemFileError(f"{path.name}: tolerance_derivatives goes with a tolerance (the adaptive step)")
        if loaded.step is None and loaded.t_end is not None:
            loaded.step, loaded.step_from = default_step(loaded)
        _check_experiment(loaded)
        if params:
            loaded.system = with_parameters(loaded.system, loaded.fmu_paths, params)
        return loaded
    except BaseException:
        loaded.close()
        raise


def default_step(loaded):
    """(step s, where it comes from) of a system file that names none: the smallest DefaultExperiment stepSize of
    its FMUs that divides the stop time, else fmpy's choice for the stop time (``auto_interval``: a round step
    giving 500 to 1000 steps; the stop time / 500 when that does not divide it)."""
    from fmpy.util import auto_interval

    from hoverfmu.cosim.master.fmu_files import model_description

    t_end, steps = loaded.t_end, []
    for component in loaded.system.components:
        path = loaded.fmu_paths.get(component.model, component.model)
        try:
            default = model_description(path).defaultExperiment
        except Exception:  # an unreadable FMU: the system check says so, in its words
            continue
        if default is not None and default.stepSize and float(default.stepSize) > 0:
            steps.append((float(default.stepSize), component.name))
    for step, name in sorted(steps, key=lambda found: found[0]):  # the first component of the smallest step
        if _divides(step, t_end):
            return step, f"the DefaultExperiment stepSize of {name}'s FMU"
    step = float(auto_interval(t_end)) if isinstance(t_end, (int, float)) and t_end > 0 else None
    if step is not None and _divides(step, t_end):
        return step, "fmpy's choice for the stop time"
    return (t_end / 500 if step is not None else None), "the stop time / 500"


def _divides(step, t_end):
    n = round(t_end / step)
    return n >= 1 and abs(n * step - t_end) <= 1e-9 * t_end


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


# --- TOML ------------------------------------------------------------------------------------

TOML_TABLES = ("experiment", "components", "connections", "record", "bounds")
EXPERIMENT_KEYS = ("start_time", "stop_time", "step", "record_every", "tolerance", "tolerance_derivatives")
COMPONENT_KEYS = ("fmu", "parameters", "interface")
INTERFACES = ("cs", "me")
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
    path = Path(path)
    table = read_toml(path, "system")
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
        interface = entry.get("interface")
        if interface is not None and interface not in INTERFACES:
            raise SystemFileError(f"{where}: interface {interface!r}; it is \"cs\" (Co-Simulation) or \"me\" "
                                  "(Model Exchange, integrated by the master)")
        components.append(Component(component_name, str(fmu), dict(parameters), interface))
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
        record = default_record(components, component_descriptions(components, paths))
    try:
        system = SystemDescription(tuple(components), tuple(connections), dict(record), bounds)
    except InvalidSystemError as error:
        raise SystemFileError(f"{name}: {error}") from None
    loaded = LoadedSystem(path, system, paths, experiment.get("step"), experiment.get("stop_time"),
                          experiment.get("record_every", 1))
    if "tolerance" in experiment:
        loaded.tolerance = _tolerance(experiment["tolerance"], f"[experiment] of {name}")
    if "tolerance_derivatives" in experiment:
        value = experiment["tolerance_derivatives"]
        if not isinstance(value, bool):
            raise SystemFileError(f"[experiment] of {name}: tolerance_derivatives must be true or false, got "
                                  f"{value!r}")
        loaded.tolerance_derivatives = value
    return loaded


def _tolerance(value, where):
    try:
        return check_tolerance(value)
    except InputError as error:
        raise SystemFileError(f"{where}: {error}") from None
