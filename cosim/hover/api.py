"""Python API: run a scenario by co-simulation or by the reference solver.

>>> from hoverfmu.cosim import Scenario, run
>>> result, summary = run(Scenario(species="hawkmoth", controller="pid", t_end=20.0))
>>> round(summary["overshoot_pct"])          # doctest: +SKIP
770
"""

from collections.abc import Callable
from pathlib import Path
from typing import Any, cast

from hoverfmu.cosim.hover.fmu_store import fmu_paths, variable_orders
from hoverfmu.cosim.hover.metrics import summarize
from hoverfmu.cosim.hover.scenario import Scenario
from hoverfmu.cosim.master.execution import SlavePool, simulate
from hoverfmu.cosim.master.outcome import RunResult
from hoverfmu.cosim.master.step_control import StepControl


def run(scenario: Scenario, fmu_dir: str | Path | None = None, progress: Callable[[int], None] | None = None,
        pool: SlavePool | None = None) -> tuple[RunResult, dict[str, Any]]:
    """Co-simulate ``scenario`` with the FMUs; return (RunResult, summary dict).

    ``fmu_dir`` is a folder holding the .fmu files (default: the build cache,
    built on first use; ``scenario.kind`` picks the kind).  ``progress(steps_done)``
    is called every 1000 steps.  ``pool``: a
    :class:`~hoverfmu.cosim.master.execution.SlavePool` holding the FMUs loaded (many runs
    in one process).  ``scenario.tolerance``: the adaptive step (``scenario.tolerance_derivatives``: with the
    FMUs' input and output derivatives), its counts in the summary
    (``communication_steps``, ``rejected_steps``, ``smallest_step_s``, ``largest_step_s``).
    """
    setup = scenario.setup
    paths = fmu_paths(fmu_dir, setup.models, scenario.kind)
    step = cast(float, scenario.step)  # None only before __post_init__ gives the controller's default step
    # hoverfmu's controllers extrapolate their sensed input over the step themselves: theirs is held as it is
    held = ("controller",) if scenario.controller_fmu is None else ()
    control = None if scenario.tolerance is None else StepControl(scenario.tolerance, held=held,
                                                                  derivatives=scenario.tolerance_derivatives,
                                                                  variable_orders=variable_orders)
    result = simulate(setup.system, paths, step, scenario.t_end, scenario.record_every, progress, pool,
                      control=control)
    summary = summarize(result, setup)
    if result.step_control is not None:
        summary.update(result.step_control)
    return result, summary


def reference(scenario: Scenario, **solver_options: Any) -> tuple[RunResult, dict[str, Any]]:
    """Solve ``scenario`` with the monolithic reference solver; return (RunResult, summary)."""
    from hoverfmu.cosim.hover.reference_solver import reference_solve
    from hoverfmu.cosim.hover.scenario import ScenarioError

    if scenario.controller_fmu is not None:
        raise ScenarioError("the reference solver solves hoverfmu's own controllers' equations; a controller FMU "
                            "from outside has none it can solve (co-simulate it with run)")

    result = reference_solve(scenario.setup, **solver_options)
    return result, summarize(result, scenario.setup)
