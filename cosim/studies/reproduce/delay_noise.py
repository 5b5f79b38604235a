"""Section 7 of the report: the paper's delays and Gaussian noise on the z feedback (fig:delay_dis)."""

import numpy as np

from hoverfmu.cosim.hover import paper

from .report import fmt, pyplot, table, thin


def section_delay_noise(report, quick):
    """7: hawkmoth ES with each of the paper's delays, then noise variances up to the paper's over 2 (quick) or
    4 seeds, one figure; ``results["noise_stable_fraction"]``.  Every run at once (:meth:`Report.runs`: in
    parallel on the workers, the figure's noisy runs those of the grid)."""
    plt = pyplot()
    fig, axes = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
    rows, statuses = [], set()
    shown = (1e-6, paper.NOISE_VARIANCE_M2)
    variances = (1e-8, 1e-7, 1e-6, 1e-5, paper.NOISE_VARIANCE_M2)
    seeds = (1, 2) if quick else (1, 2, 3, 4)
    groups = {"fine": [report.scenario(noise_var=paper.NOISE_VARIANCE_M2, seed=1, step=1e-4, record_every=20)],
              "delays": [report.scenario(delay=delay) for delay in paper.DELAYS_S],
              "shown": [report.scenario(noise_var=variance, seed=1) for variance in shown],
              "clean": [report.scenario()],
              "grid": [report.scenario(noise_var=v, seed=seed) for v in variances for seed in seeds]}
    runs = iter(report.runs([s for group in groups.values() for s in group]))  # the longest, fine, first
    runs = {name: [next(runs) for _ in group] for name, group in groups.items()}
    for delay, (result, summary) in zip(paper.DELAYS_S, runs["delays"]):
        statuses.add(summary["status"])
        axes[0].plot(*thin(result.column("time"), result.column("z")), lw=0.7, label=f"t_d = {delay} s")
        rows.append((delay, summary["status"], fmt(summary["final_z"], ".4f"), fmt(summary["overshoot_pct"], ".1f"),
                     fmt(summary["settling_time_s"], ".2f")))
    axes[0].set_ylabel("z [m]")
    axes[0].legend(fontsize=7)
    summaries = [summary for _, summary in runs["grid"]]
    noise_rows, stable, earliest = [], {}, {}
    for i, variance in enumerate(variances):
        chunk = summaries[i * len(seeds):(i + 1) * len(seeds)]
        ok = [c for c in chunk if c["status"] == "ok"]
        stable[variance] = len(ok) / len(chunk)
        earliest[variance] = min((c["failed_at_s"] for c in chunk if c["failed_at_s"] is not None), default=None)
        noise_rows.append((f"{variance:g}", f"{len(ok)}/{len(chunk)}",
                           fmt(np.mean([c["final_z"] for c in ok]), ".4f") if ok else "n/a",
                           fmt(earliest[variance], ".2f") if earliest[variance] is not None else ""))
    for variance, (result, summary) in zip(shown, runs["shown"]):
        label = f"noise variance {variance:g} m^2" + ("" if summary["status"] == "ok" else " (diverged)")
        axes[1].plot(*thin(result.column("time"), result.column("z")), lw=0.7, label=label)
    (_, fine), (clean, _) = runs["fine"][0], runs["clean"][0]
    axes[1].plot(*thin(clean.column("time"), clean.column("z")), "k", lw=0.7, label="no noise")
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
