"""Species data: the one table every part of hoverfmu reads.

Sources (paper = Elgohary and Eisa, "Hovering Flight in Flapping Insects and Hummingbirds"):

* ``tab:morphological_parameters`` (Table I): f and the morphology.
* ``tab:Model parameters`` (Table II): kd1, kL, kd2, kd3, I_F.
* ``Tab: ESC_model_parameters`` (Table III): ES amplitude a and gain K for
  J = z^2 and J = wdot^2.
* ``tab:comparison of flapping amplitude values`` (Table IV): flapping
  amplitude observed in nature and the paper's ES value.
* Hawkmoth only: the coefficients of the authors' published simulation code
  (MDCL-UC/Hovering-Flapping-with-ES-Feedback-System,
  docs/conventions.md), which produced the published figures.  They are the default;
  ``coefficient_set="table"`` selects Table II instead.
"""

TABLE_I = "paper Table I (tab:morphological_parameters)"
TABLE_II = "paper Table II (tab:Model parameters)"
TABLE_III = "paper Table III (Tab: ESC_model_parameters)"
TABLE_IV = "paper Table IV (tab:comparison of flapping amplitude values)"
AUTHORS_CODE = "authors' simulation code (docs/conventions.md)"

COEFFICIENT_NAMES = ("kd1", "kL", "kd2", "kd3", "I_F")
"""Model coefficients: kd1 [1/rad], kL [m/rad^2], kd2 [1/rad], kd3 [1/m], I_F [kg m^2]."""

# name: Table II coefficients, Table I frequency and morphology, Table III ES, Table IV amplitudes.
_TABLE = {
    "hawkmoth": dict(
        table_ii=(0.0354, 6.216e-04, 0.3492, 17.3331, 1.3179e-07),
        f=26.3, Phi_deg=60.5, S_mm2=947.8, R_mm=51.9, c_mm=18.3, r1=0.440, r2=0.525, m_mg=1648,
        es_z2=(180.0, 10000.0), es_wdot2=(183.92, 0.5), amp_bio=1.05, amp_es=1.07),
    "cranefly": dict(
        table_ii=(0.0787, 2.647e-04, 0.4237, 114.9124, 5.703e-11),
        f=45.5, Phi_deg=61.5, S_mm2=30.2, R_mm=12.7, c_mm=2.38, r1=0.554, r2=0.601, m_mg=11.4,
        es_z2=(274.0, 10000.0), es_wdot2=(287.86, 0.5), amp_bio=1.07, amp_es=1.03),
    "bumblebee": dict(
        table_ii=(0.0072, 2.204e-05, 0.2826, 82.5021, 9.453e-11),
        f=155.0, Phi_deg=58.0, S_mm2=54.9, R_mm=13.2, c_mm=4.02, r1=0.490, r2=0.550, m_mg=175,
        es_z2=(966.0, 10000.0), es_wdot2=(969.7, 0.5), amp_bio=1.01, amp_es=0.98),
    "dragonfly": dict(
        table_ii=(0.0115, 2.548e-05, 0.1127, 45.1702, 7.956e-11),
        f=157.0, Phi_deg=54.5, S_mm2=36.9, R_mm=11.4, c_mm=3.19, r1=0.481, r2=0.543, m_mg=68.4,
        es_z2=(876.0, 10000.0), es_wdot2=(880.49, 0.5), amp_bio=0.95, amp_es=0.91),
    "hoverfly": dict(
        table_ii=(0.0143, 3.715e-05, 0.3099, 106.9442, 1.945e-11),
        f=160.0, Phi_deg=45.0, S_mm2=20.5, R_mm=9.3, c_mm=2.20, r1=0.516, r2=0.570, m_mg=27.3,
        es_z2=(737.0, 10000.0), es_wdot2=(740.24, 0.5), amp_bio=0.78, amp_es=0.75),
    "hummingbird": dict(
        table_ii=(0.099, 1.549e-04, 0.5515, 30.6250, 4.452e-08),
        f=48.0, Phi_deg=70.0, S_mm2=611.0, R_mm=48.0, c_mm=12.7, r1=0.428, r2=0.492, m_mg=4320,
        es_z2=(390.0, 10000.0), es_wdot2=(407.82, 0.5), amp_bio=1.22, amp_es=1.19),
}

_AUTHORS_CODE_COEFFICIENTS = {
    "hawkmoth": (0.0353739, 0.000621676, 0.33915, 16.5766, 1.37801e-7),
}

SPECIES = tuple(_TABLE)
OBJECTIVES = ("z2", "wdot2")
COEFFICIENT_SETS = ("default", "table")


def species_parameters(name, coefficient_set="default"):
    """All parameters of one species as a flat dict, with a ``sources`` dict.

    Parameters
    ----------
    name : str
        One of :data:`SPECIES`.
    coefficient_set : str
        ``"default"`` uses the authors' code values where they exist
        (hawkmoth) and Table II elsewhere; ``"table"`` always uses Table II.

    Returns
    -------
    dict
        kd1, kL, kd2, kd3, I_F, f [Hz], the ES amplitude and gain for both
        objectives (``a_z2``, ``K_z2``, ``a_wdot2``, ``K_wdot2``), the Table I
        morphology and the Table IV amplitudes [rad], plus ``sources`` naming
        where each value comes from.
    """
    if name not in _TABLE:
        raise KeyError(f"unknown species {name!r}; choose one of {', '.join(SPECIES)}")
    if coefficient_set not in COEFFICIENT_SETS:
        raise KeyError(f"unknown coefficient set {coefficient_set!r}; choose one of "
                       f"{', '.join(COEFFICIENT_SETS)}")
    row = _TABLE[name]
    use_code = coefficient_set == "default" and name in _AUTHORS_CODE_COEFFICIENTS
    coefficients = _AUTHORS_CODE_COEFFICIENTS[name] if use_code else row["table_ii"]
    coefficient_source = AUTHORS_CODE if use_code else TABLE_II
    params = dict(zip(COEFFICIENT_NAMES, coefficients))
    params.update(
        f=row["f"], a_z2=row["es_z2"][0], K_z2=row["es_z2"][1],
        a_wdot2=row["es_wdot2"][0], K_wdot2=row["es_wdot2"][1],
        Phi_deg=row["Phi_deg"], S_mm2=row["S_mm2"], R_mm=row["R_mm"], c_mm=row["c_mm"],
        r1=row["r1"], r2=row["r2"], m_mg=row["m_mg"],
        amplitude_bio_rad=row["amp_bio"], amplitude_es_paper_rad=row["amp_es"],
    )
    sources = dict.fromkeys(COEFFICIENT_NAMES, coefficient_source)
    sources.update(dict.fromkeys(("f", "Phi_deg", "S_mm2", "R_mm", "c_mm", "r1", "r2", "m_mg"),
                                 TABLE_I))
    sources.update(dict.fromkeys(("a_z2", "K_z2", "a_wdot2", "K_wdot2"), TABLE_III))
    sources.update(dict.fromkeys(("amplitude_bio_rad", "amplitude_es_paper_rad"), TABLE_IV))
    params["sources"] = sources
    return params


def table_ii(name):
    """The Table II coefficients (kd1, kL, kd2, kd3, I_F) exactly as published."""
    return dict(zip(COEFFICIENT_NAMES, _TABLE[name]["table_ii"]))


HAWKMOTH = species_parameters("hawkmoth")
"""The default case of every FMU: hawkmoth, authors' code coefficients."""
