"""Section 13 of the report: hovering with the pitch free (the PitchingPlant; docs/beyond.md).

Three parts: the model's coefficients and cycle-averaged linearisation at hover beside what is published;
whether natural ES on altitude alone hovers with the pitch free; and whether the pitch rate fed back into the
mean stroke angle makes it hover.  The body's pitch inertia I_y and hinge height h are not in the published
data the repository cites, so the linearisation's eigenvalues and the loop's outcome are maps over them
(h as a fraction of the wing length R, I_y = m (k_y R)^2), each map point co-simulated with the FMUs and
checked by the reference solver.
"""

from math import log, pi

import numpy as np

from hoverfmu.cosim.hover import pitching
from hoverfmu.cosim.hover.fmu_store import fmu_paths
from hoverfmu.cosim.master.execution import simulate
from hoverfmu.fmus.common.pitching import derived_coefficients
from hoverfmu.fmus.common.species import SPECIES, species_parameters

from .report import fmt, table

SUN_XIONG_2005_BUMBLEBEE = {
    # Sun and Xiong, "Dynamic flight stability of a hovering bumblebee", J. Exp. Biol. 208 (2005), summary
    "oscillatory period_s": 0.32, "oscillatory doubling_s": 0.1, "fast subsidence half_s": 0.024,
    "slow subsidence half_s": 0.37,
}
H_OVER_R = {"quick": (0.1, 0.3), "full": (0.05, 0.1, 0.2, 0.3)}
KY_OVER_R = {"quick": (0.3,), "full": (0.2, 0.3, 0.4)}
K_Q = {"quick": (0.01,), "full": (0.0, 0.003, 0.01, 0.03, 0.1)}
"""The map axes.  Neither h nor k_y is a datum: the ranges are a scan (hinge a twentieth to a third of a wing
length above the centre of mass; radius of gyration a fifth to two fifths of a wing length)."""


def _derived_rows():
    rows = []
    for name in SPECIES:
        p = species_parameters(name, "table")
        tan_alpha, kx, l_lift = derived_coefficients(p["kd1"], p["kL"], p["R_mm"] * 1e-3, p["r1"], p["r2"])
        rows.append((name, f"{np.degrees(np.arctan(tan_alpha)):.1f}", fmt(kx), f"{1e3 * l_lift:.2f}",
                     f"{1.0 / (l_lift * tan_alpha):.1f}", f"{p['kd3'] / p['kd2']:.1f}"))
    return rows


def _modes(values):
    """(period s, doubling or half time s) of each mode: complex pairs once, the real ones each."""
    out = []
    for v in values:
        if v.imag < 0:
            continue
        period = 2 * pi / v.imag if v.imag > 0 else None
        out.append((period, log(2) / abs(v.real) if v.real else None, "grows" if v.real > 0 else "decays"))
    return out


def _linearisation(report, species, d):
    """The table's rows of ``species``' derivatives ``d``, at h = 1 m: M_u/h and M_q/h^2 read directly."""
    rows = [(name, fmt(d.derivative(*key)), unit) for name, key, unit in (
        ("X_u", ("X", "u"), "1/s"), ("Z_w", ("Z", "w"), "1/s"), ("X_w", ("X", "w"), "1/s"),
        ("Z_u", ("Z", "u"), "1/s"), ("M_u / (m h)", ("M", "u"), "1/s"), ("M_q / (m h^2)", ("M", "q"), "1/s"))]
    rows.append(("M_stroke_mean / m", fmt(d.control[2]), "m/s^2 per rad"))
    report.results.setdefault("pitching", {})[species] = {r[0]: float(r[1]) for r in rows}
    return rows


def _eigen_map(species, h_values, ky_values, derivatives):
    """Rows of the eigenvalue map; ``derivatives``: those of each of ``h_values`` (h/R)."""
    p = species_parameters(species)
    R, m = p["R_mm"] * 1e-3, p["m_mg"] * 1e-6
    rows = []
    for h, d in zip(h_values, derivatives):
        for ky in ky_values:
            values = pitching.eigenvalues(d, m, m * (ky * R) ** 2)
            modes = "; ".join(f"{fmt(per, '.3g')} s / {fmt(t, '.3g')} s {kind}" for per, t, kind in _modes(values))
            rows.append((f"{h:g}", f"{ky:g}", fmt(values[0].real, ".3g"), modes))
    return rows


def _held(place, species, t_end):
    """The ES loop with the pitch held (the 2-DOF plant; h, I_y and k_q do not enter), reference solver:
    (times, z).  ``place``: unused (:meth:`Report.compute`; no FMU)."""
    params = pitching.plant_parameters(species, 0.0, 1.0)
    times, states = pitching.reference_loop(params, pitching.es_parameters(species), 0.0, t_end, held=True)
    return times, states[:, 1]


def _loop_traces(place, kind, species, h, ky, k_q, t_end, step=2e-3):
    """One map point at ``place`` (:meth:`Report.compute`), co-simulated with the FMUs of ``kind`` and solved
    by the reference solver: (co-simulation ended ok, its (t, z, theta), the reference's (t, z, theta))."""
    p = species_parameters(species)
    R, m = p["R_mm"] * 1e-3, p["m_mg"] * 1e-6
    params = pitching.plant_parameters(species, h * R, m * (ky * R) ** 2)
    es = pitching.es_parameters(species)
    paths = fmu_paths(place.fmu_dir(kind), ("PitchingPlant", "EsController"), kind)
    result = simulate(pitching.loop_system(params, es, k_q), paths, step, t_end, record_every=5, pool=place.pool)
    t_r, y_r = pitching.reference_loop(params, es, k_q, t_end)
    return (result.status == "ok", (result.column("time"), result.column("z"), result.column("theta")),
            (t_r, y_r[:, 1], y_r[:, 3]))


def _judged(traces, held, t_end):
    """(co-sim hovers, reference hovers, max |dz| m) of :func:`_loop_traces`' outcome, against the ``held`` loop."""
    ok, (t_c, z_c, th_c), (t_r, z_r, th_r) = traces
    t_h, z_h = held
    co = ok and pitching.hovers(t_c, z_c, th_c, t_end, np.interp(t_c, t_h, z_h))
    ref = pitching.hovers(t_r, z_r, th_r, t_end, np.interp(t_r, t_h, z_h))
    n = min(len(t_r), len(t_c))
    dz = float(np.max(np.abs(np.interp(t_r[:n], t_c, z_c) - z_r[:n]))) if n else float("nan")
    return co, ref, dz


def _settings(quick):
    """(the map's size: "quick" or "full", t_end s)."""
    return ("quick", 4.0) if quick else ("full", 8.0)


def _points(size):
    """(the map points of ES alone, those with pitch-rate feedback, k_y/R of the latter): (h/R, k_y/R, k_q)."""
    ky_mid = KY_OVER_R[size][len(KY_OVER_R[size]) // 2]
    alone = [(h, ky, 0.0) for h in H_OVER_R[size] for ky in KY_OVER_R[size]]
    return alone, [(h, ky_mid, k) for h in H_OVER_R[size] for k in K_Q[size]], ky_mid


def pitching_calls(report, quick):
    """The section's work as calls of :meth:`Report.compute`: the averaged derivatives (the hawkmoth's and the
    bumblebee's at h = 1 m, the bumblebee's map), the held loop, then each distinct map point once."""
    size, t_end = _settings(quick)
    alone, fed, _ = _points(size)
    R = species_parameters("bumblebee")["R_mm"] * 1e-3
    derivatives = [(_derivatives, ("hawkmoth", 1.0)), (_derivatives, ("bumblebee", 1.0))]  # h = 1 m: see _linearisation
    derivatives += [(_derivatives, ("bumblebee", h * R)) for h in H_OVER_R[size]]
    return derivatives + [(_held, ("hawkmoth", t_end))] + [
        (_loop_traces, (report.study_kind, "hawkmoth", h, ky, k_q, t_end)) for h, ky, k_q in dict.fromkeys(alone + fed)]


def _derivatives(place, species, h):
    """The averaged derivatives of ``species`` with the hinge ``h`` m above the centre of mass and I_y = 1 kg m^2
    (q' = M/m: the derivatives do not depend on I_y).  ``place``: unused (:meth:`Report.compute`; no FMU)."""
    return pitching.averaged_derivatives(pitching.plant_parameters(species, h, 1.0))


def _cell(co, ref, dz):
    word = "hovers" if co else "does not"
    return word + ("" if co == ref else " (reference differs)") + f", dz {dz:.1e}"


def section_pitching(report, quick):
    """13: derived coefficients, averaged linearisation beside the published modes, and the ES maps; the
    section's work all at once (:func:`pitching_calls`; :meth:`Report.compute`: in parallel on the workers)."""
    size, t_end = _settings(quick)
    alone, fed, ky_mid = _points(size)
    done, n = report.compute(pitching_calls(report, quick)), len(H_OVER_R[size])
    (hawkmoth, bumblebee), bee_map, held, traces = done[:2], done[2:2 + n], done[2 + n], done[3 + n:]
    rows = _linearisation(report, "hawkmoth", hawkmoth)
    bee_rows = _linearisation(report, "bumblebee", bumblebee)
    bee = SUN_XIONG_2005_BUMBLEBEE
    bee_zw = report.results["pitching"]["bumblebee"]["Z_w"]
    outcomes = {point: _judged(trace, held, t_end) for point, trace in zip(dict.fromkeys(alone + fed), traces)}
    es_alone = [(f"{h:g}", f"{ky:g}", _cell(*outcomes[(h, ky, k)])) for h, ky, k in alone]
    feedback = [(f"{h:g}", f"{k:g}", _cell(*outcomes[(h, ky, k)])) for h, ky, k in fed]
    report.results["pitching"]["es_alone"] = es_alone
    report.results["pitching"]["pitch_rate_feedback"] = feedback
    report.add(
        "13. Beyond the paper: hovering with pitch (PitchingPlant)",
        "Coefficients the pitching model derives from Table II and Table I alone (fmus/pitching_plant/README.md); "
        "the last two columns check the reading: kd3/kd2 predicted without kd2 or kd3, and as published.",
        table(("species", "alpha_m deg", "kx 1/rad", "l_lift mm", "kd3/kd2 predicted 1/m", "kd3/kd2 Table II"),
              _derived_rows()),
        "Cycle-averaged derivatives at hover (first-order averaging; body frozen, flapping on its periodic "
        "orbit under the hover-trim forcing). The moment derivatives scale with the unknown h and I_y, shown "
        "per m h and m h^2; h and I_y are not in the published data this repository cites.",
        table(("derivative", "hawkmoth", "bumblebee", "unit"),
              [(a[0], a[1], b[1], a[2]) for a, b in zip(rows, bee_rows)]),
        f"Beside the published: Sun and Xiong (2005, CFD) give the hovering bumblebee a slow subsidence mode "
        f"of half time {bee['slow subsidence half_s']} s, mainly vertical; ours is the Z_w mode, independent "
        f"of h and I_y, half time {log(2) / abs(bee_zw):.3g} s. Their other modes (an unstable oscillatory "
        f"mode of period {bee['oscillatory period_s']} s doubling in {bee['oscillatory doubling_s']} s, a fast "
        f"subsidence of half time {bee['fast subsidence half_s']} s) depend on I_y and h; the map below shows "
        "ours over them (period / doubling or half time of each mode). Taha, Hajj and Nayfeh's and Sun, Wang "
        "and Xiong's hawkmoth derivatives could not be read for this repository and are not shown.",
        table(("h/R", "k_y/R", "largest Re 1/s", "modes (period / time)"),
              _eigen_map("bumblebee", H_OVER_R[size], KY_OVER_R[size], bee_map)),
        f"Does natural ES on altitude alone (J = z^2, Table III's a and K) hover with the pitch free? Hawkmoth, "
        f"w0 = 0.2 m/s, {t_end:g} s, co-simulated (native FMUs, step 2 ms) and checked by the reference solver; "
        f"'hovers' = over the last second z within {pitching.HOVER_DZ_M} m of the same loop's with the pitch held "
        f"(the 2-DOF plant) and |theta| < {pitching.HOVER_THETA_RAD} rad; dz = the largest |z| difference of "
        "co-simulation and reference solver.",
        table(("h/R", "k_y/R", "ES on altitude alone"), es_alone),
        f"The least added sensing tried first: the pitch rate fed back into the mean stroke angle, stroke_mean = "
        f"-k_q q (k_q in rad per rad/s), k_y/R = {ky_mid:g}.",
        table(("h/R", "k_q", "ES + pitch-rate feedback"), feedback),
    )
