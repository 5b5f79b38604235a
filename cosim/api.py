"""Python API: run a scenario by co-simulation or by the reference solver.

>>> from cosim import Scenario, run
>>> result, summary = run(Scenario(species="hawkmoth", controller="pid", t_end=20.0))
>>> round(summary["overshoot_pct"])          # doctest: +SKIP
770
"""

from cosim.execution import simulate
from cosim.fmu_store import fmu_paths
from cosim.metrics import summarize
from cosim.scenario import build_system, resolve


def _frequency(scenario):
    return resolve(scenario)[0]["f"]


def run(scenario, fmu_dir=None, progress=None):
    """Co-simulate ``scenario`` with the FMUs; return (RunResult, summary dict).

    ``fmu_dir`` is a folder holding the three .fmu files (default: the build
    cache, built on first use).  ``progress(steps_done)`` is called every
    1000 steps.
    """
    result = simulate(build_system(scenario), fmu_paths(fmu_dir), scenario.step, scenario.t_end,
                      scenario.record_every, progress)
    return result, summarize(result, _frequency(scenario))


def reference(scenario, **solver_options):
    """Solve ``scenario`` with the monolithic reference solver; return (RunResult, summary)."""
    from cosim.reference_solver import reference_solve

    result = reference_solve(scenario, **solver_options)
    return result, summarize(result, _frequency(scenario))
