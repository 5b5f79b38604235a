"""Sections 2, 2b and 4 of the report: each species' ES states and hover condition (2), J = wdot^2 as
published and its fate at a finer step (2b), and the flapping amplitudes those runs measure (4)."""

from hoverfmu.cosim.hover.metrics import cycle_mean
from hoverfmu.fmus.common.species import SPECIES, species_parameters

from .report import difference, fmt, pyplot, table, thin


def amplitude_step(frequency, samples_per_cycle=40):
    """s: the largest of the usual steps with >= samples_per_cycle samples per flapping cycle (``frequency`` Hz).

    Half the peak-to-peak of a sampled sine underestimates its amplitude by up
    to 1 - cos(pi/N): 0.3 % with N = 40.
    """
    return next(h for h in (2e-3, 1e-3, 5e-4, 2.5e-4, 1.25e-4, 1e-4, 5e-5)
                if h <= 1.0 / (samples_per_cycle * frequency))


def section_trajectories(report, quick):
    """2: ES with J = z^2 and J = wdot^2 for each species (5 s quick, else 10 s), a figure of the states and one
    of the hover each; ``results["flap_amplitude_rad"]`` (read by :func:`section_amplitude`) and
    ``results["es_outcomes"]``.  2b, when J = wdot^2 diverges: J = wdot^2 for every species again at
    :data:`WDOT2_CHECK_STEP` (``results["wdot2_at_fine_step"]``)."""
    plt = pyplot()
    t_end = 5.0 if quick else 10.0
    runs = _runs(report, t_end)
    amplitudes, outcomes = {}, {}
    for name in SPECIES:
        f = species_parameters(name)["f"]
        fig, axes = plt.subplots(4, 2, sharex="col", figsize=(9, 7))
        hover, hover_axes = plt.subplots(1, 3, figsize=(10, 2.6))
        for column, objective in enumerate(("z2", "wdot2")):
            result, summary = runs[(name, objective)]
            outcomes[(name, objective)] = summary
            if objective == "z2":
                amplitudes[name] = summary["flap_amplitude_rad"]
            t = result.column("time")
            for axis, key, label in zip(axes[:, column], ("z", "w", "phi_dot", "tau_hat"),
                                        ("z [m]", "w [m/s]", "phi_dot [rad/s]", "tau_hat [rad/s^2]")):
                axis.plot(*thin(t, result.column(key)), lw=0.6, color="k")
                axis.set_ylabel(label)
            axes[0, column].set_title(f"J = {'z^2' if objective == 'z2' else 'wdot^2'}"
                                      f"{'' if summary['status'] == 'ok' else ' (diverged)'}")
            if objective == "z2":
                l2w = cycle_mean(t, result.column("lift_to_weight"), f)
                for axis, values, label in zip(hover_axes, (result.column("z"), result.column("J"), l2w),
                                               ("z [m]", "J = z^2 [m^2]", "L/(mg), cycle mean")):
                    axis.plot(*thin(t, values), lw=0.8)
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
        fine = {name: runs[(name, "wdot2 fine")][1] for name in SPECIES}
        report.results["wdot2_at_fine_step"] = {n: {"status": s["status"], "failed_at_s": s["failed_at_s"],
                                                    "final_z": s["final_z"]} for n, s in fine.items()}
        report.add("2b. J = wdot^2 as published", "With Table III's a and K = 0.5 the ES loop with J = wdot^2 "
                   f"diverges for: {', '.join(diverged)}. This loop is stiff and its fate depends on the step; at "
                   f"{WDOT2_CHECK_STEP:g} s: " + ", ".join(_wdot2_fate(n, s) for n, s in fine.items())
                   + ". None hovers. Sections 10 and 11.5 investigate other readings and the classical ES filters.")


WDOT2_CHECK_STEP = 2.5e-4
"""s: the second step at which section 2b runs J = wdot^2 (8x finer than the default)."""


def _runs(report, t_end):
    """{(species, "z2" | "wdot2" | "wdot2 fine"): (RunResult, summary)}: every run of sections 2 and 2b, at once
    (:meth:`Report.runs`: in parallel on the workers).  J = z^2 at 40 samples per cycle (section 4 reads its
    amplitude), J = wdot^2 at the ES default step and at :data:`WDOT2_CHECK_STEP` (what 2b shows when the
    first diverges; short either way: these runs diverge within 0.3 s)."""
    steps = {"z2": amplitude_step, "wdot2": lambda f: None, "wdot2 fine": lambda f: WDOT2_CHECK_STEP}
    keys = [(name, run) for name in SPECIES for run in steps]
    scenarios = [report.scenario(species=name, objective=run.split()[0], t_end=t_end,
                                 step=steps[run](species_parameters(name)["f"])) for name, run in keys]
    return dict(zip(keys, report.runs(scenarios)))


def _wdot2_fate(name, summary):
    """How a J = wdot^2 run of section 2b ended, as text."""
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
