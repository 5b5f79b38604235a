"""The report writer: :class:`Report` (sections, figures, results), the table and number helpers every
section uses, matplotlib's headless pyplot, and the report's markdown, HTML and results.json.

It writes no section itself; the header of report.md (command, date, duration, machine, FMU kinds, budget)
is :func:`markdown_text`'s.
"""

import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hoverfmu.cosim.hover.results import atomic_path, save_figure, write_json
from hoverfmu.cosim.hover.scenario import Scenario
from hoverfmu.fmus.kinds import FmuKind


@dataclass
class Report:
    """Markdown sections, figures and machine-readable results being assembled.

    Sections are shown in the order they are added.  ``kind`` is the FmuKind
    of the report's co-simulations (:meth:`scenario`); ``study_kind`` that of
    section 11's and the GA's (None: the same), which a quick report with the
    pythonfmu kind runs with the native FMUs (:func:`.planner.study_kind`).
    ``workers`` (:class:`.runners.WorkerCalls`: ``submit(calls, priority)``
    -> futures, ``gather(futures)``) carry out :meth:`compute` in parallel;
    None: one call after the other in this process.
    """

    out: Path
    kind: FmuKind = FmuKind.PYTHONFMU
    sections: list = field(default_factory=list)
    results: dict = field(default_factory=dict)
    study_kind: FmuKind | None = None
    workers: object = None
    _traces: dict = field(default_factory=dict, repr=False)
    _sent: dict = field(default_factory=dict, repr=False)

    def __post_init__(self):
        if self.study_kind is None:
            self.study_kind = self.kind

    def compute(self, calls):
        """``[function(place, *args) for function, args in calls]``, in order: on the :attr:`workers` at once
        (those :meth:`prefetch` sent already only collected), else here.  Each ``function`` is a module-level
        function (it travels by name); ``place`` (:class:`Place`) gives it the FMUs and the FMU pool of where it
        runs."""
        calls = [(function, tuple(args)) for function, args in calls]
        if self.workers is None:
            return [function(HERE, *args) for function, args in calls]
        keys = [_call_key(call) for call in calls]
        missing = [(key, call) for key, call in dict(zip(keys, calls)).items() if key not in self._sent]
        self._sent.update(zip((key for key, _ in missing), self.workers.submit([c for _, c in missing])))
        futures = {key: self._sent.pop(key) for key in dict.fromkeys(keys)}
        return self.workers.gather([futures[key] for key in keys])

    def prefetch(self, calls):
        """Send ``calls`` (see :meth:`compute`) to the :attr:`workers` now, behind everything sent later: they
        fill the workers' idle moments (this process drawing figures, a batch's last runs) until a section
        collects them with :meth:`compute`.  Without workers, nothing: :meth:`compute` runs them when asked."""
        if self.workers is not None:
            calls = [(function, tuple(args)) for function, args in calls]
            self._sent.update(zip(map(_call_key, calls), self.workers.submit(calls, priority=-1)))

    def runs(self, scenarios):
        """[(RunResult, summary)] of ``scenarios`` (:meth:`compute`: in parallel on the workers), each distinct
        scenario co-simulated once per report: sections that show the same run share it."""
        from hoverfmu.cosim.studies.sweep import run_id

        keys = [run_id(s) for s in scenarios]
        missing = {k: s for k, s in zip(keys, scenarios) if k not in self._traces}
        self._traces.update(zip(missing, self.compute([(co_simulate, (s,)) for s in missing.values()])))
        return [self._traces[k] for k in keys]

    def run(self, scenario):
        """(RunResult, summary) of one scenario (:meth:`runs`)."""
        return self.runs([scenario])[0]

    def add(self, title, *paragraphs):
        self.sections.append((title, list(paragraphs)))

    def scenario(self, **options):
        """A :class:`Scenario` of the report's FMU kind."""
        return Scenario(native=self.kind.native, fmi=self.kind.fmi, **options)

    def study_scenario(self, **options):
        """A :class:`Scenario` of the :attr:`study_kind` (the kind of the grids of sections 5, 6 and 11-13)."""
        return Scenario(native=self.study_kind.native, fmi=self.study_kind.fmi, **options)

    def figure(self, name, fig):
        save_figure(fig, self.out / name, dpi=80)
        return f"![{name}]({name})"


def _call_key(call):
    """What identifies a call of :meth:`Report.compute`: its function's name and its arguments' repr (Scenarios,
    kinds and numbers, whose reprs say all they hold)."""
    function, args = call
    return function.__module__, function.__qualname__, repr(args)


@dataclass(frozen=True)
class Place:
    """Where a function of :meth:`Report.compute` runs: ``fmu_dir(kind)`` the folder of the FMUs of a kind there
    (None: the build cache) and ``pool`` the SlavePool of FMUs kept loaded there (None: none)."""

    fmu_dir: Callable = lambda kind: None
    pool: object = None


HERE = Place()
"""This process: the FMUs of the build cache, loaded afresh for each run."""


def thinned_run(place, scenario, every):
    """(summary, (t, z) at every ``every``-th recorded point) of ``scenario`` co-simulated at ``place``: a long
    run's figure without its whole trace."""
    result, summary = co_simulate(place, scenario)
    return summary, (result.column("time")[::every], result.column("z")[::every])


def co_simulate(place, scenario):
    """(RunResult, summary) of ``scenario`` co-simulated at ``place`` (:meth:`Report.runs`)."""
    from hoverfmu.cosim.hover import api

    if place.pool is None:
        return api.run(scenario, place.fmu_dir(scenario.kind))
    return api.run(scenario, place.fmu_dir(scenario.kind), pool=place.pool)


def table(header, rows):
    """A markdown table from a header tuple and row tuples (floats formatted by the caller)."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def difference(ours, theirs):
    """Relative difference in percent, as text ('' when either is missing)."""
    if ours is None or theirs is None or theirs == 0 or not np.isfinite(ours):
        return ""
    return f"{100 * (ours - theirs) / abs(theirs):+.1f} %"


def fmt(value, spec=".4g"):
    """``value`` formatted with ``spec``; "n/a" for None or a non-finite float."""
    return "n/a" if value is None or (isinstance(value, float) and not np.isfinite(value)) else format(value, spec)


def pyplot():
    """matplotlib.pyplot on the Agg backend (figures are written to files, never shown)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def thin(t, *columns, points=4000):
    """``t`` and ``columns`` keeping every n-th sample, about ``points`` of them: lighter figures."""
    every = max(1, len(t) // points)
    return (t[::every],) + tuple(c[::every] for c in columns)


def span(values, spec=".1f"):
    """"least-most" of the values that are not None, as text ("n/a" if none)."""
    finite = [v for v in values if v is not None]
    return f"{fmt(min(finite), spec)}-{fmt(max(finite), spec)}" if finite else "n/a"


def outcome_text(cell):
    """A cell of a section-11 grid (``hoverfmu.cosim.studies.beyond``: status, diverged_at_s,
    settling_time_s, final_z) as text."""
    if cell["status"] == "diverged":
        return f"diverged at {fmt(cell['diverged_at_s'], '.4g')} s"
    if cell["status"] == "settled":
        return f"settled ({fmt(cell['settling_time_s'], '.3g')} s), z = {fmt(cell['final_z'], '.4f')} m"
    return cell["status"] + ("" if cell["final_z"] is None else f", final z = {fmt(cell['final_z'], '.4f')} m")


def _machine():
    """The machine line of the report's header: system, architecture, usable cores, Python."""
    import os
    import platform

    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:
        cores = os.cpu_count()
    return f"{platform.system()} {platform.machine()}, {cores} cores, Python {platform.python_version()}"


def _load_text(report):
    """The load average of the run (``results["load_average"]``) for the header, "" if not sampled."""
    loads = report.results.get("load_average")
    return "" if not loads else f"; load average {loads[0]:.1f}-{loads[2]:.1f} during the run"


def markdown_text(report, elapsed, quick, budget):
    """report.md: a header (the command, the date, ``elapsed`` s, the machine, the FMU kinds, the GA's
    ``budget`` sentence), then each section in the order added."""
    from datetime import datetime, timezone

    options = {FmuKind.PYTHONFMU: "", FmuKind.NATIVE: " --native", FmuKind.NATIVE_FMI3: " --fmi 3"}
    command = f"hoverfmu reproduce{' --quick' if quick else ''}{options[report.kind]}"
    kind = report.kind.label.replace("native", "native (C)")
    kinds = (f"every co-simulation with the {kind} FMUs" if report.study_kind.native == report.kind.native else
             f"the co-simulations of sections 2-4 and 7-10 with the {kind} FMUs, those of section 5, the GA's "
             "(section 6) and those of sections 11-13 with the native (C) FMUs, which compute the same "
             "trajectories bit for bit (tests/test_native.py) about 30 times faster, so that the quick report "
             "stays quick")
    expected = report.results.get("expected")
    took = f"in {elapsed / 60:.1f} min" + ("" if not expected else
                                            f" (expected before it started: {expected['total_s'] / 60:.1f} min)")
    lines = ["# hoverfmu: the paper's results, reproduced", "",
             f"Generated by `{command}` on {datetime.now(timezone.utc):%Y-%m-%d} {took} "
             f"({_machine()}{_load_text(report)}), {kinds}. Optimiser budget: {budget}. Every table "
             "shows the paper's value beside ours; every figure is ours; sections 5b and 11 are ours alone.", ""]
    for title, paragraphs in report.sections:
        lines += [f"## {title}", ""]
        for paragraph in paragraphs:
            lines += [paragraph, ""]
    return "\n".join(lines)


def html_text(markdown_text):
    """report.html: ``markdown_text`` rendered, with its tables, in one page."""
    import markdown

    body = markdown.markdown(markdown_text, extensions=["tables"])
    style = ("body{font-family:sans-serif;max-width:1100px;margin:2em auto;line-height:1.4}"
             "table{border-collapse:collapse;font-size:85%}td,th{border:1px solid #ccc;padding:2px 6px}"
             "img{max-width:100%}")
    return f"<!DOCTYPE html>\n<html><head><meta charset='utf-8'><title>hoverfmu report</title>" \
           f"<style>{style}</style></head><body>\n{body}\n</body></html>\n"


def write(report, elapsed, quick, budget):
    """report.md, report.html and results.json into ``report.out``, each file written atomically."""
    text = markdown_text(report, elapsed, quick, budget)
    with atomic_path(report.out / "report.md") as tmp:
        tmp.write_text(text)
    with atomic_path(report.out / "report.html") as tmp:
        tmp.write_text(html_text(text))
    write_json(report.out / "results.json", json.loads(json.dumps(report.results, default=float)))
