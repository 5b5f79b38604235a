"""The kinds of FMU a study runs with, by name: the pythonfmu FMUs, the native FMI 2.0 ones and the native
FMI 3.0 ones.  A cluster's FMU set holds one folder of each kind it was given (dask_runner), a sweep
names the kinds its runs use, and a batch of runs is of one kind."""

from hoverfmu.cosim.hover.fmu_store import kind_name

KINDS = {"pythonfmu": (False, 2), "native": (True, 2), "native-fmi3": (True, 3)}
"""name: (native, FMI version)."""


def kind_of(native, fmi=2):
    """The name of the kind of FMU of ``native`` and FMI version ``fmi`` (a key of :data:`KINDS`)."""
    return kind_name(native) if fmi == 2 else f"{kind_name(native)}-fmi{fmi}"


def scenario_kind(scenario):
    """The kind of FMU a scenario runs with (its ``native`` and ``fmi``)."""
    return kind_of(scenario.native, scenario.fmi)
