"""hoverfmu's co-simulation side, in layers that import only downward.

``master`` is a generic fixed-step FMI 2.0 co-simulation master, split as in
libcosim (system, slave, algorithm, functions, observers, execution);
``hover`` maps the study's options to systems of FMUs (scenarios), solves the
same loops monolithically (the reference solver) and computes metrics;
``verification`` holds the stored traces and ``verify``; ``studies`` the
sweeps on Dask, tuning, stability, ``reproduce`` and the studies beyond the
paper; ``cli`` is the command line.
"""

from hoverfmu.cosim.hover.api import reference, run
from hoverfmu.cosim.hover.scenario import Scenario, ScenarioError, load_scenario

__all__ = ["Scenario", "ScenarioError", "load_scenario", "reference", "run"]
