"""Section 11 of the report, "Beyond the paper": its introduction with the plan's coverage, the studies of
``hoverfmu.cosim.studies.beyond`` run in turn (each written by a ``beyond_*`` module: 11.1-11.5) and their
wall times beside the expected ones (11.6)."""

import time

from hoverfmu.fmus.common.species import SPECIES

from .beyond_delay import section_delay_margin
from .beyond_filters import section_filters
from .beyond_horizon import section_long_horizon
from .beyond_noise import section_noise_tolerance
from .beyond_region import section_region
from .planner import FULL_PLAN, QUICK_LADDERS
from .report import fmt, table


def _plan_text(plan, quick, levels=None):
    """Which species and grids this run covered, and (quick) how it was chosen and what the full run adds."""
    def names(species):
        return "all six species" if tuple(species) == tuple(SPECIES) else ", ".join(species)
    text = (f"Coverage of this {'quick' if quick else 'full'} run: long horizon for {names(plan.horizon_species)} "
            f"and {len(plan.amplitudes)} hawkmoth dither amplitudes; stability region {len(plan.a_factors)} x "
            f"{len(plan.K_values)} (a x K) for {names(plan.region_species)}; delay margin to {plan.delay_max:g} s "
            f"and {len(plan.window_delays)} window delays for {names(plan.delay_species)}; noise tolerance for "
            f"{names(plan.noise_species)} on {len(plan.noise_variances)} variances x 10 seeds; filters (washout, "
            f"low-pass) {len(plan.omega_h_factors)} x {len(plan.omega_l_factors)} for {names(plan.filter_species)}.")
    if levels is not None:
        chosen = ", ".join(f"{k} {v + 1} of {len(QUICK_LADDERS[k])}" for k, v in levels.items())
        text += (f" The quick plan is fixed by the command and the kind of FMU of these studies, whatever the "
                 f"machine's speed (resolution {chosen}).")
    if quick:
        full = FULL_PLAN
        text += (f" The full run (`hoverfmu reproduce --native`) does the stability region "
                 f"{len(full.a_factors)} x {len(full.K_values)} and every other study for all six species, "
                 f"{len(full.noise_variances)} noise variances, delays to {full.delay_max:g} s and a "
                 f"{len(full.omega_h_factors)} x {len(full.omega_l_factors)} filter grid.")
    return text


def _timed(timings, key, function, *args, **kwargs):
    """``function(*args, **kwargs)``, its wall time [s] stored as ``timings[key]``."""
    started = time.perf_counter()
    value = function(*args, **kwargs)
    timings[key] = time.perf_counter() - started
    return value


FIGURE_EVERY = 10
"""The long-horizon figure keeps every FIGURE_EVERY-th recorded point of the grid's runs (recorded every 1 ms:
a point every 10 ms, 10 000 over 100 s)."""


def _thinning(report, figure_runs):
    """A runner for the long-horizon grid that co-simulates each run once for its summary and its figure
    (:func:`.report.thinned_run`, in parallel on the workers), the thinned (t, z) of each in ``figure_runs``
    by species."""
    from .report import thinned_run

    def runner(scenarios, name):
        done = report.compute([(thinned_run, (s, FIGURE_EVERY)) for s in scenarios])
        figure_runs.update((s.species, trace) for s, (_, trace) in zip(scenarios, done))
        return [summary for summary, _ in done]
    return runner


def section_beyond(report, runner, plan, quick):
    """11. The studies of ``hoverfmu.cosim.studies.beyond``, each a figure and a table; ``results["beyond"]``."""
    from hoverfmu.cosim.studies import beyond

    kind, timings, started = report.study_kind, {}, time.perf_counter()
    results = report.results["beyond"] = {"plan": plan.as_dict(), "timing_s": timings}
    report.add("11. Beyond the paper", "Studies the paper does not make, with the same FMUs, each grid through the "
               "sweep engine (resumable, parallel). Definitions (`hoverfmu.cosim.studies.beyond`): a run *diverges* "
               "when the co-simulation stops before its horizon (|z| > 1 km, a non-finite state, or a refused step); "
               "it *settles within T* when it reaches its horizon and z stays within 2 % of its final value from T "
               "on (stepinfo's settling time <= T); *unsettled* runs reach the horizon without settling. Nothing "
               "here is the paper's result. " + _plan_text(plan, quick, report.results.get("plan_levels")))
    figure_runs = {}
    results["long_horizon"] = _timed(timings, "long_horizon", beyond.long_horizon, _thinning(report, figure_runs),
                                     plan.horizon_species, kind)
    results["amplitude_scan_hawkmoth"] = _timed(
        timings, "amplitude_scan", beyond.amplitude_scan, runner, "hawkmoth", plan.amplitudes, kind,
        t_end=plan.amplitude_t_end, settle_within=plan.amplitude_t_end / 2)
    results["stable_region"] = _timed(timings, "stable_region", beyond.stability_region, runner,
                                      plan.region_species, plan.a_factors, plan.K_values, kind)
    section_long_horizon(report, results, plan, figure_runs)
    section_region(report, results["stable_region"])
    detail = _timed(timings, "delay_margin", beyond.delay_margin, runner, plan.delay_species, kind,
                    max_delay=plan.delay_max)
    results["delay_margin_s"] = {n: d["margin_s"] for n, d in detail.items()}
    results["delay_margin_detail"] = detail
    results["delay_windows"] = _timed(timings, "delay_windows", beyond.delay_windows, runner, plan.delay_species,
                                      plan.window_delays, kind)
    section_delay_margin(report, results)
    noise = _timed(timings, "noise_tolerance", beyond.noise_tolerance, runner, plan.noise_species,
                   plan.noise_variances, kind=kind)
    results["noise_tolerance_var"] = {n: d["tolerance_var"] for n, d in noise.items()}
    results["noise_detail"] = noise
    section_noise_tolerance(report, noise)
    for objective, key in (("wdot2", "wdot2_washout"), ("z2", "z2_filters")):
        results[key] = _timed(timings, key, beyond.filter_grid, runner, plan.filter_species, objective,
                              plan.omega_h_factors, plan.omega_l_factors, kind)
    section_filters(report, results, plan)
    timings["section 11 in all (with figures and their direct runs)"] = time.perf_counter() - started
    expected = (report.results.get("expected") or {}).get("sections", {})
    in_all = sum(v for k, v in expected.items() if k.startswith("11 "))
    rows = [(k, fmt(expected.get(f"11 {k}", in_all if k.startswith("section 11") else None), ".1f"), f"{v:.1f}")
            for k, v in timings.items()]
    report.add("11.6 Time of the studies", "Wall time of each study's grids on this run's cluster (a resumed run "
               "counts only what it ran), beside what was expected before the run from the measured cost of a run "
               "of each kind (upper bounds where a study stops early; the last row without figures and "
               "eigenvalues):", table(("study", "expected [s]", "wall time [s]"), rows))
