"""Verification of the co-simulation against the stored reference traces (``hoverfmu verify``).

For each stored scenario the co-simulation is run at a communication step h
and compared with its trace (``traces.py``) on their common time grid
(every max(h, 1 ms)).  Each metric has a stated tolerance, relative to the
trace's own scale so that one table serves every species:

=====================  ==================================================  =========================================
metric                 tolerance                                           worst share of it (``verify --all``)
=====================  ==================================================  =========================================
max abs error of z     1e-3 x max|z_ref|  (the acceptance bound)           0.25 (hawkmoth ES, delay 0.04 s)
RMS error of z         5e-4 x max|z_ref|                                   0.40 (hawkmoth ES, delay 0.04 s)
max abs error of w     1e-2 x max|w_ref|                                   0.09 (hawkmoth GA-gain PID)
RMS error of w         1e-3 x max|w_ref|                                   0.51 (hawkmoth GA-gain PID)
final z                1e-3 x max|z_ref|                                   0.24 (hawkmoth ES with filters)
overshoot              0.1 percentage point + 1e-3 x |overshoot_ref|       0.08 (hawkmoth ES, delay 0.04 s)
settling time (2 %)    one flapping period 1/f + 2 grid intervals          0.19 (dragonfly ES)
diverges at            0.1 s (a trace of a diverging loop only)            0.58 (hawkmoth ES, 40 s)
=====================  ==================================================  =========================================

Measured at each trace's step (2e-3 s for ES and open loop, 2.5e-4 s for
PID and the diverging loop; ``hoverfmu verify --all``, either kind).  w has the looser bound: z
integrates w, so w carries the flapping ripple's local errors that z
averages out.  Settling time needs its own kind of bound: z carries a ripple
at the flapping frequency, so the last exit from the 2 % band can move by a
whole ripple period when a crest grazes the band, however small the error of z.

A trace of a loop that diverges (``traces.DIVERGING``) is compared while the
loop holds its height (its ``compared_until_s``), and one more check holds the
time at which the co-simulation diverges to the reference's: within 0.1 s, the
time the loop takes from |z| = 1 m to the blow-up (measured), over which the
two stop on different criteria (the reference at its |z| = 1 km event, the
co-simulation at |z| > 1 km or when its fixed-step plant goes non-finite).

The PID scenarios take de/dt from the plant's velocity (the FMU's rate input,
as the reference has it) and run at 2.5e-4 s: with the paper's GA-optimal
gains, ten to thirty times the hand-tuned ones, U moves within a step while
the harmonic wiring holds it, and coarser steps fail (w RMS 2x its bound at
5e-4 s, z 1.6x at 1e-3 s, divergence at 2e-3 s).
"""

from dataclasses import dataclass
from math import log2, sqrt

import numpy as np

from hoverfmu.cosim.master.step_control import check_tolerance
from hoverfmu.cosim.verification.traces import GRID, TRACES_DIR, StoredTrace, stored_names
from hoverfmu.fmus.errors import InputError
from hoverfmu.fmus.kinds import FmuKind

Z_MAX_REL, Z_RMS_REL = 1e-3, 5e-4
W_MAX_REL, W_RMS_REL = 1e-2, 1e-3
FINAL_REL = 1e-3
OVERSHOOT_ABS, OVERSHOOT_REL = 0.1, 1e-3
SETTLING_GRID_INTERVALS = 2
CONVERGENCE_SCENARIO = "hawkmoth_es_z2_w0_0.2"
"""The scenario of ``hoverfmu verify --convergence`` without --scenario."""
DIVERGENCE_TIME_S = 0.1
METRICS = ("z max", "z RMS", "w max", "w RMS", "final z", "overshoot", "settling")
DIVERGENCE_METRIC = "diverges at"

TOLERANCE_TEXT = (f"tolerances: z max {Z_MAX_REL:g}, z RMS {Z_RMS_REL:g}, w max {W_MAX_REL:g}, "
                  f"w RMS {W_RMS_REL:g}, final z {FINAL_REL:g} (x max|ref| of the signal); overshoot "
                  f"{OVERSHOOT_ABS:g} points + {OVERSHOOT_REL:g} x ref; settling 1/f + "
                  f"{SETTLING_GRID_INTERVALS} grid intervals; a loop that diverges: compared until its "
                  f"trace's compared_until_s, diverges at +-{DIVERGENCE_TIME_S:g} s")


class VerifyError(InputError):
    """Bad verification input (a step that does not fit the 1 ms grid, an unknown trace)."""


def grid_ratio(step):
    """(record_every, trace_stride): how co-simulation rows at ``step`` meet the 1 ms trace rows."""
    if step >= GRID:
        stride = round(step / GRID)
        if abs(stride * GRID - step) > 1e-9 * step:
            raise VerifyError(f"step {step:g} s must be a multiple of the traces' {GRID:g} s grid or divide it")
        return 1, stride
    every = round(GRID / step)
    if abs(every * step - GRID) > 1e-9 * GRID:
        raise VerifyError(f"step {step:g} s must be a multiple of the traces' {GRID:g} s grid or divide it")
    return every, 1


@dataclass
class Check:
    """One metric: the error of the co-simulation and its tolerance (in the metric's unit)."""

    name: str
    error: float
    tolerance: float

    @property
    def passed(self):
        return bool(self.error <= self.tolerance)  # NaN fails


def _step_metrics(t, z):
    from hoverfmu.cosim.hover.metrics import step_metrics

    return step_metrics(t, z)


def compare_signals(t, z, w, z_ref, w_ref, frequency):
    """The checks of (t, z, w) against reference signals on the same grid; ``frequency`` in Hz."""
    z_scale, w_scale = np.max(np.abs(z_ref)), np.max(np.abs(w_ref))
    dz, dw = z - z_ref, w - w_ref
    overshoot, settling = _step_metrics(t, z)
    overshoot_ref, settling_ref = _step_metrics(t, z_ref)
    return [
        Check("z max", float(np.max(np.abs(dz))), Z_MAX_REL * z_scale),
        Check("z RMS", float(sqrt(np.mean(dz * dz))), Z_RMS_REL * z_scale),
        Check("w max", float(np.max(np.abs(dw))), W_MAX_REL * w_scale),
        Check("w RMS", float(sqrt(np.mean(dw * dw))), W_RMS_REL * w_scale),
        Check("final z", float(abs(dz[-1])), FINAL_REL * z_scale),
        Check("overshoot", float(abs(overshoot - overshoot_ref)), OVERSHOOT_ABS + OVERSHOOT_REL * abs(overshoot_ref)),
        Check("settling", float(abs(settling - settling_ref)),
              1.0 / frequency + SETTLING_GRID_INTERVALS * (t[1] - t[0])),
    ]


def compare(trace, t, z, w):
    """The checks of a co-simulated (t, z, w) against a stored trace (rows every max(h, 1 ms)).

    For a trace of a diverging loop, only the rows up to its ``compared_until_s``."""
    stride = int(round((t[1] - t[0]) / GRID)) if len(t) > 1 else 1
    t_ref = trace.column("time")[::stride]
    if trace.compared_until_s is not None:
        rows = int(np.count_nonzero(t_ref <= trace.compared_until_s + 1e-9))
        t, z, w, t_ref = t[:rows], z[:rows], w[:rows], t_ref[:rows]
    if len(t_ref) != len(t) or not np.allclose(t_ref, t, rtol=0, atol=1e-9):
        raise VerifyError(f"{trace.name}: the co-simulation's time grid does not match the trace's")
    return compare_signals(t, z, w, trace.column("z")[::stride][:len(t)], trace.column("w")[::stride][:len(t)],
                           trace.meta["parameters"]["plant"]["f"])


class Diverged(Exception):
    """The co-simulation of a stored scenario diverged (its message names the time)."""

    def __init__(self, message, failed_at_s, signals, terminated_at_s=None):
        super().__init__(message)
        self.failed_at_s = failed_at_s
        self.signals = signals  # (t, z, w) recorded up to the divergence
        self.terminated_at_s = terminated_at_s  # an FMU (a controller from outside) ended the run instead


def with_controller(scenario, controller):
    """``scenario`` with a controller FMU from outside in place of its controller: ``controller`` =
    {"controller_fmu": path, "connect": [...], "params": {"controller.NAME": value}}.  The scenario's plant
    parameters are kept, its controller's dropped (they are hoverfmu's controller's)."""
    from hoverfmu.cosim.hover.scenario import Scenario
    from hoverfmu.fmus.models import parameters

    plant = parameters("FlappingPlant")
    options = scenario.to_dict()
    options["params"] = {name: value for name, value in options["params"].items()
                         if name.startswith("plant.") or ("." not in name and name in plant)}
    options["params"].update(controller.get("params", {}))
    options.update(controller_fmu=controller["controller_fmu"], connect=controller["connect"])
    return Scenario(**options)


def cosimulate(trace, step, fmu_dir=None, kind=FmuKind.PYTHONFMU, controller=None, tolerance=None,
               derivatives=False):
    """(t, z, w) of the co-simulation of a trace's scenario at ``step`` with the FMUs of ``kind``;
    ``controller``: a controller FMU in place of the scenario's, :func:`with_controller`), on the common
    grid; :class:`Diverged` when the run diverged.  ``tolerance``: the master's adaptive step
    (hoverfmu.cosim.master.step_control) within ``step``, which stays the recorded grid; ``derivatives``
    (with ``tolerance``): its input extrapolation with the FMUs' derivatives (Scenario.tolerance_derivatives)."""
    from hoverfmu.cosim.hover.api import run

    every, _ = grid_ratio(step)
    scenario = trace.scenario.with_options(step=step, record_every=every, native=kind.native, fmi=kind.fmi)
    if tolerance is not None:
        scenario = scenario.with_options(tolerance=tolerance, tolerance_derivatives=derivatives)
    if controller is not None:
        scenario = with_controller(scenario, controller)
    result, summary = run(scenario, fmu_dir)
    signals = result.column("time"), result.column("z"), result.column("w")
    if summary["status"] != "ok":
        raise Diverged(summary["message"], summary.get("failed_at_s"), signals, summary.get("terminated_at_s"))
    return signals


def failed_checks():
    """The checks of a run that produced no comparable trace: every one fails (NaN)."""
    return [Check(name, float("nan"), float("nan")) for name in METRICS]


def default_step(trace):
    """The step a trace's scenario names: its controller's default (2e-3 s ES, 2.5e-4 s PID), or the
    finer step a diverging loop needs (its growing mode amplifies the step's error)."""
    return trace.scenario.step


def verify_one(trace, step, fmu_dir=None, kind=FmuKind.PYTHONFMU, controller=None, tolerance=None,
               derivatives=False):
    """(name, checks, note) of one stored trace.

    ``step`` None: the step of the trace's scenario.  A run that diverges fails every check, unless
    the trace's loop diverges too: then its signals are compared up to the trace's
    ``compared_until_s`` and the time of divergence is one more check.  A run that does not diverge
    where the trace does fails every check."""
    step = default_step(trace) if step is None else step
    try:
        signals = cosimulate(trace, step, fmu_dir, kind, controller, tolerance, derivatives)
    except Diverged as error:
        if error.terminated_at_s is not None:  # the stored trace goes on: nothing to compare it with
            return trace.name, failed_checks(), (f"co-simulation terminated at {error.terminated_at_s:.6g} s "
                                                 f"(an FMU asked to end it): {error}")
        if trace.failed_at_s is None:
            return trace.name, failed_checks(), f"co-simulation diverged: {error}"
        failed_at = error.failed_at_s if error.failed_at_s is not None else float(error.signals[0][-1])
        time = Check(DIVERGENCE_METRIC, abs(failed_at - trace.failed_at_s), DIVERGENCE_TIME_S)
        if error.signals[0][-1] < trace.compared_until_s:
            return trace.name, failed_checks() + [time], f"co-simulation diverged early: {error}"
        return trace.name, compare(trace, *error.signals) + [time], \
            f"diverged at {failed_at:.6g} s, the reference at {trace.failed_at_s:.6g} s"
    if trace.failed_at_s is not None:
        missed = Check(DIVERGENCE_METRIC, float("inf"), DIVERGENCE_TIME_S)
        return (trace.name, failed_checks() + [missed],
                f"the co-simulation did not diverge; the reference does at {trace.failed_at_s:.6g} s")
    return trace.name, compare(trace, *signals), ""


def verify(names, step, folder=TRACES_DIR, fmu_dir=None, kind=FmuKind.PYTHONFMU, controller=None, tolerance=None,
           derivatives=False):
    """[(name, [Check, ...], note)] for the stored traces ``names`` at communication step ``step``
    (None: each at its controller's default step), with the FMUs of ``kind``, and
    ``controller`` (:func:`with_controller`) in place of the scenarios' controllers when given;
    ``tolerance``: each run with the master's adaptive step, recorded at ``step``; ``derivatives``: with the
    FMUs' derivatives in its input extrapolation."""
    if step is not None:
        grid_ratio(step)  # reject a bad step before any run
    traces = [load(name, folder) for name in names]
    if controller is not None:  # a mapping that does not fit is bad input, before any run
        for trace in traces:
            with_controller(trace.scenario, controller)
    if tolerance is not None:
        check_tolerance(tolerance)  # bad input before any run
    if derivatives and tolerance is None:
        raise VerifyError("derivatives go with a tolerance (the adaptive step's input extrapolation)")
    return [verify_one(trace, step, fmu_dir, kind, controller, tolerance, derivatives) for trace in traces]


def load(name, folder=TRACES_DIR):
    try:
        return StoredTrace(name, folder)
    except FileNotFoundError:
        known = ", ".join(stored_names(folder)) or "none"
        raise VerifyError(f"no stored trace {name!r} in {folder} (stored: {known})") from None


def _cell(check):
    if check is None:  # a metric that does not apply to this trace
        return f"{'':>19}"
    text = f"{check.error:.2e}/{check.tolerance:.1e}" if check.tolerance == check.tolerance else "-"
    return f"{text:>18}{' ' if check.passed else '!'}"


def table(results, step, kind="pythonfmu"):
    """The verification table as text: one row per scenario, error/tolerance per metric ('!' fails).

    ``kind``: the FMUs' kind, then what else the runs were made with (", adaptive step, ...")."""
    width = max([len(name) for name, _, _ in results] + [8])
    metrics = METRICS + ((DIVERGENCE_METRIC,) if any(c.name == DIVERGENCE_METRIC for _, checks, _ in results
                                                     for c in checks) else ())
    at = ("the traces' steps (2e-3 s ES and open loop, 2.5e-4 s PID and the diverging loop)" if step is None
          else f"step {step:g} s")
    kind, _, how = kind.partition(",")
    runs = f"{kind} FMUs{',' + how if how else ''}"
    lines = [f"verify ({runs}) at {at} against the stored traces; each cell: error / tolerance "
             "(units of the signal: m, m/s, percentage points, s), '!' marks a failure",
             TOLERANCE_TEXT,
             f"{'scenario':<{width}}  " + " ".join(f"{m:>18} " for m in metrics) + "  result"]
    for name, checks, note in results:
        verdict = "pass" if all(c.passed for c in checks) else "FAIL"
        by_name = {c.name: c for c in checks}
        lines.append(f"{name:<{width}}  " + " ".join(_cell(by_name.get(m)) for m in metrics) + f"  {verdict}"
                     + (f" ({note})" if note else ""))
    passed = sum(all(c.passed for c in checks) for _, checks, _ in results)
    lines.append(f"{passed} of {len(results)} scenarios pass")
    return "\n".join(lines)


def all_passed(results):
    return all(c.passed for _, checks, _ in results for c in checks)


# --- convergence -----------------------------------------------------------------

def convergence(name, step, levels=4, folder=TRACES_DIR, fmu_dir=None, kind=FmuKind.PYTHONFMU):
    """[(h, max|dz|, RMS dz, max|dw|)] at h = step, step/2, ... (``levels`` steps).

    All runs are compared on the grid of the coarsest step, so the errors
    differ only by the step that produced them.
    """
    trace = load(name, folder)
    step = default_step(trace) if step is None else step
    coarse = step
    rows = []
    for level in range(levels):
        h = step / 2 ** level
        try:
            t, z, w = cosimulate(trace, h, fmu_dir, kind)
        except Diverged as error:
            raise VerifyError(f"{name}: the co-simulation at step {h:g} s diverged: {error}") from None
        keep = int(round(coarse / max(h, GRID)))
        t, z, w = t[::keep], z[::keep], w[::keep]
        checks = {c.name: c.error for c in compare(trace, t, z, w)}
        rows.append((h, checks["z max"], checks["z RMS"], checks["w max"]))
    return rows


def observed_orders(errors):
    """log2(e(h) / e(h/2)) between successive halvings (NaN where an error is 0)."""
    return [log2(a / b) if a > 0 and b > 0 else float("nan") for a, b in zip(errors[:-1], errors[1:])]


def convergence_table(name, rows):
    """Text table of :func:`convergence` rows with the observed orders."""
    lines = [f"convergence of {name} against its stored trace (compared every {rows[0][0]:g} s)",
             f"{'step h [s]':>12}{'max|dz| [m]':>14}{'order':>7}{'RMS dz [m]':>13}{'order':>7}"
             f"{'max|dw| [m/s]':>15}{'order':>7}"]
    orders = [[float("nan")] + observed_orders([r[i] for r in rows]) for i in (1, 2, 3)]
    for k, (h, *errors) in enumerate(rows):
        cells = "".join(f"{e:>{w}.3e}{'' if k == 0 else f'{orders[i][k]:7.2f}':>7}"
                        for i, (e, w) in enumerate(zip(errors, (14, 13, 15))))
        lines.append(f"{h:>12.4g}{cells}")
    return "\n".join(lines)
