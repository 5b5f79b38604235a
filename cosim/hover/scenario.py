"""Scenarios: the user-facing description of one run, and the set-up it resolves to.

A :class:`Scenario` holds the options of ``hoverfmu run`` (also readable from
a TOML file).  It is resolved once, when it is made, into a :class:`Setup`:
the plant's and the controller's FMU parameters, the flapping frequency, what
is measured and the system of FMUs and blocks.  The co-simulation, the
reference solver and the metrics all take that one set-up, so they always
simulate the same case.  Parameters are checked against the models' declared
variable tables (``fmus/common/variables.py``), the same checks the FMUs make.
"""

from dataclasses import asdict, dataclass, field, fields, replace
from math import isfinite
from pathlib import Path
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

from hoverfmu.cosim.hover import controller_fmu as foreign
from hoverfmu.cosim.hover import paper
from hoverfmu.cosim.master.functions import GaussianNoise, SquaredDeviation, TransportDelay
from hoverfmu.cosim.master.step_control import check_tolerance
from hoverfmu.cosim.master.system import Component, Connection, SystemDescription
from hoverfmu.cosim.master.system_files import read_toml
from hoverfmu.fmus.common import light, physics
from hoverfmu.fmus.common.species import COEFFICIENT_SETS, SPECIES, species_parameters
from hoverfmu.fmus.common.species import OBJECTIVES as PUBLISHED_OBJECTIVES
from hoverfmu.fmus.common.variables import value_error
from hoverfmu.fmus.errors import InputError
from hoverfmu.fmus.kinds import FMI_VERSIONS, FmuKind
from hoverfmu.fmus.models import model_class
from hoverfmu.fmus.models import parameters as declared_parameters

CONTROLLERS = ("es", "pid", "open-loop")
OBJECTIVES = PUBLISHED_OBJECTIVES + ("lift", "light")
"""z2: J = z^2; wdot2: J = w_dot^2; lift: J = (L/(m g) - 1)^2, the objective the paper's
LaTeX source keeps in a comment, measured by a function block on plant.lift_to_weight and
fed to the controller's external input J_in (a, K as for wdot2: Table III has no column);
light: J = the intensity of a point light at altitude light_z, measured by the LightSensor FMU on
plant.z and fed to J_in, which ES maximises (a as for z2, K = light.matched_es_gain of K_z2)."""
WIRINGS = ("harmonic", "tau")
PID_GAIN_SETS = ("hand", "ga")
DEFAULT_STEP = 2e-3
"""Default communication step of ES and open loop, s: the largest tried that keeps
every species within 0.1 % of the reference with the harmonic wiring (docs/verification.md)."""
DEFAULT_STEPS = {"es": DEFAULT_STEP, "open-loop": DEFAULT_STEP, "pid": 2.5e-4}
"""PID: the paper's GA-optimal gains (25x the hand-tuned ones) make U move within a
step while it is held: max|dz| is 3.6e-2 of max|z| at 2e-3 s, 2.6e-4 at 5e-4 s and
6e-5 at 2.5e-4 s, where w also meets `hoverfmu verify`'s tolerances."""
DEFAULT_FMI = 2
INTERFACES = ("cs", "me")
"""How the plant's FMU runs: Co-Simulation (default), or Model Exchange integrated by the master (the native
plant offers both; hoverfmu.cosim.master.model_exchange)."""
Z_BOUND = 1e3
"""A run whose |z| exceeds this (m) is declared diverged."""

MODEL_OF = {"plant": "FlappingPlant", "es": "EsController", "open-loop": "EsController",
            "pid": "PidController", "light": "LightSensor"}
HARMONIC_INPUTS = ("tau_bias", "tau_sin", "tau_cos")
PLANT_COLUMNS = ("z", "w", "phi", "phi_dot", "w_dot", "lift_to_weight")
CONTROLLER_COLUMNS = {"es": ("tau", "tau_hat", "J"), "open-loop": ("tau", "tau_hat", "J"),
                      "pid": ("tau", "U", "e")}


class ScenarioError(InputError):
    """An invalid scenario option; the message is one line meant for the user."""


@dataclass(frozen=True)
class Scenario:
    """One closed-loop run.  Times in s, w0 in m/s, noise variance in m^2 (on z).

    ``params`` overrides FMU parameters: ``{"plant.kd1": 0.03, "K": 5000}``; a
    bare name must belong to exactly one of plant and controller.
    ``pid_gains`` selects the published PID gains: ``"hand"`` (hawkmoth only,
    paper section III.C) or ``"ga"`` (tab:PID_gains); None picks hand for
    hawkmoth and ga otherwise.  ``native`` runs the native (C) FMUs instead of
    the pythonfmu ones.  ``fmi`` is the FMI version of the FMUs: 2 (default) or
    3, the native FMI 3.0 FMUs (pythonfmu builds FMI 2.0 only, so fmi = 3 makes
    ``native`` True).  ``interface`` "me" runs the plant's FMU as Model Exchange, integrated by the
    master (the native plant offers it), "cs" (default) as Co-Simulation.  ``tolerance`` runs the adaptive
    communication step (hoverfmu.cosim.master.step_control) recorded on the grid of ``step``; None (default)
    the fixed step.  ``tolerance_derivatives`` (with ``tolerance``): the adaptive step's input extrapolation uses
    the FMUs' output derivatives and FMI 2.0 input derivatives where they give them (StepControl.derivatives;
    default False).

    The resolved set-up is :attr:`setup` (made once, with the scenario).
    """

    species: str = "hawkmoth"
    coefficients: str = "default"
    controller: str = "es"
    objective: str = "z2"
    w0: float = 0.2
    t_end: float = 10.0
    step: float | None = None  # None: DEFAULT_STEPS[controller]
    delay: float = 0.0
    noise_var: float = 0.0
    seed: int = 0
    wiring: str = "harmonic"
    record_every: int = 1
    pid_gains: str | None = None
    native: bool = False
    params: dict = field(default_factory=dict)
    fmi: int = DEFAULT_FMI
    controller_fmu: str | None = None
    connect: tuple | None = None
    interface: str = "cs"
    light_z: float | None = None  # objective light: the source's altitude, m (None: light.DEFAULT_LIGHT_Z)
    tolerance: float | None = None  # None: the fixed step; else the adaptive step (step: the recorded grid)
    tolerance_derivatives: bool = False  # the adaptive step: the FMUs' input and output derivatives
    if TYPE_CHECKING:  # set once in __post_init__; at run time not a field (the fields are the options)
        setup: "Setup" = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        _check_choice("species", self.species, SPECIES)
        _check_choice("coefficients", self.coefficients, COEFFICIENT_SETS)
        _check_choice("controller", self.controller, CONTROLLERS)
        _check_choice("objective", self.objective, OBJECTIVES)
        _check_choice("wiring", self.wiring, WIRINGS)
        _check_choice("interface", self.interface, INTERFACES)
        if self.step is None:
            object.__setattr__(self, "step", DEFAULT_STEPS[self.controller])
        self._check_light_z()
        if self.pid_gains is not None:
            _check_choice("pid_gains", self.pid_gains, PID_GAIN_SETS)
        for name in ("w0", "t_end", "step", "delay", "noise_var"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not isfinite(value):
                raise ScenarioError(f"{name} must be a finite number, got {value!r}")
        if self.t_end <= 0:
            raise ScenarioError(f"t_end must be > 0 s, got {self.t_end!r}")
        if self.step <= 0:
            raise ScenarioError(f"step must be > 0 s, got {self.step!r}")
        if self.step > self.t_end:
            raise ScenarioError(f"step ({self.step!r} s) must not exceed t_end ({self.t_end!r} s)")
        if self.delay < 0:
            raise ScenarioError(f"delay must be >= 0 s, got {self.delay!r}")
        if self.noise_var < 0:
            raise ScenarioError(f"noise_var must be >= 0, got {self.noise_var!r}")
        for name in ("seed", "record_every"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int):
                raise ScenarioError(f"{name} must be an integer, got {value!r}")
        if not isinstance(self.native, bool):
            raise ScenarioError(f"native must be true or false, got {self.native!r}")
        if isinstance(self.fmi, bool) or not isinstance(self.fmi, int) or self.fmi not in FMI_VERSIONS:
            raise ScenarioError(f"fmi must be 2 or 3 (the FMI version of the FMUs), got {self.fmi!r}")
        object.__setattr__(self, "native", self.kind.native)  # fmi = 3: the native FMI 3.0 FMUs
        if self.record_every < 1:
            raise ScenarioError(f"record_every must be >= 1, got {self.record_every!r}")
        if self.seed < 0:
            raise ScenarioError(f"seed must be >= 0, got {self.seed!r}")
        steps = self.t_end / self.step
        if abs(steps - round(steps)) > 1e-9 * steps:
            raise ScenarioError(f"t_end ({self.t_end!r} s) must be a whole number of steps ({self.step!r} s)")
        if not isinstance(self.params, dict):
            raise ScenarioError("params must be a table of NAME = VALUE")
        if self.tolerance is not None:
            object.__setattr__(self, "tolerance", check_tolerance(self.tolerance))
        if not isinstance(self.tolerance_derivatives, bool):
            raise ScenarioError(f"tolerance_derivatives must be true or false, got {self.tolerance_derivatives!r}")
        if self.tolerance_derivatives and self.tolerance is None:
            raise ScenarioError("tolerance_derivatives goes with tolerance (the adaptive step's input extrapolation)")
        self._check_controller_fmu()
        object.__setattr__(self, "setup", resolve(self))

    def _check_light_z(self):
        """light_z: a finite number (m) for objective light, where None is light.DEFAULT_LIGHT_Z; else None."""
        if not self.seeks_light:
            if self.light_z is not None:
                raise ScenarioError("light_z is the light source's altitude of objective light (with controller es)")
            return
        value = light.DEFAULT_LIGHT_Z if self.light_z is None else self.light_z
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not isfinite(value):
            raise ScenarioError(f"light_z must be a finite number (m), got {value!r}")
        object.__setattr__(self, "light_z", float(value))

    @property
    def seeks_light(self) -> bool:
        """True for the light-seeking loop: ES with objective light, on hoverfmu's own controller."""
        return self.controller == "es" and self.objective == "light" and self.controller_fmu is None

    def _check_controller_fmu(self):
        """controller_fmu as an absolute path and connect as ('SOURCE=TARGET', ...), or both None."""
        if self.controller_fmu is None:
            if self.connect:
                raise ScenarioError("connect maps the ports of a controller FMU: give controller_fmu "
                                    "(--controller-fmu FILE.fmu) too")
            object.__setattr__(self, "connect", None)
            return
        if not isinstance(self.controller_fmu, (str, Path)) or not str(self.controller_fmu):
            raise ScenarioError(f"controller_fmu must be the path of an .fmu file, got {self.controller_fmu!r}")
        object.__setattr__(self, "controller_fmu", str(Path(self.controller_fmu).expanduser().resolve()))
        pairs = foreign.parse_connect(self.connect or ())
        if not pairs:
            raise ScenarioError("a controller FMU needs its ports mapped onto the loop's: one --connect SOURCE=TARGET "
                                "per connection (e.g. plant.z=controller.altitude, controller.u=plant.tau)")
        # not a field of its own: derived from the options, and checked now
        object.__setattr__(self, "connect", tuple(f"{a}={b}" for a, b in pairs))

    @property
    def kind(self) -> FmuKind:
        """The kind of FMU the scenario runs with (an FmuKind), of ``native`` and ``fmi``."""
        return FmuKind.of(self.native, self.fmi)

    def __reduce__(self):  # pickle the options only; the set-up is resolved again
        return (Scenario, tuple(getattr(self, f.name) for f in fields(self)))

    def to_dict(self) -> dict[str, Any]:
        """The options as a dict; ``fmi`` only when it is not 2, ``interface`` only when it is not "cs" and
        ``tolerance`` only when given (``tolerance_derivatives`` only when true), so
        that what records a scenario (summary.json, the sweep store's run ids, stored traces) stays as it was
        for FMI 2.0 Co-Simulation."""
        options = asdict(self)
        if options["fmi"] == DEFAULT_FMI:
            del options["fmi"]
        if options["interface"] == "cs":  # as it was recorded before Model Exchange ran
            del options["interface"]
        if options["light_z"] is None:  # no light: as it was recorded before the light objective
            del options["light_z"]
        if options["tolerance"] is None:  # the fixed step: as it was recorded before the adaptive one ran
            del options["tolerance"]
        if not options["tolerance_derivatives"]:  # as it was recorded before the derivatives
            del options["tolerance_derivatives"]
        if options["controller_fmu"] is None:  # hoverfmu's own controller: as it was recorded before
            del options["controller_fmu"], options["connect"]
        else:  # one text, so that a sweep's table holds it in one column
            options["connect"] = ", ".join(options["connect"])
        return options

    def with_options(self, **options: Any) -> "Scenario":
        """A copy with the given fields replaced (None values are ignored)."""
        return replace(self, **{k: v for k, v in options.items() if v is not None})


def _plant_interface(scenario):
    """The plant component's interface: None (Co-Simulation, as the FMU offers it) or "me"."""
    return "me" if scenario.interface == "me" else None


def _check_choice(name, value, choices):
    if value not in choices:
        raise ScenarioError(f"unknown {name} {value!r}; choose one of {', '.join(choices)}")


def _controller_table(table, path):
    """{controller_fmu, connect} of a scenario file's [controller_fmu] table: ``path`` (relative to the file)
    and ``connect = ["plant.z=controller.altitude", ...]``."""
    if not isinstance(table, dict):
        raise ScenarioError(f"[controller_fmu] in {path} must be a table: path = \"FILE.fmu\", connect = [...]")
    unknown = sorted(set(table) - {"path", "connect"})
    if unknown:
        raise ScenarioError(f"unknown key(s) {', '.join(unknown)} in [controller_fmu] of {path}; it takes path and "
                            "connect")
    if not isinstance(table.get("path"), str):
        raise ScenarioError(f"[controller_fmu] in {path} needs path = \"FILE.fmu\" (relative to the file)")
    return {"controller_fmu": str(Path(path).parent / table["path"]), "connect": table.get("connect")}


def load_scenario(path: str | Path, **overrides: Any) -> Scenario:
    """Read a TOML scenario file; ``overrides`` (CLI flags) win over its values."""
    table = read_toml(path, "scenario")
    if "controller_fmu" in table:
        table.update(_controller_table(table.pop("controller_fmu"), path))
    known = {f.name for f in fields(Scenario)}
    unknown = sorted(set(table) - known)
    if unknown:
        raise ScenarioError(f"unknown option(s) in {path}: {', '.join(unknown)}")
    params = table.get("params", {})
    if not isinstance(params, dict):
        raise ScenarioError(f"invalid scenario file {path}: params must be a table of NAME = VALUE")
    params = {**params, **(overrides.pop("params", None) or {})}
    table.update({k: v for k, v in overrides.items() if v is not None})
    table["params"] = params
    try:
        return Scenario(**table)
    except TypeError as error:
        raise ScenarioError(f"invalid scenario file {path}: {error}") from None


# --- the set-up -------------------------------------------------------------------

@dataclass(frozen=True)
class Setup:
    """A resolved scenario: everything a run needs, computed once.

    ``plant`` and ``controller`` are the FMU parameters (read-only mappings);
    ``frequency`` is the flapping frequency (Hz); ``feedback`` the plant output
    the controller measures and ``feedback_input`` the controller input it
    feeds; ``system`` the :class:`~hoverfmu.cosim.master.system.SystemDescription`; ``sensor`` the
    LightSensor's parameters of the light-seeking loop (None otherwise).
    """

    scenario: Scenario
    plant: MappingProxyType
    controller: MappingProxyType
    controller_model: str
    frequency: float
    feedback: str
    feedback_input: str
    system: SystemDescription
    sensor: MappingProxyType | None = None

    @property
    def models(self) -> tuple[str, ...]:
        """The model names of the system's hoverfmu FMUs (a controller FMU from outside is its own path)."""
        return tuple(dict.fromkeys(c.model for c in self.system.components if not c.model.endswith(".fmu")))

    @property
    def columns(self) -> tuple[str, ...]:
        """Columns of trace.csv after time, identical for co-simulation and reference."""
        if self.scenario.controller_fmu is not None:
            return tuple(self.system.observed)
        sensor = ("intensity",) if self.sensor is not None else ()
        return PLANT_COLUMNS + CONTROLLER_COLUMNS[self.scenario.controller] + sensor + ("sensed",)


def _pid_gains(scenario):
    gains = scenario.pid_gains or ("hand" if scenario.species == "hawkmoth" else "ga")
    if gains == "hand":
        if scenario.species != "hawkmoth":
            raise ScenarioError(f"no hand-tuned PID gains are published for {scenario.species}; "
                                "use pid_gains = 'ga'")
        return paper.HAND_TUNED_PID
    return paper.GA_PID_GAINS[scenario.species]


def _objective_code(name):
    """The EsController's Integer code of an objective name ('z2' -> 1)."""
    return declared_parameters("EsController")["objective"].check.index(name) + 1


def _defaults(scenario):
    """Plant and controller parameters before the user's ``params``."""
    s = species_parameters(scenario.species, scenario.coefficients)
    plant = dict(kd1=s["kd1"], kL=s["kL"], kd2=s["kd2"], kd3=s["kd3"], f=s["f"], g=physics.G,
                 z0=0.0, phi0=0.0, w0=float(scenario.w0), phi_dot0=0.0, smooth_n=0.0,
                 max_substep=1e-4)
    if scenario.controller == "es":
        table = {"lift": "wdot2", "light": "z2"}.get(scenario.objective, scenario.objective)
        a, K = s[f"a_{table}"], s[f"K_{table}"]  # light: K is matched to the sensor in _parameters
        fmu_objective = "external" if scenario.objective in ("lift", "light") else scenario.objective
        controller = dict(a=a, K=K, f=s["f"], objective=_objective_code(fmu_objective), extrapolate=True,
                          tau_hat0=0.0, omega_h=0.0, omega_l=0.0, phase=0.0)
    elif scenario.controller == "open-loop":
        # Open loop = ES with K = 0 at the trim flapping-rate amplitude (docs/conventions.md).
        controller = dict(a=physics.trim_rate_amplitude(s["kL"]), K=0.0, f=s["f"], objective=1,
                          extrapolate=True, tau_hat0=0.0, omega_h=0.0, omega_l=0.0, phase=0.0)
    else:
        kp, ki, kd = _pid_gains(scenario)
        # de/dt from the plant's velocity (a rate sensor), as the reference has it: de/dt = w(t - d)
        controller = dict(kp=kp, ki=ki, kd=kd, z_desired=0.1, I_F=s["I_F"], f=s["f"], U0=0.0,
                          extrapolate=True, rate_input=True)
    return plant, controller


def _convert(name, value, declared):
    """Check a user value against the declared type of the parameter (an Integer choice by code or label)."""
    start = declared.start
    if isinstance(start, int) and not isinstance(start, bool) and isinstance(declared.check, tuple) \
            and isinstance(value, str) and value in declared.check:
        return declared.check.index(value) + 1
    if isinstance(start, bool):
        if isinstance(value, str) and value.lower() in ("true", "false", "1", "0"):
            return value.lower() in ("true", "1")
        if isinstance(value, bool):
            return value
        raise ScenarioError(f"parameter {name} must be true or false, got {value!r}")
    if isinstance(start, str):
        return str(value)
    if isinstance(start, int):
        if isinstance(value, bool) or not (isinstance(value, int) or (isinstance(value, str) and value.isdigit())):
            raise ScenarioError(f"parameter {name} must be an integer, got {value!r}")
        return int(value)
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ScenarioError(f"parameter {name} must be a number, got {value!r}") from None
    if isinstance(value, bool) or not isfinite(number):
        raise ScenarioError(f"parameter {name} must be a finite number, got {value!r}")
    return number


def _sensor_defaults(scenario):
    """The LightSensor's parameters of the light-seeking loop (its source at light_z), or None."""
    if not scenario.seeks_light:
        return None
    return dict(P=light.DEFAULT_POWER, r0=light.DEFAULT_NEAR_FIELD_RADIUS, z_light=scenario.light_z)


def _parameters(scenario, controller_model):
    """(plant, controller, sensor) parameter dicts of a scenario, its ``params`` applied and checked (sensor:
    None without a light)."""
    plant, controller = _defaults(scenario)
    sensor = _sensor_defaults(scenario)
    targets = {"plant": (plant, declared_parameters("FlappingPlant")),
               "controller": (controller, declared_parameters(controller_model))}
    if sensor is not None:
        targets["light"] = (sensor, declared_parameters("LightSensor"))
    given = set()
    for name, value in scenario.params.items():
        if "." in name:
            component, _, variable = name.partition(".")
            if component not in targets or variable not in targets[component][1]:
                raise ScenarioError(f"unknown parameter {name!r}")
            owners = [component]
        else:
            variable = name
            owners = [c for c, (_, declared) in targets.items() if variable in declared]
            if not owners:
                raise ScenarioError(f"unknown parameter {name!r}")
            if len(owners) > 1:
                raise ScenarioError(f"parameter {name!r} is ambiguous; write plant.{name} or controller.{name}")
        if owners[0] == "light" and variable == "z_light":
            raise ScenarioError("the light's altitude is light_z (--light-z), not a parameter")
        values, declared = targets[owners[0]]
        values[variable] = _convert(name, value, declared[variable])
        given.add((owners[0], variable))
    for values, declared in targets.values():  # the FMUs' own checks (fmus/common/variables.py)
        for variable, value in values.items():
            why = value_error(declared[variable], value)
            if why is not None:
                raise ScenarioError(why)
    if sensor is not None and ("controller", "K") not in given:
        K_z2 = species_parameters(scenario.species, scenario.coefficients)["K_z2"]
        controller["K"] = light.matched_es_gain(K_z2, sensor["P"], sensor["r0"])
    return plant, controller, sensor


def _feedback(scenario):
    """(plant output measured, controller input fed): z, w_dot (J = wdot^2) or lift_to_weight (lift)."""
    if scenario.controller != "es" or scenario.objective == "z2":
        return "z", "z"
    if scenario.objective == "wdot2":
        return "w_dot", "w_dot"
    if scenario.objective == "light":  # the LightSensor's output (it reads plant.z)
        return "intensity", "J_in"
    return "lift_to_weight", "J_in"


def _split_params(scenario, plant_declared):
    """(plant params, controller FMU params) of a scenario with a controller FMU: 'plant.X', 'controller.X', or a
    bare name, the plant's when it declares one."""
    plant, controller = {}, {}
    for name, value in scenario.params.items():
        component, dot, variable = name.partition(".")
        if dot and component == "plant":
            if variable not in plant_declared:
                raise ScenarioError(f"unknown parameter {name!r}")
            plant[variable] = value
        elif dot and component == "controller":
            controller[variable] = value
        elif dot:
            raise ScenarioError(f"unknown parameter {name!r}: write plant.NAME or controller.NAME")
        elif name in plant_declared:
            plant[name] = value
        else:
            controller[name] = value
    return plant, controller


def _resolve_controller_fmu(scenario):
    """The :class:`Setup` of a scenario whose controller is an FMU from outside
    (hoverfmu.cosim.hover.controller_fmu)."""
    plant_declared = declared_parameters("FlappingPlant")
    plant, _ = _defaults(scenario)
    given_plant, given_controller = _split_params(scenario, plant_declared)
    for name, value in given_plant.items():
        plant[name] = _convert(f"plant.{name}", value, plant_declared[name])
    for name, value in plant.items():
        why = value_error(plant_declared[name], value)
        if why is not None:
            raise ScenarioError(why)
    fmi, description = foreign.read_description(scenario.controller_fmu)
    pairs = foreign.parse_connect(scenario.connect)
    plant_ports = {v.name: v.causality for v in model_class("FlappingPlant").VARIABLES}
    foreign.check_mapping(pairs, scenario.controller_fmu, description, plant_ports)
    controller = foreign.parameters(given_controller, fmi, description)
    observed = {c: f"plant.{c}" for c in PLANT_COLUMNS}
    observed.update(foreign.recorded(pairs, fmi, description))
    system = SystemDescription(
        components=(Component("plant", "FlappingPlant", dict(plant), interface=_plant_interface(scenario)),
                    Component("controller", scenario.controller_fmu, controller)),
        connections=foreign.connections(pairs, scenario.delay, scenario.noise_var, scenario.seed),
        observed=observed, bounds={"plant.z": Z_BOUND})
    sensed = observed.get("sensed", "")
    return Setup(scenario, MappingProxyType(plant), MappingProxyType(controller), scenario.controller_fmu,
                 plant["f"], "z", sensed.partition(".")[2], system)


def resolve(scenario):
    """The :class:`Setup` of a scenario (``Scenario.setup`` holds it; call this only to rebuild one)."""
    if scenario.controller_fmu is not None:
        return _resolve_controller_fmu(scenario)
    controller_model = MODEL_OF[scenario.controller]
    plant, controller, sensor = _parameters(scenario, controller_model)
    feedback, feedback_input = _feedback(scenario)
    system = _system(scenario, plant, controller, controller_model, feedback, feedback_input, sensor)
    return Setup(scenario, MappingProxyType(plant), MappingProxyType(controller), controller_model,
                 plant["f"], feedback, feedback_input, system, None if sensor is None else MappingProxyType(sensor))


# --- system -----------------------------------------------------------------

def _system(scenario, plant, controller, controller_model, feedback, feedback_input, sensor=None):
    """The system of FMUs and blocks: plant, controller, wiring, delay, noise, sensor (the light-seeking loop:
    plant.z -> the LightSensor FMU, whose intensity goes through the delay and the noise to the controller)."""
    blocks = []
    if scenario.delay > 0:
        blocks.append(TransportDelay(float(scenario.delay)))
    if scenario.noise_var > 0:
        blocks.append(GaussianNoise(float(scenario.noise_var), scenario.seed))
    if feedback == "lift_to_weight":
        blocks.append(SquaredDeviation(1.0))  # the sensor: J = (L/(m g) - 1)^2
    actuation = HARMONIC_INPUTS if scenario.wiring == "harmonic" else ("tau",)
    source = "light" if sensor is not None else "plant"
    connections = (Connection(f"{source}.{feedback}", f"controller.{feedback_input}", tuple(blocks)),)
    if sensor is not None:
        connections = (Connection("plant.z", "light.z"),) + connections
    if scenario.controller == "pid" and controller["rate_input"]:
        # the velocity sensor shares the transport delay, not the altitude sensor's noise
        delay = tuple(b for b in blocks if isinstance(b, TransportDelay))
        connections += (Connection("plant.w", "controller.z_dot", delay),)
    connections += tuple(Connection(f"controller.{v}", f"plant.{v}") for v in actuation)
    observed = {c: f"plant.{c}" for c in PLANT_COLUMNS}
    observed.update({c: f"controller.{c}" for c in CONTROLLER_COLUMNS[scenario.controller]})
    sensors = ()
    if sensor is not None:
        observed["intensity"] = "light.intensity"
        sensors = (Component("light", MODEL_OF["light"], dict(sensor)),)
    observed["sensed"] = f"controller.{feedback_input}"
    return SystemDescription(
        components=(Component("plant", "FlappingPlant", dict(plant), interface=_plant_interface(scenario)),
                    *sensors, Component("controller", controller_model, dict(controller))),
        connections=connections, observed=observed, bounds={"plant.z": Z_BOUND})
