"""Section 12 of the report: light-source seeking, ES fed only the intensity of a point light (LightSensor FMU).

Every species hovers, or not, with the light at :data:`LIGHT_Z`: where (the cycle-mean z over the last
2 s against the light's altitude) and how fast (the 2 % settling time of the cycle-mean z); then, for the
hawkmoth, transport delays and noise on the intensity, and the co-simulation against the reference
solver with a delay.  The runs use the study kind of FMU (``Report.study_kind``: native in a quick report).
"""

import numpy as np

from hoverfmu.cosim.hover.metrics import cycle_mean, step_metrics
from hoverfmu.cosim.hover.reference_solver import reference_solve
from hoverfmu.fmus.common import light
from hoverfmu.fmus.common.species import SPECIES

from .report import fmt, pyplot, table, thin

LIGHT_Z = light.DEFAULT_LIGHT_Z
"""The light's altitude of the section, m (20 cm below the start; z is positive downward)."""
LAST_S = 2.0
"""The hover altitude is the mean z over the run's last LAST_S seconds, m."""


def _scenario(report, **options):
    kind = report.study_kind
    return report.scenario(objective="light", light_z=LIGHT_Z, **options).with_options(native=kind.native,
                                                                                       fmi=kind.fmi)


def hover_figures(result, frequency):
    """(mean z over the last LAST_S s [m], 2 % settling time of the cycle-mean z [s]) of a light run.

    NaN settling for a run still outside the band within LAST_S of its end (it drifts), NaNs for a run that
    did not end."""
    t, z = result.column("time"), result.column("z")
    if result.status != "ok" or len(t) < 3:
        return float("nan"), float("nan")
    settling = step_metrics(t, cycle_mean(t, z, frequency))[1]
    return float(np.mean(z[t >= t[-1] - LAST_S])), settling if settling <= t[-1] - LAST_S else float("nan")


def _hover_run(place, scenario):
    """(result, {status, hover_z, settling_time_s}) of one light run at ``place`` (:meth:`Report.compute`)."""
    from .report import co_simulate

    result, summary = co_simulate(place, scenario)
    hover_z, settling = hover_figures(result, scenario.setup.frequency)
    return result, {"status": summary["status"], "hover_z": hover_z, "settling_time_s": settling}


def _species_rows(scenarios, runs, axis):
    """Rows of the table and {species: {...}} for results.json of the species' runs; their curves on ``axis``."""
    rows, found = [], {}
    for name, scenario, (result, summary) in zip(SPECIES, scenarios, runs):
        hover_z, settling = summary["hover_z"], summary["settling_time_s"]
        sensor = scenario.setup.sensor
        level = light.light_intensity(hover_z, LIGHT_Z, sensor["P"], sensor["r0"]) \
            / light.peak_intensity(sensor["P"], sensor["r0"]) if np.isfinite(hover_z) else float("nan")
        found[name] = {"status": summary["status"], "hover_z": hover_z, "above_light_m": LIGHT_Z - hover_z,
                       "settling_time_s": settling, "intensity_over_peak": level}
        rows.append((name, summary["status"], fmt(hover_z, ".4f"), fmt(LIGHT_Z - hover_z, ".4f"), fmt(level, ".3f"),
                     fmt(settling, ".2f")))
        t = result.column("time")
        axis.plot(*thin(t, cycle_mean(t, result.column("z"), scenario.setup.frequency)), lw=0.8, label=name)
    return rows, found


def _study_rows(summaries, labels):
    return [(label, s["status"], fmt(s["hover_z"], ".4f"), fmt(s["settling_time_s"], ".2f"))
            for label, s in zip(labels, summaries)]


def _reference_error(place, scenario):
    """max |z - z_ref| / max |z_ref| of ``scenario``, co-simulation at ``place`` against the reference solver."""
    from .report import co_simulate

    result, _ = co_simulate(place, scenario)
    reference = reference_solve(scenario.setup)
    z, z_ref = result.column("z"), reference.column("z")
    return float(np.max(np.abs(z - z_ref)) / np.max(np.abs(z_ref)))


def _settings(quick):
    """The section's runs: (t_end s, delays s, noise variances (W/m^2)^2, seeds, the reference check's delay s
    and t_end s)."""
    if quick:
        return 10.0, (0.01, 0.02), (1e-3, 1e-1), (1,), 0.02, 2.0
    return 20.0, (0.01, 0.02, 0.03, 0.04), (1e-3, 1e-2, 1e-1, 1.0), (1, 2, 3), 0.02, 5.0


def _scenarios(report, quick):
    """(the species' scenarios, the hawkmoth's with a delay or noise, the reference check's)."""
    t_end, delays, variances, seeds, check_delay, check_end = _settings(quick)
    hovering = [_scenario(report, species=name, t_end=t_end) for name in SPECIES]
    studied = [_scenario(report, delay=d, t_end=t_end) for d in delays] + \
        [_scenario(report, noise_var=v, seed=s, t_end=t_end) for v in variances for s in seeds]
    return hovering, studied, _scenario(report, delay=check_delay, t_end=check_end)


def light_calls(report, quick):
    """The section's work as calls of :meth:`Report.compute`: the reference check, then every light run."""
    hovering, studied, check = _scenarios(report, quick)
    return [(_reference_error, (check,))] + [(_hover_run, (s,)) for s in hovering + studied]


def section_light_seeking(report, quick):
    """12: every species' light-seeking hover, delays and noise on the intensity (hawkmoth), and the reference
    check; ``results["light_seeking"]``.  A few runs (10 and the check in a quick report), all at once
    (:func:`light_calls`; :meth:`Report.compute`: in parallel on the workers)."""
    t_end, delays, variances, seeds, check_delay, check_end = _settings(quick)
    hovering, _, _ = _scenarios(report, quick)
    error, *runs = report.compute(light_calls(report, quick))
    plt = pyplot()
    fig, axis = plt.subplots(figsize=(7, 3.8))
    rows, found = _species_rows(hovering, runs[:len(SPECIES)], axis)
    axis.axhline(LIGHT_Z, color="k", ls=":", lw=0.8, label="the light")
    axis.invert_yaxis()  # z is positive downward: up is up
    axis.set_xlabel("t [s]")
    axis.set_ylabel("cycle-mean z [m]")
    axis.legend(fontsize=7)
    fig.tight_layout()
    summaries = [summary for _, summary in runs[len(SPECIES):]]
    delay_rows = _study_rows(summaries[:len(delays)], [f"{d:g} s" for d in delays])
    noise_rows = _study_rows(summaries[len(delays):], [f"{v:g}, seed {s}" for v in variances for s in seeds])
    report.results["light_seeking"] = {
        "light_z": LIGHT_Z, "t_end": t_end, "species": found,
        "delay": dict(zip(map(str, delays), summaries[:len(delays)])),
        "noise": dict(zip((f"{v:g}/{s}" for v in variances for s in seeds), summaries[len(delays):])),
        "reference_z_error": {"delay": check_delay, "t_end": check_end, "max_rel": error}}
    sensor = _scenario(report).setup.sensor
    report.add("12. Beyond the paper: light-source seeking", report.figure("light_seeking.png", fig),
               f"ES fed only the intensity of a point light at z = {LIGHT_Z} m (the LightSensor FMU on plant.z: "
               f"I = P/(4 pi ((z - z_light)^2 + r0^2)), P = {sensor['P']:g} W, r0 = {sensor['r0']:g} m), "
               "maximised (K = -K_z2 r0^2/I_peak, a of J = z^2), w0 = 0.2 m/s, "
               f"{t_end:g} s. Hover: the mean z over the last {LAST_S:g} s; settling: 2 % of the cycle-mean z "
               f"(n/a: still outside the band {LAST_S:g} s before the end, or diverged). The "
               "loop holds its height where the intensity reaches the level that the mean of J needs (the natural "
               "ES mechanism, as with J = z^2: the K J a sin(Omega t) part of tau_hat sets the flapping amplitude), "
               "so it hovers above the light, on the side where falling brightens, not at it.",
               table(("species", "status", "hover z [m]", "above the light [m]", "I / I_peak", "settling [s]"), rows),
               f"Delay on the intensity (hawkmoth, {t_end:g} s):",
               table(("delay", "status", "hover z [m]", "settling [s]"), delay_rows),
               f"Noise on the intensity (hawkmoth, one draw per 2 ms step; variance in (W/m^2)^2, I_peak = "
               f"{light.peak_intensity(sensor['P'], sensor['r0']):.3g} W/m^2):",
               table(("variance, seed", "status", "hover z [m]", "settling [s]"), noise_rows),
               f"Co-simulation against the reference solver, hawkmoth, delay {check_delay:g} s, {check_end:g} s: "
               f"max |z - z_ref| / max |z_ref| = {error:.2e} (without delay: the stored trace "
               "hawkmoth_es_light_0.2_w0_0.2, `hoverfmu verify`). `results.json`: `light_seeking`.")
