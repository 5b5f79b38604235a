"""Section 11.1 of the report: Table III's (a, K) of every species over the long horizon, and other hawkmoth
dither amplitudes."""

from hoverfmu.fmus.common.species import species_parameters

from .report import fmt, outcome_text, pyplot, table, thin


def section_long_horizon(report, results, plan, figure_runs):
    """11.1 from ``results`` (``results["beyond"]``: long_horizon, amplitude_scan_hawkmoth, stable_region), with a
    figure of z over the long horizon for each of ``plan.horizon_species`` (``figure_runs``: {species: (t, z)},
    thinned, of the long-horizon grid's runs)."""
    from hoverfmu.cosim.studies import beyond

    plt = pyplot()
    fig, axes = plt.subplots(2, 3, sharex=True, figsize=(10, 5))
    for axis, name in zip(axes.flat, plan.horizon_species):
        axis.plot(*thin(*figure_runs[name]), lw=0.7, color="k")
        axis.set_ylim(-0.3, 0.4)
        cell = results["long_horizon"][name]
        label = cell["status"]
        axis.set_title(f"{name}: {label}" + (f" at {cell['diverged_at_s']:.4g} s" if label == "diverged" else ""),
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
    scan = [(a, outcome_text(cell)) for a, cell in results["amplitude_scan_hawkmoth"].items()]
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
                return outcome_text(cell)
    return "not on the grid"
