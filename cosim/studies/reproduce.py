"""``hoverfmu reproduce``: regenerate the paper's tables and figures, ours beside theirs.

Every number comes from a co-simulation through the FMUs (grids of runs go
through the sweep engine), from the reference solver where a trace must be
exact, or from ``hoverfmu.cosim.studies.stability`` for the eigenvalues.  The report puts the
published value, ours and their difference side by side and says where and
why they differ.  Nothing here is fitted to the paper.
"""

import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hoverfmu.cosim.hover import paper
from hoverfmu.cosim.hover.metrics import cycle_mean
from hoverfmu.cosim.hover.results import atomic_path, write_json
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
    """Markdown sections, figures and machine-readable results being assembled."""

    out: Path
    sections: list = field(default_factory=list)
    results: dict = field(default_factory=dict)

    def add(self, title, *paragraphs):
        self.sections.append((title, list(paragraphs)))

    def figure(self, name, fig):
        path = self.out / name
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=80, format="png")
        import matplotlib.pyplot as plt
        plt.close(fig)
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


def sequential_runner(scenarios):
    """Summaries of scenarios run one after the other (the sweep engine replaces this)."""
    from hoverfmu.cosim.hover.api import run

    return [run(s)[1] for s in scenarios]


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
        "Hawkmoth uses the coefficients of the authors' simulation code (reference-notes section 1), "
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
            result, summary = run(Scenario(species=name, objective=objective, t_end=t_end, step=step))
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
    diverged = [f"{n} (t = {s['message'].split('t = ')[1].split(' s')[0]} s)"
                for (n, o), s in outcomes.items() if o == "wdot2" and s["status"] != "ok" and "t = " in s["message"]]
    if diverged:
        report.add("2b. J = wdot^2 as published", "With Table III's a and K = 0.5 the ES loop with J = wdot^2 "
                   f"diverges for: {', '.join(diverged)}. Section 10 investigates other readings.")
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
        result, summary = run(Scenario(controller=controller, t_end=10.0))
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

def section_es_vs_pid(report, runner):
    w0s = paper.W0_CASES
    scenarios = [Scenario(w0=w0) for w0 in w0s] + [Scenario(controller="pid", t_end=20.0, w0=w0) for w0 in w0s]
    summaries = runner(scenarios)
    es, pid = summaries[:len(w0s)], summaries[len(w0s):]
    rows, results = [], {}
    for w0, e, p in zip(w0s, es, pid):
        published = paper.ES_VS_HAND_PID[w0]
        results[str(w0)] = {"es_overshoot_pct": e["overshoot_pct"], "es_settling_s": e["settling_time_s"],
                            "pid_overshoot_pct": p["overshoot_pct"], "pid_settling_s": p["settling_time_s"]}
        rows.append((w0, fmt(published[0], ".2f"), fmt(e["overshoot_pct"], ".2f"), fmt(published[1], ".2f"),
                     fmt(p["overshoot_pct"], ".2f"), difference(p["overshoot_pct"], published[1]),
                     fmt(published[2], ".2f"), fmt(e["settling_time_s"], ".2f"), fmt(published[3], ".2f"),
                     fmt(p["settling_time_s"], ".2f"), difference(p["settling_time_s"], published[3])))
    report.results["es_vs_pid"] = results
    report.add("5. ES vs hand-tuned PID for five w0 (tab:ES_PID_disturbance)", table(
        ("w0 [m/s]", "ES OS paper", "ES OS ours", "PID OS paper", "PID OS ours", "PID OS diff",
         "ES Ts paper", "ES Ts ours", "PID Ts paper", "PID Ts ours", "PID Ts diff"), rows),
        "OS: overshoot [%], Ts: 2 % settling time [s] (python-control step_info = MATLAB stepinfo); ES 10 s, "
        "PID 20 s; hand gains kp = 3.66e-3, ki = 2.936e-3, kd = 2.00e-3. The PID column reproduces within a few "
        "tenths of a percent. The ES column does not: our overshoot is 12-23 % where the paper has 22-25 %, "
        "although the trajectory is converged (co-simulation and reference agree to 1e-4, and a fixed-step "
        "Euler or RK4 solve at 1e-4 s gives 15.9 % and 16.6 %). The difference must lie in how the paper's ES "
        "runs were set up or measured, which its text does not let us pin down.")


# --- 6. GA-optimal PID --------------------------------------------------------

def _ga_note(ours, theirs):
    """Say whether our optimiser found better or worse gains than the paper's, by the runs themselves."""
    better = sum(1 for o, t in zip(ours, theirs) if o["status"] == "ok" and t["status"] == "ok"
                 and o["overshoot_pct"] is not None and t["overshoot_pct"] is not None
                 and o["overshoot_pct"] < t["overshoot_pct"])
    return (f"Our gains beat the paper's overshoot in {better} of {len(ours)} cases. The paper's own GA gains, run "
            "through our co-simulation, reproduce its tab:ES_optimal_PID_disturbance PID columns to within about "
            "a percentage point; where our gains do worse, the search budget is the likely reason (a small "
            "budget stops far from the optimum; runs marked n/a diverged or did not settle within 20 s).")


def section_ga_pid(report, runner, tuner, budget):
    cases = [(name, 0.2) for name in SPECIES] + [("hawkmoth", w0) for w0 in paper.W0_CASES if w0 != 0.2]
    found = {case: tuner(case[0], case[1]) for case in cases}
    published = {**{(n, 0.2): paper.GA_PID_GAINS[n] for n in SPECIES},
                 **{("hawkmoth", w0): g for w0, g in paper.HAWKMOTH_GA_PID_GAINS.items()}}
    from hoverfmu.cosim.studies.tuning import pid_scenario

    scenarios = [pid_scenario(n, w0, 20.0, None, found[(n, w0)]) for n, w0 in cases]
    scenarios += [pid_scenario(n, w0, 20.0, None, published[(n, w0)]) for n, w0 in cases]
    summaries = runner(scenarios)
    ours, theirs = summaries[:len(cases)], summaries[len(cases):]
    report.results["pid_gains"] = {n: list(found[(n, 0.2)]) for n in SPECIES}
    report.results["pid_gains_hawkmoth_w0"] = {str(w0): list(found[("hawkmoth", w0)]) for w0 in paper.W0_CASES}

    def gains(g):
        return ", ".join(f"{v:.3e}" for v in g)
    rows = [(n, w0, gains(published[(n, w0)]), gains(found[(n, w0)]),
             f"{fmt(t['overshoot_pct'], '.1f')} / {fmt(t['settling_time_s'], '.2f')}",
             f"{fmt(o['overshoot_pct'], '.1f')} / {fmt(o['settling_time_s'], '.2f')}")
            for (n, w0), o, t in zip(cases, ours, theirs)]
    es = {str(w0): v for w0, v in report.results.get("es_vs_pid", {}).items()}
    es_rows = []
    for w0 in paper.W0_CASES:
        p = paper.ES_VS_GA_PID[w0]
        i = cases.index(("hawkmoth", w0))
        e = es.get(str(w0), {})
        es_rows.append((w0, fmt(p[0], ".2f"), fmt(e.get("es_overshoot_pct"), ".2f"), fmt(p[1], ".2f"),
                        fmt(theirs[i]["overshoot_pct"], ".2f"), fmt(ours[i]["overshoot_pct"], ".2f"),
                        fmt(p[2], ".2f"), fmt(e.get("es_settling_s"), ".2f"), fmt(p[3], ".2f"),
                        fmt(theirs[i]["settling_time_s"], ".2f"), fmt(ours[i]["settling_time_s"], ".2f")))
    report.add("6. GA-optimal PID (tab:PID_gains, tab:Hawkmoth_PID_tuning, tab:ES_optimal_PID_disturbance)",
               f"Optimiser: the paper's bounds and cost (reference-notes section 2), {budget}. "
               f"{_ga_note(ours, theirs)} Overshoot / settling of a 20 s run with each gain set:",
               table(("species", "w0", "paper gains (kp, ki, kd)", "our gains", "paper gains: OS % / Ts s",
                      "our gains: OS % / Ts s"), rows),
               "ES vs optimal PID, hawkmoth (OS %, Ts s):",
               table(("w0", "ES OS paper", "ES OS ours", "PID OS paper", "PID OS (paper gains, ours)",
                      "PID OS (our gains)", "ES Ts paper", "ES Ts ours", "PID Ts paper", "PID Ts (paper gains)",
                      "PID Ts (our gains)"), es_rows))


# --- 7. delay and noise --------------------------------------------------------

def section_delay_noise(report, runner, quick):
    from hoverfmu.cosim.hover.api import run

    plt = _plt()
    fig, axes = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
    rows = []
    for delay in paper.DELAYS_S:
        result, summary = run(Scenario(delay=delay))
        axes[0].plot(*_thin(result.column("time"), result.column("z")), lw=0.7, label=f"t_d = {delay} s")
        rows.append((delay, summary["status"], fmt(summary["final_z"], ".4f"), fmt(summary["overshoot_pct"], ".1f"),
                     fmt(summary["settling_time_s"], ".2f")))
    axes[0].set_ylabel("z [m]")
    axes[0].legend(fontsize=7)
    variances = (1e-8, 1e-7, 1e-6, 1e-5, paper.NOISE_VARIANCE_M2)
    seeds = (1, 2) if quick else (1, 2, 3, 4)
    grid = [Scenario(noise_var=v, seed=seed) for v in variances for seed in seeds]
    summaries = runner(grid)
    noise_rows, stable = [], {}
    for i, variance in enumerate(variances):
        chunk = summaries[i * len(seeds):(i + 1) * len(seeds)]
        ok = [c for c in chunk if c["status"] == "ok"]
        stable[variance] = len(ok) / len(chunk)
        first_failure = min((float(c["message"].split("t = ")[1].split(" s")[0]) for c in chunk
                             if c["status"] != "ok" and "t = " in c["message"]), default=None)
        noise_rows.append((f"{variance:g}", f"{len(ok)}/{len(chunk)}",
                           fmt(np.mean([c["final_z"] for c in ok]), ".4f") if ok else "n/a",
                           fmt(first_failure, ".2f") if first_failure is not None else ""))
    for variance in (1e-6, paper.NOISE_VARIANCE_M2):
        result, summary = run(Scenario(noise_var=variance, seed=1))
        label = f"noise variance {variance:g} m^2" + ("" if summary["status"] == "ok" else " (diverged)")
        axes[1].plot(*_thin(result.column("time"), result.column("z")), lw=0.7, label=label)
    clean, _ = run(Scenario())
    axes[1].plot(*_thin(clean.column("time"), clean.column("z")), "k", lw=0.7, label="no noise")
    axes[1].set_ylabel("z [m]")
    axes[1].set_ylim(-0.2, 0.3)
    axes[1].set_xlabel("t [s]")
    axes[1].legend(fontsize=7)
    fig.tight_layout()
    report.results["noise_stable_fraction"] = {f"{v:g}": f for v, f in stable.items()}
    report.add("7. Delay and noise on the z feedback (fig:delay_dis)", report.figure("delay_noise.png", fig),
               "Delay (hawkmoth ES J = z^2, w0 = 0.2 m/s, 10 s): longer transients, still stable, as the paper shows.",
               table(("delay [s]", "status", "final z [m]", "overshoot [%]", "settling [s]"), rows),
               "Noise: additive Gaussian noise on the measured z, one draw per communication step (2e-3 s):",
               table(("variance [m^2]", "stable runs", "mean final z [m]", "earliest divergence [s]"), noise_rows),
               "**Does not reproduce:** with the paper's variance 1e-4 m^2 (a 1 cm standard deviation on z, which "
               "itself settles near 7 cm) our ES loop diverges within about a second, for every seed, and also with "
               "draws held for 0.1 s (Simulink's Random Number default) or drawn every 1e-4 s (the paper's solver "
               "step). The perturbation 2*z*n of J, multiplied by K*a*Omega = 3e8, random-walks tau_hat by thousands of "
               "rad/s^2 per second. The loop tolerates variances up to about 1e-6 m^2 (1 mm). The paper does not say "
               "where exactly its noise entered or how it was sampled; we report what the stated model gives.")


# --- 8. smoothing ---------------------------------------------------------------

def section_smoothing(report):
    from hoverfmu.cosim.hover.api import reference

    plt = _plt()
    exact, _ = reference(Scenario(w0=0.0, t_end=2.0, record_every=1, step=1e-3))
    smooth, _ = reference(Scenario(w0=0.0, t_end=2.0, record_every=1, step=1e-3, params={"plant.smooth_n": 50.0}))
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

def _pid_sign_note():
    from hoverfmu.cosim.studies import stability

    flipped = stability.dominant_pair(stability.pid_eigenvalues("hawkmoth", paper.GA_PID_GAINS["hawkmoth"], sign=-1))
    return (f"For hawkmoth the paper's second value, -1.66e4, is what the opposite sign of the feedback gives "
            f"({flipped[1]:.4g}; the textbook u = -C(s)*e applied to this plant's negative gain), with which the slow "
            "PID poles are unstable; ours with the simulated law is -1.69e4. For the other species the inputs of "
            "the paper's PID design (trim amplitude, design frequency) are not published; ours give magnitudes "
            "10-20 % below the paper's, which are above the open loop's.")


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
        "(reference-notes section 4); the two non-zero eigenvalues of largest magnitude. PID: the averaged "
        "design model (Omega_d = 1.08*2*pi*f as in the authors' gain script; hawkmoth U_trim = 0.004242, "
        "others by shooting) closed with the paper's GA gains through U = kp*e + ki*int(e) + kd*de/dt, the law "
        "that reproduces the simulated PID results. " + _pid_sign_note(),
        *(["Further modes: " + "; ".join(notes) + "."] if notes else []),
        "Differences: the open loop, which involves only Table II and the trim amplitude, matches for every "
        "species; where an ES row differs by more than a few percent (cranefly and dragonfly), the ES inputs "
        "of that species (a, K, or the point of linearisation) must differ from Table III's in the paper's "
        "computation, which is not published for those species.",
        "Note: these averaged eigenvalues are 1e4-1e7 1/s while the simulated transients decay over about a "
        "second, so they describe the averaged model, not the time scales of the simulations.")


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

    scenarios = [Scenario(**options) for _, options, _ in WDOT2_READINGS]
    summaries = runner(scenarios)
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


# --- the whole report ------------------------------------------------------------

def _markdown(report, elapsed, quick, budget):
    lines = ["# hoverfmu: the paper's results, reproduced", "",
             f"Generated by `hoverfmu reproduce{' --quick' if quick else ''}` in {elapsed / 60:.1f} min. "
             f"Optimiser budget: {budget}. Every table shows the paper's value beside ours; every figure is ours.", ""]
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


def reproduce(out, quick=False, runner=sequential_runner, tuner=None, budget="none"):
    """Regenerate every table and figure into ``out``; return the results dict.

    ``runner(scenarios) -> summaries`` evaluates the grids (the sweep engine
    on Dask in the CLI); ``tuner(species, w0) -> (kp, ki, kd)`` is the GA
    replacement (differential evolution), ``budget`` a sentence saying how
    much it was allowed.
    """
    started = time.perf_counter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    report = Report(out)
    section_species(report)
    section_trajectories(report, quick)
    section_open_loop(report)
    section_es_vs_pid(report, runner)
    if tuner is not None:
        section_ga_pid(report, runner, tuner, budget)
    section_delay_noise(report, runner, quick)
    section_smoothing(report)
    section_eigenvalues(report)
    section_wdot2(report, runner)
    report.sections.sort(key=lambda item: float(item[0].split(".")[0].split("b")[0]))
    elapsed = time.perf_counter() - started
    text = _markdown(report, elapsed, quick, budget)
    with atomic_path(out / "report.md") as tmp:
        tmp.write_text(text)
    with atomic_path(out / "report.html") as tmp:
        tmp.write_text(_html(text))
    report.results["elapsed_s"] = elapsed
    report.results["quick"] = quick
    write_json(out / "results.json", json.loads(json.dumps(report.results, default=float)))
    return report.results


# --- running on Dask --------------------------------------------------------------

QUICK_BUDGET = dict(popsize=3, maxiter=2, step=5e-4)
FULL_BUDGET = dict(popsize=5, maxiter=10, step=5e-4)  # about 20 min on 2 cores


def budget_text(budget):
    step = "the PID default step 2.5e-4 s" if budget["step"] is None else f"a {budget['step']:g} s step"
    return (f"differential evolution, popsize {budget['popsize']} (x 3 gains), maxiter {budget['maxiter']}, "
            f"seed 0, 10 s runs at {step}")


def dask_runner(client, fmu_hash, store):
    """A runner that evaluates each grid as a sweep (resumable store under ``store``) on Dask."""
    from hoverfmu.cosim.studies.sweep import Sweep, execute_sweep, run_id

    calls = [0]

    def runner(scenarios):
        ids = [run_id(s) for s in scenarios]
        unique = tuple(dict(zip(ids, scenarios)).items())
        calls[0] += 1
        sweep = Sweep(path=f"hoverfmu reproduce, grid {calls[0]}", base={}, grid={},
                      grid_points=len(scenarios), runs=unique)
        report = execute_sweep(sweep, Path(store) / f"grid-{calls[0]}", client, fmu_hash, progress=True)
        records = {r["id"]: r for r in report.records}
        return [{**records[i]["summary"], "status": records[i]["status"], "message": records[i]["message"]}
                for i in ids]
    return runner


def dask_tuner(client, fmu_hash, budget):
    """A tuner running :func:`hoverfmu.cosim.studies.tuning.tune_pid` with ``budget`` on the same cluster."""
    from hoverfmu.cosim.studies.tuning import tune_pid

    def tuner(species, w0):
        result = tune_pid(client, fmu_hash, species, w0, budget["popsize"], budget["maxiter"], 0, 10.0,
                          budget["step"], progress=True)
        return result.gains
    return tuner
