"""The whole report: :func:`reproduce` runs the sections in the order they are shown (sections 1-12, each
written by its module of this package) and writes report.md, report.html and results.json."""

import os
import threading
import time
from contextlib import contextmanager
from pathlib import Path

from hoverfmu.fmus.kinds import FmuKind

from . import report as writer
from .beyond_the_paper import section_beyond
from .delay_noise import section_delay_noise
from .eigenvalues import section_eigenvalues
from .es_vs_pid import section_es_vs_pid
from .ga_pid import section_ga_pid
from .light_seeking import light_calls, section_light_seeking
from .open_loop import section_open_loop
from .pitching import pitching_calls, section_pitching
from .planner import quick_levels, report_plan
from .report import Report
from .runners import sequential_runner
from .smoothing import section_smoothing
from .species import section_species
from .trajectories import section_amplitude, section_trajectories
from .wdot2 import section_wdot2


def _sections(report, runner, tuner, budget, quick, plan):
    """Every section in the order shown; section 6 only with a ``tuner``.  The work of sections 12 and 13 goes
    to the workers first, behind the rest, to fill their idle moments.  Each one's wall time and CPU time
    (this process's, and the workers' where the runner tells it) go to ``results["section_times_s"]``."""
    timed = _timer(report.results.setdefault("section_times_s", {}), report.workers and report.workers.cpu_s)
    report.prefetch(light_calls(report, quick) + pitching_calls(report, quick))  # independent of the rest
    timed("1 species", section_species, report)
    timed("2 trajectories", section_trajectories, report, quick)
    timed("3 open loop", section_open_loop, report)
    timed("4 amplitude", section_amplitude, report)
    timed("5 es vs pid", section_es_vs_pid, report, runner)
    if tuner is not None:
        timed("6 ga pid", section_ga_pid, report, runner, tuner, budget)
    timed("7 delay noise", section_delay_noise, report, quick)
    timed("8 smoothing", section_smoothing, report)
    timed("9 eigenvalues", section_eigenvalues, report)
    timed("10 wdot2", section_wdot2, report, runner)
    timed("11 beyond", section_beyond, report, runner, plan, quick)
    timed("12 light seeking", section_light_seeking, report, quick)
    timed("13 pitching", section_pitching, report, quick)


def _timer(times, workers_cpu_s=None):
    """A caller of a section that stores its {"wall": s, "cpu": s of this process, "workers_cpu": s of the
    workers' (with ``workers_cpu_s()``, their CPU time so far)} as ``times[label]``: the machine is shared, and
    CPU times say what a section costs whatever the load."""
    def timed(label, section, *args):
        wall, cpu = time.perf_counter(), time.process_time()
        workers = workers_cpu_s() if workers_cpu_s else None
        section(*args)
        times[label] = {"wall": time.perf_counter() - wall, "cpu": time.process_time() - cpu}
        if workers_cpu_s:
            times[label]["workers_cpu"] = workers_cpu_s() - workers
    return timed


@contextmanager
def _load_samples(results, every_s=10.0):
    """The 1-minute load average every ``every_s`` s while the block runs, as results["load_average"] =
    [least, mean, most] (the machine is shared: times are read beside it)."""
    samples, done = [os.getloadavg()[0]], threading.Event()

    def sample():
        while not done.wait(every_s):
            samples.append(os.getloadavg()[0])
    thread = threading.Thread(target=sample, daemon=True)
    thread.start()
    try:
        yield
    finally:
        done.set()
        thread.join()
        samples.append(os.getloadavg()[0])
        results["load_average"] = [min(samples), sum(samples) / len(samples), max(samples)]


def reproduce(out, quick=False, runner=sequential_runner, tuner=None, budget="none", kind=FmuKind.PYTHONFMU,
              study_kind=None, plan=None, expected=None, levels=None):
    """Regenerate every table and figure into ``out``; return the results dict.

    ``runner(scenarios, name) -> summaries`` evaluates the grids (``name``
    labels each; :func:`.runners.dask_runner`: the sweep engine on Dask,
    resumable; its ``workers``, when it has them, also run the sections'
    direct runs in parallel: :meth:`.report.Report.compute`); ``tuner(species, w0) -> TuningResult`` is the authors' GA
    (:func:`.runners.dask_tuner`; None: no section 6), ``budget`` a sentence
    saying how much it was allowed (:func:`.planner.budget_text`).
    ``kind``: the FmuKind of the co-simulations of the report, the runner's
    and the direct ones; ``study_kind``: that of section 11's and the GA's
    (None: ``kind``; :func:`.planner.study_kind`).  The runner must have
    the FMUs of both kinds used.  ``plan``: section 11's
    :class:`.planner.BeyondPlan` and ``levels`` its quick resolutions
    (None: :func:`.planner.report_plan` and :func:`.planner.quick_levels`
    of ``quick`` and the study kind); ``expected``
    (:func:`.planner.expected_duration`), when given, is reported beside
    the measured times.  Sections are added in the order they are shown.
    """
    started = time.perf_counter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    report = Report(out, kind=FmuKind.named(kind), study_kind=study_kind and FmuKind.named(study_kind),
                    workers=getattr(runner, "workers", None))
    report.results["expected"] = expected
    if plan is None:
        plan, levels = report_plan(quick, report.study_kind), quick_levels(report.study_kind) if quick else None
    report.results["plan_levels"] = levels
    with _load_samples(report.results):
        _sections(report, runner, tuner, budget, quick, plan)
    elapsed = time.perf_counter() - started
    report.results["elapsed_s"] = elapsed
    report.results["quick"] = quick
    report.results["native"] = report.kind.native
    report.results["fmi"] = report.kind.fmi
    report.results["study_native"] = report.study_kind.native
    writer.write(report, elapsed, quick, budget)
    return report.results
