"""Sections 5 and 5b of the report: ES against the hand-tuned PID for the five w0
(tab:ES_PID_disturbance), and the reading of its ES column with a = 160 rad/s."""

from hoverfmu.cosim.hover import paper

from .report import difference, fmt, span, table

READING_A = 160.0
"""rad/s: the dither amplitude of the reading of tab:ES_PID_disturbance in section 5b (found by scanning a)."""
READING_NEIGHBOURS = (159.5, 160.5)


def _es_pid_fields(es, pid):
    """What results.json keeps of an ES and a PID run at one w0: overshoot [%] and settling time [s] of each."""
    return {"es_overshoot_pct": es["overshoot_pct"], "es_settling_s": es["settling_time_s"],
            "pid_overshoot_pct": pid["overshoot_pct"], "pid_settling_s": pid["settling_time_s"]}


def section_es_vs_pid(report, runner):
    """5: ES (10 s, Table III's a, and a = :data:`READING_A` and its neighbours for 5b) and the hand-tuned PID
    (20 s) at each w0 of the paper, one grid through ``runner`` with the study kind of FMU (``Report.study_kind``:
    native in a quick report; its 80 000-step PID runs dominate the section); ``results["es_vs_pid"]``; then 5b."""
    w0s = paper.W0_CASES
    amplitudes = (None, READING_A, *READING_NEIGHBOURS)  # None: Table III's a
    scenarios = [report.study_scenario(w0=w0, **({} if a is None else {"params": {"controller.a": a}}))
                 for a in amplitudes for w0 in w0s]
    scenarios += [report.study_scenario(controller="pid", t_end=20.0, w0=w0) for w0 in w0s]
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
        f"within a few tenths of a percent. The ES column does not: our overshoot is {span(ours)} % where the "
        f"paper has {span([paper.ES_VS_HAND_PID[w0][0] for w0 in w0s])} %, although the trajectory is converged "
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
        f"With a = {READING_A:g} the ES loop hovers at z = {span(list(heights.values()), '.4f')} m for every w0, "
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
    return span(shifts, ".2f")
