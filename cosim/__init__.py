"""hoverfmu's co-simulation side: master, reference solver, scenarios and CLI.

The master is split as in libcosim: ``system`` (description), ``slave`` (one
FMU through fmpy), ``algorithm`` (what happens at a communication point),
``functions`` (delay and noise blocks), ``observers`` (recording) and
``execution`` (the run loop).  ``scenario`` maps user options to a system,
``reference`` solves the same loop monolithically.
"""

from hoverfmu.cosim.hover.api import reference, run
from hoverfmu.cosim.hover.scenario import Scenario, ScenarioError, load_scenario

__all__ = ["Scenario", "ScenarioError", "load_scenario", "reference", "run"]
