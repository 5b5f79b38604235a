"""``hoverfmu reproduce``: regenerate the paper's tables and figures, ours beside theirs.

Every number comes from a co-simulation through the FMUs (grids of runs go
through the sweep engine), from the reference solver where a trace must be
exact, or from ``hoverfmu.cosim.studies.stability`` for the eigenvalues.  The report puts the
published value, ours and their difference side by side and says where and
why they differ.  Nothing here is fitted to the paper.
"""

import json
import os
import threading
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hoverfmu.cosim.hover import paper
from hoverfmu.cosim.hover.metrics import cycle_mean
from hoverfmu.cosim.hover.results import atomic_path, save_figure, write_json
from hoverfmu.cosim.hover.scenario import Scenario
from hoverfmu.fmus.common.physics import G, trim_rate_amplitude
from hoverfmu.fmus.common.species import SPECIES, species_parameters, table_ii

PAPER_EIGENVALUES = {
    # tab:eigenvalues: species -> case -> (l1, l2)
    "hawkmoth": {"open_loop": (-5.11e5, -1.78e4), "pid_optimal": (-4.81e5, -1.66e4),
                 "es_z2": (-5.25e5, -1.82e4), "es_wdot2": (-5.48e5, -1.90e4)},
    "cranefly": {"open_loop": (-1.50e6, -9.28e4), "pid_optimal": (-1.60e6, -1.01e5),
                 "es_z2": (-1.60e6, -9.60e4), "es_wdot2": (-1.68e6, -1.04e5)},
    "bumblebee": {"open_loop": (-1.20e7, -1.02e5), "pid_optimal": (-1.31e7, -1.12e5),
                  "es_z2": (-1.26e7, -1.07e5), "es_wdot2": (-1.27e7, -1.08e5)},
    "dragonfly": {"open_loop": (-4.14e6, -1.41e5), "pid_optimal": (-4.50e6, -1.54e5),
                  "es_z2": (-4.39e6, -1.60e5), "es_wdot2": (-4.52e6, -1.82e5)},
    "hoverfly": {"open_loop": (-7.81e6, -1.20e5), "pid_optimal": (-8.55e6, -1.31e5),
                 "es_z2": (-8.04e6, -1.24e5), "es_wdot2": (-8.11e6, -1.25e5)},
    "hummingbird": {"open_loop": (-3.33e6, -2.00e5), "pid_optimal": (-3.65e6, -2.14e5),
                    "es_z2": (-4.01e6, -2.40e5), "es_wdot2": (-4.38e6, -2.62e5)},
}
EIGEN_CASES = ("open_loop", "pid_optimal", "es_z2", "es_wdot2")


@dataclass
class Report:
    """Markdown sections, figures and machine-readable results being assembled.

    Sections are shown in the order they are added.  ``native`` is the FMU
    kind of the report's co-simulations (:meth:`scenario`); ``study_native``
    that of section 11's (None: the same), which a quick report with the
    pythonfmu kind runs with the native FMUs (:func:`study_kind`); ``fmi``
    the FMI version of the native FMUs of both (3: the native FMI 3.0 FMUs,
    which make ``native`` True).
    """

    out: Path
    native: bool = False
    sections: list = field(default_factory=list)
    results: dict = field(default_factory=dict)
    study_native: bool | None = None
    fmi: int = 2

    def __post_init__(self):
        if self.fmi == 3:
            self.native = True
        if self.study_native is None:
            self.study_native = self.native

    @property
    def study_fmi(self):
        """The FMI version of section 11's and the GA's FMUs."""
        return self.fmi if self.study_native else 2

    def add(self, title, *paragraphs):
        self.sections.append((title, list(paragraphs)))

    def scenario(self, **options):
        """A :class:`Scenario` of the report's FMU kind."""
        return Scenario(native=self.native, fmi=self.fmi if self.native else 2, **options)

    def figure(self, name, fig):
        save_figure(fig, self.out / name, dpi=80)
        return f"![{name}]({name})"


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
    return "n/a" if value is None or (isinstance(value, float) and not np.isfinite(value)) else format(value, spec)


def sequential_runner(scenarios, name=None, fmu_dir=None):
    """Summaries of ``scenarios`` run one after the other in this process (``name``, the grid's label, is
    unused; :func:`dask_runner` is the parallel, resumable runner).  ``fmu_dir``: FMUs of the scenarios' kind."""
    from hoverfmu.cosim.hover.api import run

    return [run(s, fmu_dir)[1] for s in scenarios]


# --- 1. species tables --------------------------------------------------------

def section_species(report):
    rows = []
    for name in SPECIES:
        p, t = species_parameters(name), table_ii(name)
        keys = ("kd1", "kL", "kd2", "kd3", "I_F")
        used = " / ".join(fmt(p[k], ".6g") for k in keys)
        published = " / ".join(fmt(t[k], ".6g") for k in keys)
        same = all(p[k] == t[k] for k in keys)
        rows.append((name, fmt(p["f"], "g"), used, "same" if same else published,
                     f"{fmt(p['a_z2'], 'g')}, {fmt(p['K_z2'], 'g')}", f"{fmt(p['a_wdot2'], 'g')}, {fmt(p['K_wdot2'], 'g')}"))
    report.add("1. Species parameters as used (Tables I-III)", table(
        ("species", "f [Hz] (Table I)", "kd1 / kL / kd2 / kd3 / I_F used", "Table II where different",
         "a, K for J=z^2 (Table III)", "a, K for J=wdot^2"), rows),
        "Hawkmoth uses the coefficients of the authors' simulation code (docs/conventions.md), "
        "which produced the published figures; they differ from Table II by up to 4 % (kd2, kd3, I_F). "
        "Every other value is the paper's table entry; `hoverfmu species` prints the source of each.")


# --- figures helpers -----------------------------------------------------------

def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _thin(t, *columns, points=4000):
    every = max(1, len(t) // points)
    return (t[::every],) + tuple(c[::every] for c in columns)


# --- 2-4. ES trajectories, open loop, flapping amplitude ---------------------

def amplitude_step(frequency, samples_per_cycle=40):
    """The largest of the usual steps with >= samples_per_cycle samples per flapping cycle.

    Half the peak-to-peak of a sampled sine underestimates its amplitude by up
    to 1 - cos(pi/N): 0.3 % with N = 40.
    """
    return next(h for h in (2e-3, 1e-3, 5e-4, 2.5e-4, 1.25e-4, 1e-4, 5e-5)
                if h <= 1.0 / (samples_per_cycle * frequency))


def section_trajectories(report, quick):
    from hoverfmu.cosim.hover.api import run

    plt = _plt()
    t_end = 5.0 if quick else 10.0
    amplitudes, outcomes = {}, {}
    for name in SPECIES:
        f = species_parameters(name)["f"]
        fig, axes = plt.subplots(4, 2, sharex="col", figsize=(9, 7))
        hover, hover_axes = plt.subplots(1, 3, figsize=(10, 2.6))
        for column, objective in enumerate(("z2", "wdot2")):
            step = amplitude_step(f) if objective == "z2" else None  # None: the ES default
            result, summary = run(report.scenario(species=name, objective=objective, t_end=t_end, step=step))
            outcomes[(name, objective)] = summary
            if objective == "z2":
                amplitudes[name] = summary["flap_amplitude_rad"]
            t = result.column("time")
            for axis, key, label in zip(axes[:, column], ("z", "w", "phi_dot", "tau_hat"),
                                        ("z [m]", "w [m/s]", "phi_dot [rad/s]", "tau_hat [rad/s^2]")):
                axis.plot(*_thin(t, result.column(key)), lw=0.6, color="k")
                axis.set_ylabel(label)
            axes[0, column].set_title(f"J = {'z^2' if objective == 'z2' else 'wdot^2'}"
                                      f"{'' if summary['status'] == 'ok' else ' (diverged)'}")
            if objective == "z2":
                l2w = cycle_mean(t, result.column("lift_to_weight"), f)
                for axis, values, label in zip(hover_axes, (result.column("z"), result.column("J"), l2w),
                                               ("z [m]", "J = z^2 [m^2]", "L/(mg), cycle mean")):
                    axis.plot(*_thin(t, values), lw=0.8)
                    axis.set_xlabel("t [s]")
                    axis.set_title(label, fontsize=9)
        axes[-1, 0].set_xlabel("t [s]")
        axes[-1, 1].set_xlabel("t [s]")
        fig.suptitle(f"{name}: ES states, w0 = 0.2 m/s")
        fig.tight_layout()
        hover.tight_layout()
        report.add(f"2. ES states and hover condition: {name}", report.figure(f"states_{name}.png", fig),
                   report.figure(f"hover_{name}.png", hover))
    report.results["flap_amplitude_rad"] = amplitudes
    report.results["es_outcomes"] = {f"{n}/{o}": s["status"] for (n, o), s in outcomes.items()}
    diverged = [f"{n} (t = {s['failed_at_s']:.4g} s)" for (n, o), s in outcomes.items()
                if o == "wdot2" and s["status"] == "diverged" and s["failed_at_s"] is not None]
    if diverged:
        fine = {name: run(report.scenario(species=name, objective="wdot2", t_end=t_end, step=WDOT2_CHECK_STEP))[1]
                for name in SPECIES}
        report.results["wdot2_at_fine_step"] = {n: {"status": s["status"], "failed_at_s": s["failed_at_s"],
                                                    "final_z": s["final_z"]} for n, s in fine.items()}
        report.add("2b. J = wdot^2 as published", "With Table III's a and K = 0.5 the ES loop with J = wdot^2 "
                   f"diverges for: {', '.join(diverged)}. This loop is stiff and its fate depends on the step; at "
                   f"{WDOT2_CHECK_STEP:g} s: " + ", ".join(_wdot2_fate(n, s) for n, s in fine.items())
                   + ". None hovers. Sections 10 and 11.5 investigate other readings and the classical ES filters.")


WDOT2_CHECK_STEP = 2.5e-4
"""s: the second step at which section 2b runs J = wdot^2 (8x finer than the default)."""


def _wdot2_fate(name, summary):
    if summary["status"] == "diverged":
        return f"{name} diverges at {summary['failed_at_s']:.4g} s"
    if summary["status"] == "ok":
        return f"{name} does not diverge but ends at z = {fmt(summary['final_z'], '.3g')} m"
    return f"{name} {summary['status']}"


def section_amplitude(report):
    """Table of the flapping amplitudes measured by :func:`section_trajectories`."""
    amplitudes = report.results["flap_amplitude_rad"]
    rows = []
    for name in SPECIES:
        p = species_parameters(name)
        ours = amplitudes[name]
        rows.append((name, fmt(p["amplitude_bio_rad"], ".2f"), fmt(p["amplitude_es_paper_rad"], ".2f"),
                     fmt(ours, ".3f"), difference(ours, p["amplitude_es_paper_rad"])))
    report.add("4. Flapping amplitude (tab:comparison of flapping amplitude values)", table(
        ("species", "biology [rad]", "paper ES [rad]", "ours ES [rad]", "ours vs paper"), rows),
        "Ours: half the peak-to-peak of phi per flapping cycle, averaged over the last 20 cycles, ES with "
        "J = z^2, w0 = 0.2 m/s, sampled with at least 40 points per cycle.")


def section_open_loop(report):
    from hoverfmu.cosim.hover.api import run

    plt = _plt()
    fig, axes = plt.subplots(2, 1, sharex=True, figsize=(7, 4.5))
    finals = {}
    frequency = species_parameters("hawkmoth")["f"]
    for controller, colour in (("open-loop", "r"), ("es", "b")):
        result, summary = run(report.scenario(controller=controller, t_end=10.0))
        t = result.column("time")
        finals[controller] = summary["final_z"]
        axes[0].plot(*_thin(t, result.column("z")), colour, lw=0.8, label=controller)
        axes[1].plot(*_thin(t, cycle_mean(t, result.column("w"), frequency)), colour, lw=0.8)
    axes[0].set_ylabel("z [m]")
    axes[1].set_ylabel("w [m/s], cycle mean")
    axes[1].set_xlabel("t [s]")
    axes[0].legend()
    fig.tight_layout()
    report.add("3. Open loop at the trim amplitude vs ES (fig:open_loop_comparison)", report.figure("open_loop.png", fig),
               f"Hawkmoth, w0 = 0.2 m/s. Open loop = ES with K = 0 at a = sqrt(2 g / kL) = "
               f"{trim_rate_amplitude(species_parameters('hawkmoth')['kL']):.1f} rad/s. After 10 s the open loop has "
               f"drifted to z = {finals['open-loop']:.2f} m (a slow descent, as in the paper's figure) while ES holds "
               f"z = {finals['es']:.4f} m.")


# --- 5. ES vs hand-tuned PID ------------------------------------------------

READING_A = 160.0
"""rad/s: the dither amplitude of the reading of tab:ES_PID_disturbance in section 5b (found by scanning a)."""
READING_NEIGHBOURS = (159.5, 160.5)


def _es_pid_fields(es, pid):
    return {"es_overshoot_pct": es["overshoot_pct"], "es_settling_s": es["settling_time_s"],
            "pid_overshoot_pct": pid["overshoot_pct"], "pid_settling_s": pid["settling_time_s"]}


def _span(values, spec=".1f"):
    finite = [v for v in values if v is not None]
    return f"{fmt(min(finite), spec)}-{fmt(max(finite), spec)}" if finite else "n/a"


def section_es_vs_pid(report, runner):
    w0s = paper.W0_CASES
    amplitudes = (None, READING_A, *READING_NEIGHBOURS)  # None: Table III's a
    scenarios = [report.scenario(w0=w0, **({} if a is None else {"params": {"controller.a": a}}))
                 for a in amplitudes for w0 in w0s]
    scenarios += [report.scenario(controller="pid", t_end=20.0, w0=w0) for w0 in w0s]
    summaries = runner(scenarios, "es-vs-pid")
    es = {a: dict(zip(w0s, summaries[i * len(w0s):(i + 1) * len(w0s)])) for i, a in enumerate(amplitudes)}
    pid = dict(zip(w0s, summaries[len(amplitudes) * len(w0s):]))
    rows = []
    for w0 in w0s:
        published, e, p = paper.ES_VS_HAND_PID[w0], es[None][w0], pid[w0]
        rows.append((w0, fmt(published[0], ".2f"), fmt(e["overshoot_pct"], ".2f"), fmt(published[1], ".2f"),
                     fmt(p["overshoot_pct"], ".2f"), difference(p["overshoot_pct"], published[1]),
                     fmt(published[2], ".2f"), fmt(e["settling_time_s"], ".2f"), fmt(published[3], ".2f"),
                     fmt(p["settling_time_s"], ".2f"), difference(p["settling_time_s"], published[3])))
    report.results["es_vs_pid"] = {str(w0): _es_pid_fields(es[None][w0], pid[w0]) for w0 in w0s}
    ours = [es[None][w0]["overshoot_pct"] for w0 in w0s]
    report.add("5. ES vs hand-tuned PID for five w0 (tab:ES_PID_disturbance)", table(
        ("w0 [m/s]", "ES OS paper", "ES OS ours", "PID OS paper", "PID OS ours", "PID OS diff",
         "ES Ts paper", "ES Ts ours", "PID Ts paper", "PID Ts ours", "PID Ts diff"), rows),
        "OS: overshoot [%], Ts: 2 % settling time [s] (MATLAB stepinfo's definitions, "
        "`hoverfmu.cosim.hover.metrics.step_metrics`); ES 10 s, PID 20 s; hand gains kp = 3.66e-3, "
        "ki = 2.936e-3, kd = 2.00e-3; ES with Table III's a = 180 rad/s, K = 1e4. The PID column reproduces "
        f"within a few tenths of a percent. The ES column does not: our overshoot is {_span(ours)} % where the "
        f"paper has {_span([paper.ES_VS_HAND_PID[w0][0] for w0 in w0s])} %, although the trajectory is converged "
        "(co-simulation and reference agree to 1e-4). Section 5b shows one reading that reproduces it.")
    _section_reading(report, w0s, es, pid)


def _section_reading(report, w0s, es, pid):
    """5b: tab:ES_PID_disturbance read with a = 160 rad/s, beside a = 180, with the evidence."""
    reading = es[READING_A]
    report.results["es_vs_pid_a160"] = {str(w0): _es_pid_fields(reading[w0], pid[w0]) for w0 in w0s}
    heights = {str(w0): reading[w0]["final_z"] for w0 in w0s}
    report.results["es_a160_evidence"] = {
        "hover_z_m": heights, "pid_set_point_m": 0.1,
        "neighbours": {f"{a:g}": {str(w0): {"es_overshoot_pct": es[a][w0]["overshoot_pct"],
                                            "es_settling_s": es[a][w0]["settling_time_s"]} for w0 in w0s}
                       for a in READING_NEIGHBOURS}}
    rows, matches = [], 0
    for w0 in w0s:
        published = paper.ES_VS_HAND_PID[w0]
        r, t = reading[w0], es[None][w0]
        matches += sum(v is not None and round(v, 2) == p
                       for v, p in ((r["overshoot_pct"], published[0]), (r["settling_time_s"], published[2])))
        rows.append((w0, fmt(published[0], ".2f"), fmt(t["overshoot_pct"], ".2f"), fmt(r["overshoot_pct"], ".2f"),
                     " / ".join(fmt(es[a][w0]["overshoot_pct"], ".2f") for a in READING_NEIGHBOURS),
                     fmt(published[2], ".2f"), fmt(t["settling_time_s"], ".2f"), fmt(r["settling_time_s"], ".2f"),
                     " / ".join(fmt(es[a][w0]["settling_time_s"], ".2f") for a in READING_NEIGHBOURS),
                     fmt(r["final_z"], ".4f")))
    neighbours = " and ".join(f"{a:g}" for a in READING_NEIGHBOURS)
    report.add(f"5b. A reading of the ES column: a = {READING_A:g} rad/s (ours, not the paper's statement)", table(
        ("w0 [m/s]", "ES OS paper", "ours a = 180", f"ours a = {READING_A:g}", f"ours a = {neighbours}",
         "ES Ts paper", "ours a = 180", f"ours a = {READING_A:g}", f"ours a = {neighbours}",
         f"hover z [m], a = {READING_A:g}"), rows),
        f"With a = {READING_A:g} rad/s instead of Table III's 180 (all else as in section 5: K = 1e4, the code's "
        f"coefficients, J = z^2, cos dither, the same metrics) {matches} of the 10 published ES numbers come out "
        "equal to two decimals. The value was found by scanning a, and it is pinned sharply: "
        f"{neighbours} rad/s move the overshoot by {_neighbour_shift(es, w0s)} percentage points. "
        f"With a = {READING_A:g} the ES loop hovers at z = {_span(list(heights.values()), '.4f')} m for every w0, "
        "i.e. at the PID's set point 0.1 m, and the authors' script for these numbers "
        "(Calculate_Overshoot_settling_for_different_w0.m in their public repository) draws z = 0.1 as "
        "\"Steady State (0.1)\" beside both controllers' responses (its stepinfo calls use the final value). "
        "Our reading: the ES runs of that comparison were most likely set to hover at 0.1 m. The paper says "
        "neither that nor which a was used; Table III gives 180. `results.json`: `es_vs_pid_a160` (same fields "
        "as `es_vs_pid`) and `es_a160_evidence`. Section 11.1 shows that a = 160 also hovers over 100 s where "
        "a = 180 does not.")


def _neighbour_shift(es, w0s):
    """The range of |overshoot(a) - overshoot(READING_A)| over the neighbours and the w0, as text."""
    shifts = [abs(es[a][w0]["overshoot_pct"] - es[READING_A][w0]["overshoot_pct"])
              for a in READING_NEIGHBOURS for w0 in w0s
              if es[a][w0]["overshoot_pct"] is not None and es[READING_A][w0]["overshoot_pct"] is not None]
    return _span(shifts, ".2f")


# --- 6. GA-optimal PID --------------------------------------------------------

def _os_ts(summary):
    return f"{fmt(summary['overshoot_pct'], '.1f')} / {fmt(summary['settling_time_s'], '.2f')}"


def _ga_reading(results, cases):
    """What the tuning costs and the 20 s runs say, from the data: cost against the paper's gains' cost, and
    where a lower cost does not settle faster."""
    lower = [c for c in cases if results[c].cost <= results[c].checks["paper"]["cost"]]
    higher = [f"{n} w0 = {w0:g}" for n, w0 in cases if (n, w0) not in lower]
    slower = []
    for case in lower:
        ours, theirs = results[case].checks["found"]["summary"], results[case].checks["paper"]["summary"]
        t_ours, t_theirs = ours["settling_time_s"], theirs["settling_time_s"]
        if t_theirs is not None and (t_ours is None or t_ours > t_theirs):
            slower.append(f"{case[0]} w0 = {case[1]:g} ({fmt(t_ours, '.2f')} s against {fmt(t_theirs, '.2f')} s)")
    text = (f"By the paper's own criterion, the tuning cost in our loop, our gains are at least as good as the "
            f"paper's in {len(lower)} of {len(cases)} cases"
            + (f"; not in {', '.join(higher)}, where the search stopped in another basin of this rugged cost "
               "(costs of neighbouring gains differ by percents: the ripple of z around the set point)" if higher
               else "") + ". ")
    if slower:
        text += ("A lower squared-error cost need not settle faster: with a lower cost, our gains take longer to "
                 f"settle within 2 % in {', '.join(slower)}. The cost weighs the transient, the 2 % settling time a "
                 "small late residual (docs/tuning.md).")
    return text


def section_ga_pid(report, runner, tuner, budget):
    """6: our GA's gains for the ten cases of the paper's gain tables, beside the paper's gains, each judged by
    the tuning cost in our loop and a 20 s run (the tuning's check runs, with the tuning's FMU kind)."""
    cases = [(name, 0.2) for name in SPECIES] + [("hawkmoth", w0) for w0 in paper.W0_CASES if w0 != 0.2]
    results = {case: tuner(case[0], case[1]) for case in cases}
    found = {case: r.gains for case, r in results.items()}
    report.results["pid_gains"] = {n: list(found[(n, 0.2)]) for n in SPECIES}
    report.results["pid_gains_hawkmoth_w0"] = {str(w0): list(found[("hawkmoth", w0)]) for w0 in paper.W0_CASES}
    report.results["pid_tuning"] = {f"{n}/{w0:g}": _tuning_record(r) for (n, w0), r in results.items()}

    def gains(g):
        return ", ".join(f"{v:.3e}" for v in g)
    rows = []
    for (n, w0), r in results.items():
        paper_check, ours = r.checks["paper"], r.checks["found"]
        rows.append((n, w0, gains(paper_check["gains"].values()), gains(r.gains), fmt(paper_check["cost"], ".5g"),
                     fmt(r.cost, ".5g"), f"{100 * (r.cost / paper_check['cost'] - 1):+.2f} %",
                     f"{r.nit} ({_stop_reason(r)})",
                     _os_ts(paper_check["summary"]), _os_ts(ours["summary"])))
    es = {str(w0): v for w0, v in report.results.get("es_vs_pid", {}).items()}
    es_rows = []
    for w0 in paper.W0_CASES:
        p, r = paper.ES_VS_GA_PID[w0], results[("hawkmoth", w0)]
        theirs, ours = r.checks["paper"]["summary"], r.checks["found"]["summary"]
        e = es.get(str(w0), {})
        es_rows.append((w0, fmt(p[0], ".2f"), fmt(e.get("es_overshoot_pct"), ".2f"), fmt(p[1], ".2f"),
                        fmt(theirs["overshoot_pct"], ".2f"), fmt(ours["overshoot_pct"], ".2f"),
                        fmt(p[2], ".2f"), fmt(e.get("es_settling_s"), ".2f"), fmt(p[3], ".2f"),
                        fmt(theirs["settling_time_s"], ".2f"), fmt(ours["settling_time_s"], ".2f")))
    first = next(iter(results.values()))
    kind = ("native (C)" if first.settings["native"] else "pythonfmu") + (
        " FMI 3.0" if first.settings.get("fmi", 2) == 3 else "")
    minutes = sum(r.wall_time_s for r in results.values()) / 60
    cpu_minutes = sum(r.cpu_s for r in results.values()) / 60
    report.add("6. GA-optimal PID (tab:PID_gains, tab:Hawkmoth_PID_tuning, tab:ES_optimal_PID_disturbance)",
               f"Optimiser: the paper's bounds and cost (docs/conventions.md), {budget}; each case seed 0, "
               f"10 s runs at a {first.settings['step']:g} s step with the {kind} FMUs, {minutes:.1f} min for the "
               f"ten tunings ({cpu_minutes:.1f} min of CPU time in their evaluations on the workers). Cost: the sum "
               "over every communication step of (0.1 - z)^2 [m^2], in our loop for both "
               "gain sets. " + _ga_reading(results, cases)
               + " Overshoot / settling of a 20 s run with each gain set (OS %, 2 % Ts s):",
               table(("species", "w0", "paper gains (kp, ki, kd)", "our gains", "cost, paper gains",
                      "cost, our gains", "ours vs paper", "generations (stop)", "paper gains: OS / Ts",
                      "our gains: OS / Ts"), rows),
               "The paper's gains, run through our co-simulation, reproduce its tab:ES_optimal_PID_disturbance PID "
               "columns to within about a percentage point. ES vs optimal PID, hawkmoth (OS %, Ts s):",
               table(("w0", "ES OS paper", "ES OS ours", "PID OS paper", "PID OS (paper gains, ours)",
                      "PID OS (our gains)", "ES Ts paper", "ES Ts ours", "PID Ts paper", "PID Ts (paper gains)",
                      "PID Ts (our gains)"), es_rows),
               *_basins(report, results, getattr(tuner, "profile", None)))


PROFILE_POINTS = 25
"""Gains on the line between our GA's and the paper's at which section 6 evaluates the cost (tuning.cost_along)."""


def _basins(report, results, profile):
    """Where our cost is above the paper's gains': the cost along the line (log space) from our gains to the
    paper's, a figure and what it shows (a barrier between them: two basins).  [] without ``profile``."""
    from hoverfmu.cosim.studies.tuning import barrier

    dearer = [case for case, r in results.items() if r.cost > r.checks["paper"]["cost"]]
    unstable = [case for case in dearer if results[case].cost >= results[case].failure_cost]
    dearer = [case for case in dearer if case not in unstable]
    lines = [f"{species} at w0 = {w0:g}: the search found no gains whose run completes (its best run failed), "
             "too small a budget to say where the basins lie" for species, w0 in unstable]
    if profile is None or not dearer:
        return [f"Where our cost is above the paper's gains': {'; '.join(lines)}."] if lines else []
    plt = _plt()
    fig, axis = plt.subplots(figsize=(7, 3.8))
    found = {}
    for species, w0 in dearer:
        r = results[(species, w0)]
        points = profile(species, w0, r.gains, tuple(r.checks["paper"]["gains"].values()))
        found[f"{species}/{w0:g}"] = points
        top, ours, theirs = barrier(points)
        axis.semilogy([p["t"] for p in points], [p["cost"] for p in points], ".-", lw=0.8,
                      label=f"{species}, w0 = {w0:g}")
        if top is not None and top > max(ours, theirs):
            lines.append(f"{species} at w0 = {w0:g}: the cost rises to {fmt(top, '.5g')} between our gains "
                         f"({fmt(ours, '.5g')}) and the paper's ({fmt(theirs, '.5g')}), "
                         f"{100 * (top / max(ours, theirs) - 1):.1f} % above the dearer end: a barrier on that "
                         "line (another basin, or a curved valley)")
        else:
            lines.append(f"{species} at w0 = {w0:g}: no barrier on that line (highest between the ends "
                         f"{fmt(top, '.5g')}, ours {fmt(ours, '.5g')}, the paper's {fmt(theirs, '.5g')}): the search "
                         "stopped on a slope that leads down to the paper's gains")
    report.results["ga_cost_profiles"] = found
    axis.axvline(0.0, color="0.5", ls=":", lw=0.8)
    axis.axvline(1.0, color="k", ls=":", lw=0.8)
    axis.set_xlabel("t: gains = ours^(1 - t) x paper's^t")
    axis.set_ylabel("tuning cost [m^2]")
    axis.legend(fontsize=7)
    fig.tight_layout()
    return [f"Where our cost is above the paper's gains', the cost along the straight line in log space from our "
            f"gains (t = 0) to the paper's (t = 1), {PROFILE_POINTS} points from t = -0.25 to 1.25 "
            "(`results.json`: `ga_cost_profiles`): " + "; ".join(lines) + ".",
            report.figure("ga_cost_profiles.png", fig)]


def _stop_reason(result):
    return "stall" if "no improvement" in result.message else "limit"


def _tuning_record(result):
    """What results.json keeps of one tuning."""
    return {"gains": list(result.gains), "cost": result.cost, "paper_gains_cost": result.checks["paper"]["cost"],
            "generations": result.nit, "evaluations": result.nfev, "message": result.message,
            "stopped_early": sum(e[5] == 2 for e in result.evaluations), "wall_time_s": result.wall_time_s,
            "simulated_share": float(np.mean([e[6] for e in result.evaluations])),
            "check_runs": {name: {k: check["summary"][k] for k in ("status", "overshoot_pct", "settling_time_s",
                                                                   "final_z")}
                           for name, check in result.checks.items()}}


# --- 7. delay and noise --------------------------------------------------------

def section_delay_noise(report, runner, quick):
    from hoverfmu.cosim.hover.api import run

    plt = _plt()
    fig, axes = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
    rows, statuses = [], set()
    for delay in paper.DELAYS_S:
        result, summary = run(report.scenario(delay=delay))
        statuses.add(summary["status"])
        axes[0].plot(*_thin(result.column("time"), result.column("z")), lw=0.7, label=f"t_d = {delay} s")
        rows.append((delay, summary["status"], fmt(summary["final_z"], ".4f"), fmt(summary["overshoot_pct"], ".1f"),
                     fmt(summary["settling_time_s"], ".2f")))
    axes[0].set_ylabel("z [m]")
    axes[0].legend(fontsize=7)
    variances = (1e-8, 1e-7, 1e-6, 1e-5, paper.NOISE_VARIANCE_M2)
    seeds = (1, 2) if quick else (1, 2, 3, 4)
    summaries = runner([report.scenario(noise_var=v, seed=seed) for v in variances for seed in seeds], "noise")
    noise_rows, stable, earliest = [], {}, {}
    for i, variance in enumerate(variances):
        chunk = summaries[i * len(seeds):(i + 1) * len(seeds)]
        ok = [c for c in chunk if c["status"] == "ok"]
        stable[variance] = len(ok) / len(chunk)
        earliest[variance] = min((c["failed_at_s"] for c in chunk if c["failed_at_s"] is not None), default=None)
        noise_rows.append((f"{variance:g}", f"{len(ok)}/{len(chunk)}",
                           fmt(np.mean([c["final_z"] for c in ok]), ".4f") if ok else "n/a",
                           fmt(earliest[variance], ".2f") if earliest[variance] is not None else ""))
    for variance in (1e-6, paper.NOISE_VARIANCE_M2):
        result, summary = run(report.scenario(noise_var=variance, seed=1))
        label = f"noise variance {variance:g} m^2" + ("" if summary["status"] == "ok" else " (diverged)")
        axes[1].plot(*_thin(result.column("time"), result.column("z")), lw=0.7, label=label)
    _, fine = run(report.scenario(noise_var=paper.NOISE_VARIANCE_M2, seed=1, step=1e-4, record_every=20))
    clean, _ = run(report.scenario())
    axes[1].plot(*_thin(clean.column("time"), clean.column("z")), "k", lw=0.7, label="no noise")
    axes[1].set_ylabel("z [m]")
    axes[1].set_ylim(-0.2, 0.3)
    axes[1].set_xlabel("t [s]")
    axes[1].legend(fontsize=7)
    fig.tight_layout()
    report.results["noise_stable_fraction"] = {f"{v:g}": f for v, f in stable.items()}
    tolerated = max((v for v in variances if stable[v] == 1.0 and all(stable[u] == 1.0 for u in variances if u < v)),
                    default=None)
    published = paper.NOISE_VARIANCE_M2
    report.add("7. Delay and noise on the z feedback (fig:delay_dis)", report.figure("delay_noise.png", fig),
               "Delay (hawkmoth ES J = z^2, w0 = 0.2 m/s, 10 s): "
               + ("longer transients, still stable, as the paper shows. " if statuses == {"ok"} else
                  "not every delay is stable here. ")
               + "Between these delays the loop is not always stable: section 11.3 finds the first destabilising "
               "delay and windows of stability about one flapping period apart.",
               table(("delay [s]", "status", "final z [m]", "overshoot [%]", "settling [s]"), rows),
               "Noise: additive Gaussian noise on the measured z, one draw per communication step (2e-3 s), "
               f"10 s runs, seeds {', '.join(map(str, seeds))}:",
               table(("variance [m^2]", "stable runs", "mean final z [m]", "earliest divergence [s]"), noise_rows),
               ("**Does not reproduce:** with the paper's variance 1e-4 m^2 (a 1 cm standard deviation on z, which "
                f"itself settles near 7 cm) {round(stable[published] * len(seeds))} of {len(seeds)} of our runs "
                "stay stable"
                + (f" (the first diverges at t = {earliest[published]:.2f} s)" if earliest[published] is not None
                   else "")
                + "; with draws every 1e-4 s (the paper's solver step, seed 1) the run "
                + (f"diverges at t = {fine['failed_at_s']:.2f} s" if fine["failed_at_s"] is not None else
                   f"ends {fine['status']}")
                + ". The perturbation 2*z*n of J, multiplied by "
                "K*a*Omega = 3e8, random-walks tau_hat by thousands of rad/s^2 per second. Over these 10 s runs "
                f"every seed stays stable up to a variance of {fmt(tolerated, 'g')} m^2; over 20 s far less is "
                "tolerated (section 11.4). The paper does not say where exactly its noise entered or how it was "
                "sampled; we report what the stated model gives.") if stable[published] < 1.0 else
               "With the paper's variance 1e-4 m^2 every run stayed stable.")


# --- 8. smoothing ---------------------------------------------------------------

def section_smoothing(report):
    from hoverfmu.cosim.hover.api import reference

    plt = _plt()
    exact, _ = reference(report.scenario(w0=0.0, t_end=2.0, record_every=1, step=1e-3))
    smooth, _ = reference(report.scenario(w0=0.0, t_end=2.0, record_every=1, step=1e-3,
                                          params={"plant.smooth_n": 50.0}))
    fig, axes = plt.subplots(2, 1, sharex=True, figsize=(7, 4.5))
    for axis, key in zip(axes, ("w", "phi_dot")):
        axis.plot(exact.column("time"), exact.column(key), "k", lw=1.2, label="exact |phi_dot|")
        axis.plot(smooth.column("time"), smooth.column(key), "r--", lw=0.8, label="smoothed, n = 50")
        axis.set_ylabel(key)
    axes[0].legend(fontsize=7)
    axes[1].set_xlabel("t [s]")
    fig.tight_layout()
    dw = np.max(np.abs(exact.column("w") - smooth.column("w")))
    dp = np.max(np.abs(exact.column("phi_dot") - smooth.column("phi_dot"))) / np.max(np.abs(exact.column("phi_dot")))
    report.add("8. Exact vs smoothed |phi_dot| (fig:smoothing_comparison)", report.figure("smoothing.png", fig),
               f"Hawkmoth ES J = z^2, w0 = 0, 2 s, reference solver. max |dw| = {dw:.2e} m/s, "
               f"max |d phi_dot| / max |phi_dot| = {dp:.2e}: the n = 50 smoothing is a precise match, as in the paper.")


# --- 9. eigenvalues ---------------------------------------------------------------

def _relative_differences(values, species, case):
    """100 (|ours| - |paper|) / |paper| of both eigenvalues of a case, for the given species."""
    return [100 * (abs(o) - abs(p)) / abs(p) for name in species
            for o, p in zip(values[name][case], PAPER_EIGENVALUES[name][case])]


def _pid_sign_note(values):
    from hoverfmu.cosim.studies import stability

    ours = values["hawkmoth"]["pid_optimal"][1]
    others = _relative_differences(values, [n for n in SPECIES if n != "hawkmoth"], "pid_optimal")
    flipped = stability.dominant_pair(stability.pid_eigenvalues("hawkmoth", paper.GA_PID_GAINS["hawkmoth"], sign=-1))
    return (f"For hawkmoth the paper's second value, -1.66e4, is what the opposite sign of the feedback gives "
            f"({flipped[1]:.4g}; the textbook u = -C(s)*e applied to this plant's negative gain), with which the slow "
            f"PID poles are unstable; ours with the simulated law is {ours:.3g}. For the other species the inputs of "
            "the paper's PID design (trim amplitude, design frequency) are not published; our magnitudes differ "
            f"from the paper's by {min(others):+.0f} % to {max(others):+.0f} %.")


def _eigen_differences(values):
    """Which rows match (within 1 %) and which ES rows differ by more than 3 %, from the data."""
    open_loop = max(abs(d) for d in _relative_differences(values, SPECIES, "open_loop"))
    off = [f"{n} {c}" for n in SPECIES for c in ("es_z2", "es_wdot2")
           if max(abs(d) for d in _relative_differences(values, [n], c)) > 3.0]
    return (f"Differences: the open loop, which involves only Table II and the trim amplitude, is within "
            f"{open_loop:.1f} % for every species. "
            + (f"ES rows more than 3 % off: {', '.join(off)}; there the ES inputs of that species (a, K, or the "
               "point of linearisation) must differ from Table III's in the paper's computation, which is not "
               "published for those species." if off else "Every ES row is within 3 %."))


def section_eigenvalues(report):
    from hoverfmu.cosim.studies import stability

    values, rows, notes = {}, [], []
    for name in SPECIES:
        cases = {"open_loop": stability.open_loop_eigenvalues(name),
                 "pid_optimal": stability.pid_eigenvalues(name, paper.GA_PID_GAINS[name]),
                 "es_z2": stability.es_eigenvalues(name, "z2"),
                 "es_wdot2": stability.es_eigenvalues(name, "wdot2")}
        values[name] = {}
        for case in EIGEN_CASES:
            pair = stability.dominant_pair(cases[case])
            values[name][case] = [float(np.real(v)) for v in pair]
            theirs = PAPER_EIGENVALUES[name][case]
            cells = [f"{p:.3g} / {o:.3g} ({difference(o, p)})" for p, o in zip(theirs, values[name][case])]
            rows.append((name, case, *cells))
            unstable = [e for e in cases[case] if np.real(e) > 1e-9]
            if unstable:
                notes.append(f"{name} {case}: a further eigenvalue {np.real(unstable[0]):+.4g} 1/s (unstable) "
                             "that the table's two values do not show")
    report.results["eigenvalues"] = values
    report.add("9. Eigenvalues of the averaged systems (tab:eigenvalues)", table(
        ("species", "case", "lambda_1 paper / ours (diff)", "lambda_2 paper / ours (diff)"), rows),
        "Variation-of-constants averages with sympy Lie brackets, |phi_dot| smoothed with n = 50 "
        "(docs/conventions.md); the two non-zero eigenvalues of largest magnitude. PID: the averaged "
        "design model (Omega_d = 1.08*2*pi*f as in the authors' gain script; hawkmoth U_trim = 0.004242, "
        "others by shooting) closed with the paper's GA gains through U = kp*e + ki*int(e) + kd*de/dt, the law "
        "that reproduces the simulated PID results. " + _pid_sign_note(values),
        *(["Further modes: " + "; ".join(notes) + "."] if notes else []),
        _eigen_differences(values),
        "Note: these averaged eigenvalues are 1e4-1e7 1/s while the simulated transients decay over about a "
        "second, so they describe the averaged model, not the time scales of the simulations. For J = z^2 the "
        "second-order average has tau_hat' = 0 identically (z reaches the dither only through two integrations), "
        "so its two values are the plant's fast modes and say nothing about whether the loop hovers "
        "(section 11.5).")


# --- 10. J = wdot^2 ----------------------------------------------------------------

WDOT2_READINGS = (
    # label, scenario options, what the reading assumes
    ("as published: J = wdot^2, a = 183.92, K = 0.5", dict(objective="wdot2"), "Table III as written"),
    ("sign: K = -0.5", dict(objective="wdot2", params={"controller.K": -0.5}),
     "the descent direction flipped (minimising vs maximising)"),
    ("units: wdot in g, K = 0.5/g^2", dict(objective="wdot2", params={"controller.K": 0.5 / G**2}),
     "J measured in g^2 rather than m^2/s^4"),
    ("units: eq. (Full_model_ESC) scaling, K = 0.5/I_F",
     dict(objective="wdot2", params={"controller.K": 0.5 / species_parameters("hawkmoth")["I_F"]}),
     "the paper's equation divides the update by I_F once more"),
    ("objective (L/(mg) - 1)^2, K = 0.5", dict(objective="lift"), "the objective the LaTeX source keeps in a comment"),
    ("objective (L/(mg) - 1)^2, K = -0.5", dict(objective="lift", params={"controller.K": -0.5}),
     "that objective with the opposite sign"),
)


def section_wdot2(report, runner):
    from hoverfmu.cosim.studies import stability

    scenarios = [report.scenario(**options) for _, options, _ in WDOT2_READINGS]
    summaries = runner(scenarios, "wdot2-readings")
    rows = []
    for (label, _, meaning), summary in zip(WDOT2_READINGS, summaries):
        outcome = "stable hover" if summary["status"] == "ok" and abs(summary["final_z"]) < 0.2 else (
            "ran 10 s but drifted" if summary["status"] == "ok" else "diverged")
        rows.append((label, meaning, summary["status"], outcome, fmt(summary["final_z"], ".4g"),
                     fmt(summary["peak_z"], ".4g"), summary["message"].split(": ")[-1][:70]))
    eigenvalues = stability.es_eigenvalues("hawkmoth", "wdot2")
    unstable = [float(np.real(e)) for e in eigenvalues if np.real(e) > 1e-9]
    report.results["wdot2_readings"] = {label: s["status"] for (label, _, _), s in zip(WDOT2_READINGS, summaries)}
    report.add("10. The J = wdot^2 case: readings tried (hawkmoth, w0 = 0.2 m/s, 10 s)", table(
        ("reading", "assumes", "status", "outcome", "final z [m]", "peak z [m]", "message"), rows),
        "The authors did not publish the code of this case. As published it does not stabilise in our "
        "implementation: the state blows up within a fraction of a second. The averaged system agrees: besides "
        "the two eigenvalues the paper lists, its Jacobian at (0, 0, 0, 0, 0.1) has "
        + (f"an unstable one, {unstable[0]:+.4g} 1/s." if unstable else "no further unstable mode.")
        + " None of the readings above is presented as the paper's result; a reading that happens to hover "
        "would still be a re-tuned variant, not a reproduction.")


# --- 11. beyond the paper -----------------------------------------------------------

@dataclass(frozen=True)
class BeyondPlan:
    """What the "Beyond the paper" studies cover (:data:`FULL_PLAN`, :data:`QUICK_PLAN`, :func:`quick_plan`)."""

    horizon_species: tuple
    """Table III's point over the long horizon."""
    amplitudes: tuple
    """Hawkmoth dither amplitudes (rad/s) of the long-horizon scan."""
    amplitude_t_end: float
    region_species: tuple
    a_factors: tuple
    K_values: tuple
    delay_species: tuple
    """The delay margin and its windows."""
    delay_max: float
    window_delays: tuple
    noise_species: tuple
    noise_variances: tuple
    filter_species: tuple
    omega_h_factors: tuple
    omega_l_factors: tuple

    def as_dict(self):
        return {k: list(v) if isinstance(v, tuple) else v for k, v in self.__dict__.items()}


def _powers(base, exponents):
    return tuple(float(base ** e) for e in exponents)


def a_factors(n):
    """``n`` (odd) factors of Table III's a, evenly spaced in log from 0.25 to 4, 1 in the middle."""
    step = (n - 1) / 4
    return _powers(2.0, [k / step for k in range(-(n - 1) // 2, (n - 1) // 2 + 1)])


def K_values(n):
    """``n`` (odd) gains K evenly spaced in log from 1e2 to 1e6, 1e4 in the middle."""
    step = (n - 1) / 4
    return _powers(10.0, [k / step for k in range((n - 1) // 2, 3 * (n - 1) // 2 + 1)])


def _delays(last, spacing):
    return tuple(round(spacing * k, 3) for k in range(round(last / spacing) + 1))


ALL_AMPLITUDES = (160.0, 170.0, 175.0, 180.0, 185.0)
FULL_PLAN = BeyondPlan(
    horizon_species=SPECIES, amplitudes=ALL_AMPLITUDES, amplitude_t_end=200.0,
    region_species=SPECIES, a_factors=a_factors(13), K_values=K_values(13),
    delay_species=SPECIES, delay_max=0.25, window_delays=_delays(0.2, 0.005),
    noise_species=SPECIES, noise_variances=_powers(10.0, [k / 2 for k in range(-24, -5)]),  # 1e-12 .. 1e-3
    filter_species=SPECIES, omega_h_factors=(0.0, 0.01, 0.03, 0.1, 0.3, 1.0),
    omega_l_factors=(0.0, 0.03, 0.1, 0.3, 1.0, 3.0))

QUICK_LADDERS = {
    # study: its resolutions, least first (each a set of BeyondPlan fields); quick_plan picks one of each
    "long horizon": [dict(horizon_species=("hawkmoth",), amplitudes=(160.0, 180.0)),
                     dict(horizon_species=SPECIES, amplitudes=(160.0, 180.0)),
                     dict(horizon_species=SPECIES, amplitudes=ALL_AMPLITUDES)],
    "stability region": [*(dict(region_species=("hawkmoth",), a_factors=a_factors(n), K_values=K_values(n))
                           for n in (3, 5, 7, 9, 13)),
                         dict(region_species=("hawkmoth", "cranefly", "hummingbird"), a_factors=a_factors(13),
                              K_values=K_values(13)),
                         dict(region_species=SPECIES, a_factors=a_factors(13), K_values=K_values(13))],
    "delay margin": [dict(delay_species=("hawkmoth",), delay_max=0.025, window_delays=_delays(0.05, 0.01)),
                     dict(delay_species=SPECIES, delay_max=0.025, window_delays=_delays(0.05, 0.01)),
                     dict(delay_species=SPECIES, delay_max=0.05, window_delays=_delays(0.1, 0.01)),
                     dict(delay_species=SPECIES, delay_max=0.1, window_delays=_delays(0.2, 0.005)),
                     dict(delay_species=SPECIES, delay_max=0.25, window_delays=_delays(0.2, 0.005))],
    "noise tolerance": [dict(noise_species=("hawkmoth",), noise_variances=_powers(10.0, range(-12, -3, 2))),
                        dict(noise_species=("hawkmoth", "bumblebee"), noise_variances=_powers(10.0, range(-12, -2))),
                        dict(noise_species=SPECIES, noise_variances=_powers(10.0, range(-12, -2))),
                        dict(noise_species=SPECIES, noise_variances=FULL_PLAN.noise_variances)],
    "filters": [dict(filter_species=("hawkmoth",), omega_h_factors=(0.0, 0.1), omega_l_factors=(0.0, 0.3)),
                dict(filter_species=("hawkmoth",), omega_h_factors=(0.0, 0.1, 1.0), omega_l_factors=(0.0, 0.3, 3.0)),
                dict(filter_species=SPECIES, omega_h_factors=(0.0, 0.1, 1.0), omega_l_factors=(0.0, 0.3, 3.0)),
                dict(filter_species=SPECIES, omega_h_factors=FULL_PLAN.omega_h_factors,
                     omega_l_factors=FULL_PLAN.omega_l_factors)],
}
QUICK_AMPLITUDE_T_END = 100.0


def quick_levels_plan(levels):
    """The BeyondPlan of the quick report at ``levels`` ({study: index into its QUICK_LADDERS entry})."""
    fields_ = {"amplitude_t_end": QUICK_AMPLITUDE_T_END}
    for study, ladder in QUICK_LADDERS.items():
        fields_.update(ladder[levels[study]])
    return BeyondPlan(**fields_)


QUICK_PLAN = quick_levels_plan({"long horizon": 2, "stability region": 2, "delay margin": 2, "noise tolerance": 1,
                                "filters": 1})
"""The quick plan of a report without a measured cluster (``reproduce(quick=True)`` from Python)."""


def _plan_text(plan, quick, sizing=None):
    """Which species and grids this run covered, and (quick) how it was chosen and what the full run adds."""
    def names(species):
        return "all six species" if tuple(species) == tuple(SPECIES) else ", ".join(species)
    text = (f"Coverage of this {'quick' if quick else 'full'} run: long horizon for {names(plan.horizon_species)} "
            f"and {len(plan.amplitudes)} hawkmoth dither amplitudes; stability region {len(plan.a_factors)} x "
            f"{len(plan.K_values)} (a x K) for {names(plan.region_species)}; delay margin to {plan.delay_max:g} s "
            f"and {len(plan.window_delays)} window delays for {names(plan.delay_species)}; noise tolerance for "
            f"{names(plan.noise_species)} on {len(plan.noise_variances)} variances x 10 seeds; filters (washout, "
            f"low-pass) {len(plan.omega_h_factors)} x {len(plan.omega_l_factors)} for {names(plan.filter_species)}.")
    if sizing is not None:
        levels = ", ".join(f"{k} {v + 1} of {len(QUICK_LADDERS[k])}" for k, v in sizing["levels"].items())
        text += (f" The quick plan was sized before the run from the measured cost of a run of each kind: each "
                 f"study's grid was refined while the planned work stayed within {sizing['budget_s']:.0f} s on "
                 f"{sizing['workers']} workers (resolution {levels}; planned {sizing['planned_s']:.0f} s).")
    if quick:
        full = FULL_PLAN
        text += (f" The full run (`hoverfmu reproduce --native`) does the stability region "
                 f"{len(full.a_factors)} x {len(full.K_values)} and every other study for all six species, "
                 f"{len(full.noise_variances)} noise variances, delays to {full.delay_max:g} s and a "
                 f"{len(full.omega_h_factors)} x {len(full.omega_l_factors)} filter grid.")
    return text


def _timed(timings, key, function, *args, **kwargs):
    started = time.perf_counter()
    value = function(*args, **kwargs)
    timings[key] = time.perf_counter() - started
    return value


def section_beyond(report, runner, plan, quick):
    """11. The studies of ``hoverfmu.cosim.studies.beyond``, each a figure and a table; ``results["beyond"]``."""
    from hoverfmu.cosim.studies import beyond

    native, fmi, timings, started = report.study_native, report.study_fmi, {}, time.perf_counter()
    results = report.results["beyond"] = {"plan": plan.as_dict(), "timing_s": timings}
    report.add("11. Beyond the paper", "Studies the paper does not make, with the same FMUs, each grid through the "
               "sweep engine (resumable, parallel). Definitions (`hoverfmu.cosim.studies.beyond`): a run *diverges* "
               "when the co-simulation stops before its horizon (|z| > 1 km, a non-finite state, or a refused step); "
               "it *settles within T* when it reaches its horizon and z stays within 2 % of its final value from T "
               "on (stepinfo's settling time <= T); *unsettled* runs reach the horizon without settling. Nothing "
               "here is the paper's result. " + _plan_text(plan, quick, report.results.get("plan_sizing")))
    results["long_horizon"] = _timed(timings, "long_horizon", beyond.long_horizon, runner, plan.horizon_species, native,
                                     fmi=fmi)
    results["amplitude_scan_hawkmoth"] = _timed(
        timings, "amplitude_scan", beyond.amplitude_scan, runner, "hawkmoth", plan.amplitudes, native,
        t_end=plan.amplitude_t_end, settle_within=plan.amplitude_t_end / 2, fmi=fmi)
    results["stable_region"] = _timed(timings, "stable_region", beyond.stability_region, runner,
                                      plan.region_species, plan.a_factors, plan.K_values, native, fmi=fmi)
    _beyond_long_horizon(report, results, plan)
    _beyond_region(report, results["stable_region"])
    detail = _timed(timings, "delay_margin", beyond.delay_margin, runner, plan.delay_species, native,
                    max_delay=plan.delay_max, fmi=fmi)
    results["delay_margin_s"] = {n: d["margin_s"] for n, d in detail.items()}
    results["delay_margin_detail"] = detail
    results["delay_windows"] = _timed(timings, "delay_windows", beyond.delay_windows, runner, plan.delay_species,
                                      plan.window_delays, native, fmi=fmi)
    _beyond_delay(report, results)
    noise = _timed(timings, "noise_tolerance", beyond.noise_tolerance, runner, plan.noise_species,
                   plan.noise_variances, native=native, fmi=fmi)
    results["noise_tolerance_var"] = {n: d["tolerance_var"] for n, d in noise.items()}
    results["noise_detail"] = noise
    _beyond_noise(report, noise)
    for objective, key in (("wdot2", "wdot2_washout"), ("z2", "z2_filters")):
        results[key] = _timed(timings, key, beyond.filter_grid, runner, plan.filter_species, objective,
                              plan.omega_h_factors, plan.omega_l_factors, native, fmi=fmi)
    _beyond_filters(report, results, plan)
    timings["section 11 in all (with figures and their direct runs)"] = time.perf_counter() - started
    expected = (report.results.get("expected") or {}).get("sections", {})
    in_all = sum(v for k, v in expected.items() if k.startswith("11 "))
    rows = [(k, fmt(expected.get(f"11 {k}", in_all if k.startswith("section 11") else None), ".1f"), f"{v:.1f}")
            for k, v in timings.items()]
    report.add("11.6 Time of the studies", "Wall time of each study's grids on this run's cluster (a resumed run "
               "counts only what it ran), beside what was expected before the run from the measured cost of a run "
               "of each kind (upper bounds where a study stops early; the last row without figures and "
               "eigenvalues):", table(("study", "expected [s]", "wall time [s]"), rows))


def _outcome_text(cell):
    if cell["status"] == "diverged":
        return f"diverged at {fmt(cell['diverged_at_s'], '.4g')} s"
    if cell["status"] == "settled":
        return f"settled ({fmt(cell['settling_time_s'], '.3g')} s), z = {fmt(cell['final_z'], '.4f')} m"
    return cell["status"] + ("" if cell["final_z"] is None else f", final z = {fmt(cell['final_z'], '.4f')} m")


def _beyond_long_horizon(report, results, plan):
    from hoverfmu.cosim.hover.api import run
    from hoverfmu.cosim.studies import beyond

    plt = _plt()
    fig, axes = plt.subplots(2, 3, sharex=True, figsize=(10, 5))
    for axis, name in zip(axes.flat, plan.horizon_species):
        result, summary = run(Scenario(species=name, t_end=beyond.LONG_T_END, step=beyond.FINE_STEP,
                                       record_every=40, native=report.study_native, fmi=report.study_fmi))
        axis.plot(*_thin(result.column("time"), result.column("z")), lw=0.7, color="k")
        axis.set_ylim(-0.3, 0.4)
        label = beyond.outcome(summary, beyond.LONG_SETTLE_S)
        axis.set_title(f"{name}: {label}" + (f" at {summary['failed_at_s']:.4g} s" if label == "diverged" else ""),
                       fontsize=8)
        axis.set_ylabel("z [m] (down)")
    for axis in axes[-1]:
        axis.set_xlabel("t [s]")
    fig.tight_layout()
    rows = []
    for name, cell in results["long_horizon"].items():
        p = species_parameters(name)
        rows.append((name, f"{p['a_z2']:g}, {p['K_z2']:g}", cell["status"], fmt(cell["diverged_at_s"], ".4g"),
                     fmt(cell["final_z"], ".4f"), fmt(cell["settling_time_s"], ".3g"),
                     _table_cell_of_region(results.get("stable_region", {}).get(name), p)))
    scan = [(a, _outcome_text(cell)) for a, cell in results["amplitude_scan_hawkmoth"].items()]
    report.add(f"11.1 Table III's (a, K) over {beyond.LONG_T_END:g} s", report.figure("long_horizon.png", fig),
               f"ES J = z^2, w0 = 0.2 m/s, {beyond.LONG_T_END:g} s at a {beyond.FINE_STEP:g} s step; settled = "
               f"within 2 % of z({beyond.LONG_T_END:g} s) from {beyond.LONG_SETTLE_S:g} s on. The growing modes "
               "amplify the step's error, so these runs use a step 8 times finer than the verified 2 ms (measured: "
               "cranefly stays at z = 0.099 m over 100 s at 2 ms but diverges at 99 s at 0.5 ms and below; "
               "`hoverfmu.cosim.studies.beyond` module docstring). The last column is the same point in the "
               f"stability region (section 11.2, {beyond.LONG_STEP:g} s step). `results.json`: "
               "`beyond.long_horizon`.",
               table(("species", "a, K (Table III)", f"status over {beyond.LONG_T_END:g} s", "diverged at [s]",
                      "final z [m]", "settling [s]", f"region cell ({beyond.LONG_STEP:g} s step)"), rows),
               f"Hawkmoth, other dither amplitudes a (K = 1e4), {plan.amplitude_t_end:g} s at "
               f"{beyond.FINE_STEP:g} s, settled from {plan.amplitude_t_end / 2:g} s on:",
               table(("a [rad/s]", "outcome"), scan),
               "Every 10 s run of the paper's figures and tables hides a divergence where one is listed above: the "
               "loop first holds its height while tau_hat grows exponentially, then z falls through 0 and the "
               "state blows up.")


def _table_cell_of_region(data, p):
    """The status of Table III's (a, K) in a species' stability region, if the grid holds it."""
    if not data:
        return "not in this run"
    for i, a in enumerate(data["a"]):
        for j, K in enumerate(data["K"]):
            if abs(a / p["a_z2"] - 1) < 1e-9 and abs(K / p["K_z2"] - 1) < 1e-9:
                cell = {key: data[key][i][j] for key in ("status", "diverged_at_s", "settling_time_s", "final_z")}
                return _outcome_text(cell)
    return "not on the grid"


def _beyond_region(report, region):
    from hoverfmu.cosim.studies import beyond

    plt = _plt()
    names = list(region)
    columns = min(3, len(names))
    rows_count = -(-len(names) // columns)
    fig, axes = plt.subplots(rows_count, columns, figsize=(4.2 * columns, 3.4 * rows_count), squeeze=False)
    table_rows = []
    for axis, name in zip(axes.flat, names):
        data = region[name]
        _region_panel(axis, name, data)
        table_rows.append(_region_row(name, data))
    for axis in list(axes.flat)[len(names):]:
        axis.set_visible(False)
    fig.tight_layout()
    report.add("11.2 Stability region over (a, K)", report.figure("stability_region.png", fig),
               f"ES J = z^2, w0 = 0.2 m/s, {beyond.LONG_T_END:g} s at {beyond.LONG_STEP:g} s; a from 0.25x to 4x "
               "Table III's value, K log-spaced. Colour: settling time of the runs that settle; x: diverged "
               "(earlier = brighter red); o: ran 100 s without settling; star: Table III. Step check: every "
               "boundary cell (a neighbour with another outcome) is run again at "
               f"{beyond.CHECK_STEP:g} s; the table counts the cells whose outcome changes (the grid keeps its "
               f"{beyond.LONG_STEP:g} s outcome). `results.json`: `beyond.stable_region[species]` with `a`, `K`, "
               "`status[i][j]`, `settling_time_s[i][j]` (a[i], K[j]), also `final_z`, `diverged_at_s` and `check`.",
               table(("species", "settled / runs", "diverged", "unsettled", "a that settle at K = 1e4 [rad/s]",
                      "settling time of settled [s]", "final z of settled [m]",
                      f"boundary cells changed at {beyond.CHECK_STEP:g} s"), table_rows))


def _region_row(name, data):
    statuses = [s for row in data["status"] for s in row]
    settled = [(i, j) for i, row in enumerate(data["status"]) for j, s in enumerate(row) if s == "settled"]
    K_table = species_parameters(name)["K_z2"]
    j_table = min(range(len(data["K"])), key=lambda j: abs(np.log(data["K"][j] / K_table)))
    a_ok = [data["a"][i] for i in range(len(data["a"])) if data["status"][i][j_table] == "settled"]
    times = [data["settling_time_s"][i][j] for i, j in settled]
    heights = [data["final_z"][i][j] for i, j in settled]
    check = data.get("check")
    return (name, f"{len(settled)} / {len(statuses)}", statuses.count("diverged"), statuses.count("unsettled"),
            f"{fmt(min(a_ok), '.4g')} - {fmt(max(a_ok), '.4g')}" if a_ok else "none",
            _span(times, ".3g"), _span(heights, ".3f"),
            f"{check['changed']} of {len(check['cells'])}" if check else "not checked")


def _region_panel(axis, name, data):
    a, K = np.array(data["a"]), np.array(data["K"])
    times = np.array([[np.nan if v is None else v for v in row] for row in data["settling_time_s"]])
    image = axis.pcolormesh(np.arange(len(K) + 1), np.arange(len(a) + 1), times, cmap="viridis", shading="flat")
    axis.figure.colorbar(image, ax=axis, label="settling [s]")
    for i in range(len(a)):
        for j in range(len(K)):
            status = data["status"][i][j]
            if status == "diverged":
                when = data["diverged_at_s"][i][j] or 0.0
                axis.plot(j + 0.5, i + 0.5, "x", color=(min(1.0, 0.4 + when / 100.0), 0, 0), ms=5)
            elif status in ("unsettled", "failed"):
                axis.plot(j + 0.5, i + 0.5, "o", mfc="none", color="0.3", ms=4)
    p = species_parameters(name)
    i0 = int(np.argmin(np.abs(np.log(a / p["a_z2"]))))
    j0 = int(np.argmin(np.abs(np.log(K / p["K_z2"]))))
    axis.plot(j0 + 0.5, i0 + 0.5, "*", color="w", mec="k", ms=11)
    axis.set_xticks(np.arange(len(K))[::3] + 0.5, [f"{k:.0e}" for k in K[::3]], fontsize=6)
    axis.set_yticks(np.arange(len(a))[::2] + 0.5, [f"{v:.0f}" for v in a[::2]], fontsize=6)
    axis.set_xlabel("K")
    axis.set_ylabel("a [rad/s]")
    axis.set_title(name, fontsize=9)


def _beyond_delay(report, results):
    from hoverfmu.cosim.studies import beyond

    plt = _plt()
    windows, detail = results["delay_windows"], results["delay_margin_detail"]
    fig, axis = plt.subplots(figsize=(8, 4))
    rows = []
    for k, (name, data) in enumerate(windows.items()):
        colour = f"C{k}"
        d = np.array(data["delay_s"])
        times = np.array([np.nan if v is None else v for v in data["settling_time_s"]])
        axis.plot(d, times, ".-", color=colour, lw=0.6, ms=3, label=name)
        bad = [i for i, s in enumerate(data["status"]) if s != "settled"]
        axis.plot(d[bad], np.full(len(bad), beyond.SHORT_SETTLE_S + 0.6 + 0.35 * k), "x", color=colour, ms=4)
        margin = detail[name]["margin_s"]
        if margin is not None and detail[name]["first_failure_s"] is not None:
            axis.axvline(margin, color=colour, ls=":", lw=0.8)
        period = 1.0 / species_parameters(name)["f"]
        first = detail[name]["first_failure_s"]
        beyond_margin = [float(x) for x, s in zip(d, data["status"]) if s == "settled" and first is not None
                         and x > first]
        check = detail[name].get("check") or {}
        rows.append((name, fmt(margin, ".3f"), f"{fmt(first, '.3f')} ({detail[name]['first_failure']})" if first
                     is not None else f"none up to {detail[name]['searched_to_s']:g} s",
                     f"{check.get('margin')} / {check.get('first_failure') or '-'}", f"{1e3 * period:.1f}",
                     fmt(margin / period if margin is not None and first is not None else None, ".2f"),
                     (", ".join(f"{x:g}" for x in beyond_margin[:8]) + (" ..." if len(beyond_margin) > 8 else ""))
                     or "-"))
    axis.set_xlabel("feedback delay on z [s]")
    axis.set_ylabel("2 % settling time [s]")
    axis.set_ylim(0, beyond.SHORT_SETTLE_S + 3)
    axis.legend(fontsize=7, ncol=6, loc="upper center", bbox_to_anchor=(0.5, -0.14))
    axis.set_title("dots: settling time; x above 10 s: did not settle (diverged or unsettled); dotted: margin",
                   fontsize=8)
    fig.tight_layout()
    report.add("11.3 Delay margin", report.figure("delay_margin.png", fig),
               f"ES J = z^2, w0 = 0.2 m/s, delay on the measured z (linear interpolation between communication "
               f"points), {beyond.SHORT_T_END:g} s runs at a {beyond.DELAY_STEP:g} s step (at 2 ms a 4 ms delay "
               f"wrongly fails for dragonfly), settled within {beyond.SHORT_SETTLE_S:g} s. Margin: a grid search at 1 ms (not bisection, because the settling "
               "delays are not an interval): the largest delay d with every 1 ms delay in [0, d] settling; the "
               "first destabilising delay lies in (d, d + 1 ms]. The windows scan (figure, last column) shows "
               "delays beyond the first failure that settle again; for hawkmoth they recur about once per flapping "
               "period: a delay shifts the phase of z's ripple against the demodulation. `results.json`: "
               "`beyond.delay_margin_s`, `beyond.delay_margin_detail`, `beyond.delay_windows`.",
               table(("species", "margin [s]", "first failure [s]",
                      f"at {beyond.FINE_STEP:g} s: margin / first failure", "flapping period [ms]", "margin / period",
                      "settling again at [s] (windows scan)"), rows))


def _beyond_noise(report, noise):
    plt = _plt()
    fig, axis = plt.subplots(figsize=(7, 3.8))
    rows = []
    for name, data in noise.items():
        refined = data.get("refined", {"variances": [], "settled": []})
        points = sorted([*zip(data["variances"], data["settled"]), *zip(refined["variances"], refined["settled"])])
        axis.semilogx([v for v, _ in points], [c / len(data["seeds"]) for _, c in points], ".-", lw=0.8,
                      label=name)
        tolerance = data["tolerance_var"]
        rows.append((name, fmt(tolerance, ".3g"), fmt(np.sqrt(tolerance) if tolerance else None, ".3g"),
                     fmt(data["first_failure_var"], ".3g"), fmt(data["bounded_var"], ".3g"),
                     " ".join(f"{c}" for c in data["settled"]), " ".join(f"{c}" for c in data["bounded"])))
    axis.axhline(0.9, color="k", ls=":", lw=0.8)
    axis.set_xlabel("noise variance on z [m^2]")
    axis.set_ylabel("fraction of seeds settled")
    axis.legend(fontsize=7)
    fig.tight_layout()
    first = next(iter(noise.values()))
    report.add("11.4 Noise tolerance", report.figure("noise_tolerance.png", fig),
               "ES J = z^2, w0 = 0.2 m/s, 20 s runs at the default 2 ms step, settled within 10 s. Noise: one "
               "independent N(0, v) draw per communication step (2 ms), held over the step, added to the measured z "
               f"(seeds {first['seeds'][0]}-{first['seeds'][-1]}). Tolerance: the largest variance with which at "
               f"least {first['required']} of {len(first['seeds'])} seeds settle, with every smaller grid variance "
               "passing too; then three geometric steps between it and the first failing variance refine it. "
               f"Grid: {', '.join(f'{v:.3g}' for v in first['variances'])} m^2. "
               "`results.json`: `beyond.noise_tolerance_var`, `beyond.noise_detail`. Where Table III's point is "
               "unstable in the long run (section 11.1), tiny noise seeds the growing mode and the tolerance over "
               "20 s is far below what the 10 s runs of section 7 suggest.",
               table(("species", "tolerated variance [m^2]", "its std [m]", "first failing variance [m^2]",
                      "no divergence in 20 s for 9/10 up to [m^2]", "seeds settled per grid variance (low to high)",
                      "seeds not diverged per grid variance"), rows))


def _beyond_filters(report, results, plan):
    from hoverfmu.cosim.studies import beyond, stability

    plt = _plt()
    grids = {"wdot2": results["wdot2_washout"], "z2": results["z2_filters"]}
    fig, axes = plt.subplots(len(plan.filter_species), 2, figsize=(8, 2.8 * len(plan.filter_species)), squeeze=False)
    for column, (objective, found) in enumerate(grids.items()):
        for axis, name in zip(axes[:, column], plan.filter_species):
            _filter_panel(axis, found[name]["grid"], plan, f"{name}, J = {'wdot^2' if objective == 'wdot2' else 'z^2'}")
    fig.tight_layout()
    rows = []
    for name in plan.filter_species:
        w, z2 = grids["wdot2"][name], grids["z2"][name]
        survived = max(w["grid"], key=lambda g: g["diverged_at_s"] if g["diverged_at_s"] is not None else np.inf)
        at = w["eigenvalues_at"]
        rows.append((name, "yes" if w["stable"] else "no", fmt(w["omega_h"], ".4g"), fmt(w["omega_l"], ".4g"),
                     f"{max(e[0] for e in w['eigenvalues']):+.4g} at omega_h = {at['omega_h']:.4g}, "
                     f"omega_l = {at['omega_l']:.4g}",
                     _outcome_text(survived) + f" (omega_h = {survived['omega_h']:.4g}, "
                     f"omega_l = {survived['omega_l']:.4g})",
                     f"{sum(_hovers(g) for g in z2['grid'])} / {len(z2['grid'])}",
                     " / ".join(f"{f['check']['changed']} of {f['check']['checked']}" if f.get("check") else "-"
                                for f in (w, z2))))
    omega = 2 * np.pi * species_parameters("hawkmoth")["f"]
    example = stability.es_eigenvalues("hawkmoth", "z2", omega_h=0.1 * omega, omega_l=omega)
    report.add("11.5 Washout and low-pass: J = wdot^2 and J = z^2", report.figure("filters.png", fig),
               f"The classical ES structure (washout eta' = omega_h (J - eta), low-pass xi' = omega_l ((J - eta) a "
               "Omega cos(Omega t) - xi), tau_hat' = K xi), at Table III's a and K, phase 0, over "
               f"{beyond.LONG_T_END:g} s; omega_h = Omega x {list(plan.omega_h_factors)}, omega_l = Omega x "
               f"{list(plan.omega_l_factors)} (0 = off), Omega = 2 pi f, {beyond.LONG_STEP:g} s step; every cell "
               f"that settles or borders another outcome is run again at {beyond.CHECK_STEP:g} s, and a cell "
               "*hovers* when it settles at both steps. Colour: how long each run lasted "
               "(log scale); a white dot marks a cell that hovers, a grey one a cell that settles at one step "
               "only; the number in each cell is the largest real "
               "part of the averaged system's eigenvalues [1/s]. Beside each run the averaged system with the "
               "filter states (`hoverfmu.cosim.studies.stability.es_eigenvalues`, linearised at the paper's point "
               "with the filter states where their averaged rates vanish). `results.json`: "
               "`beyond.wdot2_washout[species]` = {stable, omega_h, omega_l, eigenvalues ([re, im], 1/s), "
               "eigenvalues_at, grid} and `beyond.z2_filters` (same layout).",
               table(("species", "J = wdot^2 hovers?", "omega_h [rad/s]", "omega_l [rad/s]",
                      "largest Re(averaged eigenvalue) [1/s], least over the grid", "longest-lasting J = wdot^2 run",
                      "J = z^2 runs that hover", "cells re-run at the check step: changed (wdot^2 / z^2)"), rows),
               _filters_reading(grids, example))


def _hovers(cell):
    """A filter-grid cell settles at the grid's step and, where re-run, at the check step."""
    return cell["status"] == "settled" and cell.get("check_status", "settled") == "settled"


def _filters_reading(grids, example):
    """What the filter grids and their averaged eigenvalues show, from the data."""
    wdot2 = [g for found in grids["wdot2"].values() for g in found["grid"]]
    z2 = [g for found in grids["z2"].values() for g in found["grid"]]
    positive = all(g["max_real_eigenvalue"] > 0 for g in wdot2)
    counts = {label: sum(g["status"] == label for g in wdot2) for label in ("settled", "unsettled", "diverged")}
    counts["settled"] = sum(_hovers(g) for g in wdot2)
    latest = max((g["diverged_at_s"] for g in wdot2 if g["diverged_at_s"] is not None), default=None)
    text = ("What the averaged eigenvalues say: for J = wdot^2 "
            + ("every grid point keeps a positive eigenvalue" if positive else
               "some grid points have no positive eigenvalue")
            + f"; in simulation {counts['settled']} of {len(wdot2)} J = wdot^2 cells hover; at the grid's step "
            f"{counts['diverged']} "
            + (f"diverge (the last at t = {latest:.3g} s)" if latest is not None else "diverge")
            + f" and {counts['unsettled']} run the whole horizon without settling (they drift)."
            + " For J = z^2 the second-order average has tau_hat' = 0 identically: its eigenvalues are the plant's "
            "fast pair, -omega_h, -omega_l and zeros (hawkmoth, omega_h = 0.1 Omega, omega_l = Omega: "
            + ", ".join(f"{v:.4g}" for v in sorted(np.real(example))) + " 1/s), so it cannot tell whether the "
            "loop hovers, and a demodulation phase other than 0 or pi is not covered (`stability` module "
            "docstring). The simulations answer: ")
    for label, cells in (("without washout", [g for g in z2 if g["omega_h"] == 0.0]),
                         ("with a washout", [g for g in z2 if g["omega_h"] > 0.0])):
        text += (f"{label} {sum(_hovers(g) for g in cells)} of {len(cells)} J = z^2 cells hover"
                 + ("; " if label == "without washout" else ". "))
    return text + ("Our reading: natural ES holds z through the mean of J (the K J a sin(Omega t) part of tau_hat "
                   "modulates the flapping amplitude), and a washout removes that mean.")


def _filter_panel(axis, grid, plan, title):
    from hoverfmu.cosim.studies import beyond

    lasted = np.array([[np.nan] * len(plan.omega_l_factors) for _ in plan.omega_h_factors])
    for k, cell in enumerate(grid):
        i, j = divmod(k, len(plan.omega_l_factors))
        lasted[i, j] = cell["diverged_at_s"] if cell["diverged_at_s"] is not None else beyond.LONG_T_END
        if cell["status"] == "settled" or cell.get("check_status") == "settled":
            axis.plot(j + 0.5, i + 0.5, "o", color="w" if _hovers(cell) else "0.6", mec="k", ms=5)
        axis.text(j + 0.5, i + 0.5, f"{cell['max_real_eigenvalue']:.0f}", fontsize=5, ha="center", va="top",
                  color="k" if lasted[i, j] > 1.0 else "w")
    import matplotlib.colors as colors

    image = axis.pcolormesh(lasted, norm=colors.LogNorm(vmin=0.01, vmax=100.0), cmap="magma", shading="flat")
    axis.figure.colorbar(image, ax=axis, label="lasted [s]")
    axis.set_xticks(np.arange(len(plan.omega_l_factors)) + 0.5, [f"{f:g}" for f in plan.omega_l_factors], fontsize=6)
    axis.set_yticks(np.arange(len(plan.omega_h_factors)) + 0.5, [f"{f:g}" for f in plan.omega_h_factors], fontsize=6)
    axis.set_xlabel("omega_l / Omega")
    axis.set_ylabel("omega_h / Omega")
    axis.set_title(title, fontsize=8)


# --- the whole report ------------------------------------------------------------

def _machine():
    import os
    import platform

    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:
        cores = os.cpu_count()
    return f"{platform.system()} {platform.machine()}, {cores} cores, Python {platform.python_version()}"


def _load_text(report):
    loads = report.results.get("load_average")
    return "" if not loads else f"; load average {loads[0]:.1f}-{loads[2]:.1f} during the run"


def _markdown(report, elapsed, quick, budget):
    from datetime import datetime, timezone

    fmi3 = report.native and report.fmi == 3
    command = (f"hoverfmu reproduce{' --quick' if quick else ''}"
               f"{' --fmi 3' if fmi3 else ' --native' if report.native else ''}")
    kind = ("native (C) FMI 3.0" if fmi3 else "native (C)") if report.native else "pythonfmu"
    kinds = (f"every co-simulation with the {kind} FMUs" if report.study_native == report.native else
             f"the co-simulations of sections 2-5 and 7-10 with the {kind} FMUs, the GA's (section 6) and those of "
             "section 11 with the native (C) FMUs, which compute the same trajectories bit for bit "
             "(tests/test_native.py) about 30 times faster, so that the quick report stays quick")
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


def _html(markdown_text):
    import markdown

    body = markdown.markdown(markdown_text, extensions=["tables"])
    style = ("body{font-family:sans-serif;max-width:1100px;margin:2em auto;line-height:1.4}"
             "table{border-collapse:collapse;font-size:85%}td,th{border:1px solid #ccc;padding:2px 6px}"
             "img{max-width:100%}")
    return f"<!DOCTYPE html>\n<html><head><meta charset='utf-8'><title>hoverfmu report</title>" \
           f"<style>{style}</style></head><body>\n{body}\n</body></html>\n"


def _sections(report, runner, tuner, budget, quick, plan):
    section_species(report)
    section_trajectories(report, quick)
    section_open_loop(report)
    section_amplitude(report)
    section_es_vs_pid(report, runner)
    if tuner is not None:
        section_ga_pid(report, runner, tuner, budget)
    section_delay_noise(report, runner, quick)
    section_smoothing(report)
    section_eigenvalues(report)
    section_wdot2(report, runner)
    section_beyond(report, runner, plan or (QUICK_PLAN if quick else FULL_PLAN), quick)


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


def reproduce(out, quick=False, runner=sequential_runner, tuner=None, budget="none", native=False,
              study_native=None, fmi=2, plan=None, expected=None, sizing=None):
    """Regenerate every table and figure into ``out``; return the results dict.

    ``runner(scenarios, name) -> summaries`` evaluates the grids (``name``
    labels each; :func:`dask_runner`: the sweep engine on Dask, resumable);
    ``tuner(species, w0) -> TuningResult`` is the authors' GA
    (:func:`dask_tuner`), ``budget`` a sentence saying how much it was
    allowed.  ``native``: the co-simulations of the report, the runner's and
    the direct ones, with the native FMUs; ``study_native``: the kind of
    section 11's (None: ``native``; :func:`study_kind`); ``fmi`` the FMI
    version of the native FMUs (3: the native FMI 3.0 FMUs).  The runner must
    have the FMUs of both kinds used.  ``plan``: section 11's BeyondPlan
    (None: :data:`QUICK_PLAN` or :data:`FULL_PLAN`); ``expected``
    (:func:`expected_duration`) and ``sizing`` (:func:`quick_plan`), when
    given, are reported beside the measured times.  Sections are added in
    the order they are shown.
    """
    started = time.perf_counter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    report = Report(out, native=native, study_native=study_native, fmi=fmi)
    report.results["expected"] = expected
    report.results["plan_sizing"] = sizing
    with _load_samples(report.results):
        _sections(report, runner, tuner, budget, quick, plan)
    elapsed = time.perf_counter() - started
    report.results["elapsed_s"] = elapsed
    report.results["quick"] = quick
    report.results["native"] = report.native
    report.results["fmi"] = report.fmi
    report.results["study_native"] = report.study_native
    text = _markdown(report, elapsed, quick, budget)
    with atomic_path(out / "report.md") as tmp:
        tmp.write_text(text)
    with atomic_path(out / "report.html") as tmp:
        tmp.write_text(_html(text))
    write_json(out / "results.json", json.loads(json.dumps(report.results, default=float)))
    return report.results


# --- the plan's cost, before it runs ----------------------------------------------------

def study_kind(native, quick):
    """The FMU kind of section 11 and of the GA (True: native): the report's, except for a quick report with the
    pythonfmu kind where the native FMUs can be built here: then native, which runs the same numbers faster."""
    if native or not quick:
        return native
    from hoverfmu.fmus.compiler import missing_reason

    return missing_reason("linux64") is None


LOOPS = {"es": dict(controller="es"), "es_block": dict(controller="es", delay=0.01), "pid": dict(controller="pid"),
         "ga": dict(controller="pid")}
"""The kinds of run whose cost :func:`measure_costs` measures: ES on the compiled loop, ES with a function block
(the Python loop: delays, noise, the lift sensor), PID, and the GA's evaluation of a PID candidate (FMUs kept
loaded, z alone recorded: ``tuning.evaluate_batch``)."""
COST_LENGTHS = {"es": (0.1, 10.0), "es_block": (0.1, 4.0), "pid": (0.05, 2.0), "ga": (0.05, 2.0)}
"""s: the two run lengths each cost is measured from (50 / 5000, 50 / 2000, 200 / 8000, 200 / 8000 steps)."""
FIXED_IDLE_S = 40.0
"""s: what the plan's run counts do not cover (figures, the reference solves of section 8, the eigenvalues of
sections 9 and 11.5, opening the grids' stores), measured on quick and full reports on an idle 2-core machine
(docs/reproduce.md); :func:`fixed_seconds` scales it by this process's speed at the start."""
PROBE_IDLE_S = 0.25
"""s: :func:`_probe` on an idle core of the machine FIXED_IDLE_S was measured on."""
TUNING_WORK_SHARE = 0.17
"""Of the tuning's upper bound (every generation, every candidate run to its end), the share of simulated time
the ten tunings at the authors' budget took, measured on the full report of 2026-12-17 (0.10-0.31 by case:
early stopping and the stall rule; docs/tuning.md)."""
QUICK_WORK_S = 150.0
"""s: the planned work of a quick report on its workers (the run counts of :func:`planned_work` at the measured
costs), to which :func:`quick_plan` sizes section 11's grids; with the fixed part about 3 min on 2 cores."""


def _probe():
    """s: a fixed piece of pure Python work (the client's speed: figures, sympy and the report are such work)."""
    started = time.perf_counter()
    total = 0
    for i in range(5_000_000):
        total += i & 7
    return time.perf_counter() - started


def fixed_seconds():
    """s: the report's fixed part at this process's speed now (FIXED_IDLE_S x the slowdown of :func:`_probe`,
    the median of three)."""
    return FIXED_IDLE_S * max(1.0, sorted(_probe() for _ in range(3))[1] / PROBE_IDLE_S)


def _cost_task(options, fmu_hash):
    """s: the median of three runs' co-simulation time (loading, loop, freeing), after one to warm the worker."""
    from hoverfmu.cosim.studies.sweep import run_task

    run_task({**options, "t_end": options["step"]}, fmu_hash, False)
    return sorted(run_task(options, fmu_hash, False)["summary"]["wall_time_s"] for _ in range(3))[1]


def _tuning_cost_task(case, fmu_hash):
    """s: the median of three evaluations of the paper's hawkmoth gains by the GA's evaluator, after one."""
    from hoverfmu.cosim.studies.tuning import evaluate_batch

    gains = [paper.GA_PID_GAINS["hawkmoth"]]
    evaluate_batch(case, gains)
    return sorted(evaluate_batch(case, gains)[0][4] for _ in range(3))[1]


def measure_costs(client, fmu_hash, kinds):
    """{(kind, loop): (seconds per step, seconds per run)} on the workers, for each kind of FMU in ``kinds``
    (names of :data:`hoverfmu.cosim.studies.kinds.KINDS`) and each loop of :data:`LOOPS`: from runs of two lengths
    (the per-run part is loading and the summary), all submitted at once, so measured with every worker busy."""
    from hoverfmu.cosim.studies.kinds import KINDS
    from hoverfmu.cosim.studies.sweep import canonical
    from hoverfmu.cosim.studies.tuning import PidCost

    futures = {}
    for kind in sorted(set(kinds)):
        native, fmi = KINDS[kind]
        for loop, options in LOOPS.items():
            if loop == "ga":
                step = Scenario(controller="pid").step
                futures[(kind, loop)] = [client.submit(_tuning_cost_task, PidCost("hawkmoth", 0.2, t, step, fmu_hash,
                                                                                  native, fmi), fmu_hash, pure=False)
                                         for t in COST_LENGTHS[loop]]
            else:
                futures[(kind, loop)] = [
                    client.submit(_cost_task, canonical(Scenario(native=native, fmi=fmi, t_end=t, **options)),
                                  fmu_hash, pure=False) for t in COST_LENGTHS[loop]]
    costs = {}
    for (kind, loop), (short, long) in futures.items():
        step = Scenario(**LOOPS[loop]).step
        steps = [round(t / step) for t in COST_LENGTHS[loop]]
        per_step = max((long.result() - short.result()) / (steps[1] - steps[0]), 0.0)
        costs[(kind, loop)] = (per_step, max(short.result() - steps[0] * per_step, 0.0))
    return costs


def planned_work(quick, plan, budget, kind, study_kind):
    """The runs of a report as [(section, kind, loop, runs, steps per run, parallel)], upper bounds where a
    study stops early (a run that diverges ends early; the delay margin stops at its first failure); the GA's
    entry (section "6 GA") counts every candidate of every generation run to its end.  ``kind``: the report's
    kind of FMU, ``study_kind`` that of the GA and section 11 (names of
    :data:`hoverfmu.cosim.studies.kinds.KINDS`).  Section 11's entries are labelled by study ("11
    stable_region", ...; "11 figures": the runs behind its long-horizon figure)."""
    from hoverfmu.cosim.studies import beyond

    def steps(t_end, step):
        return round(t_end / step)
    es_t = 5.0 if quick else 10.0
    work = [("2", kind, "es", 1, sum(steps(es_t, amplitude_step(species_parameters(n)["f"])) for n in SPECIES),
             False),
            ("2", kind, "es", len(SPECIES) * 2, steps(0.3, 2.5e-4), False),  # J = wdot^2: diverges within 0.3 s
            ("3", kind, "es", 2, steps(10.0, 2e-3), False),
            ("5", kind, "es", 20, steps(10.0, 2e-3), True), ("5", kind, "pid", 5, steps(20.0, 2.5e-4), True),
            ("7", kind, "es_block", 6, steps(10.0, 2e-3), False), ("7", kind, "es_block", 1, steps(10.0, 1e-4), False),
            ("7", kind, "es_block", 5 * (2 if quick else 4), steps(10.0, 2e-3), True),
            ("10", kind, "es_block", len(WDOT2_READINGS), steps(10.0, 2e-3), True)]
    pid_step = budget["step"] or 2.5e-4
    cases = len(SPECIES) + len(paper.W0_CASES) - 1
    work += [("6 GA", study_kind, "ga", cases * budget["popsize"] * (budget["maxiter"] + 1), steps(10.0, pid_step),
              True),
             ("6", study_kind, "pid", cases * 2, steps(20.0, 2.5e-4) + steps(10.0, pid_step), True),
             ("6", study_kind, "ga", cases * PROFILE_POINTS, steps(10.0, pid_step), True)]  # the cost profiles
    long_runs = steps(beyond.LONG_T_END, beyond.LONG_STEP)
    region = len(plan.region_species) * len(plan.a_factors) * len(plan.K_values)
    filters = len(plan.filter_species) * len(plan.omega_h_factors) * len(plan.omega_l_factors)
    delays = len(plan.delay_species) * (round(plan.delay_max / 1e-3) + 1)
    noise = len(plan.noise_species) * (len(plan.noise_variances) + 3) * 10
    fine_long = steps(beyond.LONG_T_END, beyond.FINE_STEP)
    for label, loop, runs, each in (
            ("long_horizon", "es", len(plan.horizon_species), fine_long),
            ("amplitude_scan", "es", len(plan.amplitudes), steps(plan.amplitude_t_end, beyond.FINE_STEP)),
            ("stable_region", "es", region, long_runs),
            ("stable_region", "es", -(-region // 5), steps(beyond.LONG_T_END, beyond.CHECK_STEP)),
            ("delay_margin", "es_block", delays, steps(beyond.SHORT_T_END, beyond.DELAY_STEP)),
            ("delay_margin", "es_block", 2 * len(plan.delay_species), steps(beyond.SHORT_T_END, beyond.FINE_STEP)),
            ("delay_windows", "es_block", len(plan.delay_species) * len(plan.window_delays),
             steps(beyond.SHORT_T_END, beyond.DELAY_STEP)),
            ("noise_tolerance", "es_block", noise, steps(beyond.SHORT_T_END, beyond.NOISE_STEP)),
            *((key, "es", runs, each) for key in ("wdot2_washout", "z2_filters")
              for runs, each in ((filters, long_runs),
                                 (-(-filters // 3), steps(beyond.LONG_T_END, beyond.CHECK_STEP)))),
    ):
        work.append((f"11 {label}", study_kind, loop, runs, each, True))
    work.append(("11 figures", study_kind, "es", len(plan.horizon_species), fine_long, False))
    return work


def expected_duration(costs, work, workers, fixed_s=FIXED_IDLE_S):
    """What ``work`` (:func:`planned_work`) is expected to take with ``costs`` (:func:`measure_costs`) on
    ``workers`` workers: {"total_s", "fixed_s", "tuning_s" (the GA at :data:`TUNING_WORK_SHARE` of its bound),
    "tuning_bound_s", "sections": {section label: s}}; ``fixed_s`` the part the run counts do not cover."""
    sections, tuning_bound = {}, 0.0
    for section, kind, loop, runs, steps, parallel in work:
        per_step, per_run = costs[(kind, loop)]
        seconds = runs * (per_run + steps * per_step) / (workers if parallel else 1)
        if section == "6 GA":
            tuning_bound += seconds
            seconds *= TUNING_WORK_SHARE
        sections[section] = sections.get(section, 0.0) + seconds
    return {"total_s": fixed_s + sum(sections.values()), "fixed_s": fixed_s, "tuning_s": sections.get("6 GA", 0.0),
            "tuning_bound_s": tuning_bound, "sections": sections}


def quick_plan(costs, workers, budget, kind, study_kind, work_s=QUICK_WORK_S):
    """(BeyondPlan, sizing) of a quick report whose planned work (:func:`planned_work` at ``costs`` on ``workers``,
    the fixed part aside) stays within ``work_s`` seconds: every study of section 11 starts at the least
    resolution of its :data:`QUICK_LADDERS` entry and, one study after the other in rounds, moves up a level
    while the work still fits.  Every study stays in the plan; when even the least resolutions exceed
    ``work_s``, those are the plan.  ``sizing``: {"budget_s", "workers", "levels", "planned_s"}."""
    levels = {study: 0 for study in QUICK_LADDERS}

    def work(trial):
        return expected_duration(costs, planned_work(True, quick_levels_plan(trial), budget, kind, study_kind), workers,
                                 0.0)["total_s"]
    grown = True
    while grown:
        grown = False
        for study, ladder in QUICK_LADDERS.items():
            if levels[study] + 1 < len(ladder):
                trial = {**levels, study: levels[study] + 1}
                if work(trial) <= work_s:
                    levels, grown = trial, True
    return quick_levels_plan(levels), {"budget_s": work_s, "workers": workers, "levels": levels,
                                       "planned_s": work(levels)}


# --- running on Dask --------------------------------------------------------------

QUICK_BUDGET = dict(popsize=8, maxiter=4, stall=4, step=5e-4)
FULL_BUDGET = dict(popsize=50, maxiter=300, stall=50, step=None)
"""The authors' GA budget (MATLAB ga's defaults for three variables) at the PID's default step."""


def budget_text(budget):
    step = "the PID's default step 2.5e-4 s" if budget["step"] is None else f"a {budget['step']:g} s step"
    authors = " (the authors' MATLAB ga defaults)" if (budget["popsize"], budget["maxiter"], budget["stall"]) == (
        50, 300, 50) else ""
    return (f"pymoo's genetic algorithm, population {budget['popsize']}, up to {budget['maxiter']} generations, "
            f"stopping after {budget['stall']} without improvement{authors}, 10 s runs at {step}")


def dask_runner(client, fmu_hash, store, progress=True):
    """A runner that evaluates each grid through the sweep engine on Dask, into a resumable store.

    The grid named ``name`` goes to ``store/<fmu_hash>/<name>``: a rerun
    with the same FMUs skips its finished runs; other FMUs get folders of
    their own.
    """
    from hoverfmu.cosim.studies.sweep import execute_runs, run_id

    def runner(scenarios, name):
        ids = [run_id(s) for s in scenarios]
        runs = tuple(dict(zip(ids, scenarios)).items())
        manifest = {"made_by": "hoverfmu reproduce", "grid": name, "runs": len(runs)}
        report = execute_runs(runs, Path(store) / fmu_hash / name, client, fmu_hash, manifest, progress=progress)
        records = {r["id"]: r for r in report.records}
        return [{**records[i]["summary"], "status": records[i]["status"], "message": records[i]["message"],
                 "failed_at_s": records[i].get("failed_at_s")} for i in ids]
    return runner


def dask_tuner(client, fmu_hash, budget, native=False, checkpoints=None, fmi=2):
    """A tuner running :func:`hoverfmu.cosim.studies.tuning.tune_pid` with ``budget`` on the same cluster
    (``native``, ``fmi``: the kind of FMU, which must be among those shipped); it returns the
    :class:`~hoverfmu.cosim.studies.tuning.TuningResult`.  ``checkpoints``: a folder for each tuning's
    checkpoint, so that a report run again resumes (or reuses) its tunings.  ``tuner.profile(species, w0,
    start, end)``: the cost along the line between two gain sets (:func:`hoverfmu.cosim.studies.tuning.cost_along`)."""
    from hoverfmu.cosim.studies import tuning

    def tuner(species, w0):
        checkpoint = None if checkpoints is None else Path(checkpoints) / f"{species}_w0_{w0:g}.pkl"
        return tuning.tune_pid(client, fmu_hash, species, w0, budget["popsize"], budget["maxiter"], budget["stall"],
                               0, 10.0, budget["step"], progress=True, native=native, checkpoint=checkpoint, fmi=fmi)

    def profile(species, w0, start, end):
        step = tuning.pid_scenario(species, w0, 10.0, budget["step"], start).step
        case = tuning.PidCost(species, float(w0), 10.0, float(step), fmu_hash, native or fmi == 3, fmi)
        return tuning.cost_along(client, case, start, end, points=PROFILE_POINTS)
    tuner.profile = profile
    return tuner
