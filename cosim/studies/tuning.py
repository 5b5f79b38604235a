"""PID tuning by differential evolution, each generation evaluated in parallel on a Dask cluster.

The paper's authors tuned (kp, ki, kd) with MATLAB's ``ga`` (reference-notes
section 2): bounds :data:`hoverfmu.cosim.hover.paper.GA_BOUNDS`, cost = the sum over the
simulation's samples of (0.1 - z)^2 for a 10 s run, +inf for a failed run.
Here the same search space and cost drive scipy's ``differential_evolution``:

* **samples**: every communication step of the co-simulation, both ends
  included (t_end / step + 1 samples; the step is the scenario's default for
  the PID unless given).  The authors'
  Simulink sampling is not published, so our cost differs from theirs by a
  scale factor (about the ratio of the sample counts) and a little
  quadrature error; the argmin, not the scale, is what matters.
* **failed runs** (diverged, or an FMU error) cost :func:`failure_cost`
  instead of inf: a finite number larger than the cost of any run that
  completes (every |z| within :data:`hoverfmu.cosim.hover.scenario.Z_BOUND`), graded by how
  long the run lasted (a run failing at t costs F x (2 - t / t_end), F the
  base penalty).  Any completed run still beats any failed one, so the argmin
  is that of the paper's cost.  Why not inf, nor one constant: over the
  paper's linearly sampled bounds most candidates diverge (a PID whose U
  turns negative lifts the body ever harder, since lift grows with U^2), and
  a population of equal costs has zero spread, which scipy's convergence test
  (std <= tol x mean) takes for convergence after one generation; with inf
  that test is NaN and gives runtime warnings.  The grading also tells the
  search which failures are closer to stable.
* **search**: ``updating="deferred"`` (one whole generation per map call, so
  the population is evaluated in parallel), ``polish=False`` (the L-BFGS-B
  polish would run serially with finite-difference gradients of a simulation
  cost whose landscape has a cliff at the stability boundary), ``tol=0`` (so
  exactly ``maxiter`` generations run: a relative spread test means little
  for costs spanning many orders of magnitude, and a budget is what the user
  sets), scipy's other defaults (best1bin, mutation (0.5, 1), recombination
  0.7, Latin-hypercube start), sampling the bounds linearly as MATLAB's ga
  does.
  The run is seeded (``rng=seed``) and the costs are deterministic, so the
  same seed gives identical gains, whatever the number of workers.
"""

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import differential_evolution

from hoverfmu.cosim.hover import paper
from hoverfmu.cosim.studies.dask_runner import ClientMap
from hoverfmu.cosim.hover.scenario import Z_BOUND, Scenario

GAIN_NAMES = ("kp", "ki", "kd")
CHECK_T_END = 20.0
"""Length of the runs that report overshoot and settling time of the gains, s
(the paper's tab:ES_optimal_PID_disturbance runs)."""


def pid_scenario(species, w0, t_end, step, gains, native=False):
    """The PID scenario with gains (kp, ki, kd); ``step`` None: the scenario's default for the PID."""
    return Scenario(species=species, controller="pid", w0=w0, t_end=t_end, **({} if step is None else {"step": step}),
                    params={f"controller.{name}": float(value) for name, value in zip(GAIN_NAMES, gains)},
                    native=native)


def failure_cost(t_end, step, failed_at=None):
    """Cost of a run that failed at ``failed_at`` s (None: the base penalty F).

    F is more than 10 x the largest cost a completed run can have (every
    sample at |z| = Z_BOUND); a failure at t costs F x (2 - t / t_end), so
    any failure costs at least F and an earlier one more.
    """
    samples = round(t_end / step) + 1
    base = 10.0 * samples * (Z_BOUND + 1.0) ** 2
    return base if failed_at is None else base * (2.0 - min(max(failed_at / t_end, 0.0), 1.0))


@dataclass(frozen=True)
class PidCost:
    """The tuning cost of gains (kp, ki, kd), evaluated on a Dask worker holding the FMUs ``fmu_hash``.

    sum over every communication step of (z_desired - z)^2, in m^2 (z_desired
    is the PID's set point, 0.1 m); :func:`failure_cost` for a failed run.
    """

    species: str
    w0: float
    t_end: float
    step: float
    fmu_hash: str
    native: bool = False

    def __call__(self, gains):
        from hoverfmu.cosim.studies.dask_runner import worker_fmu_dir
        from hoverfmu.cosim.master.execution import simulate
        from hoverfmu.cosim.hover.fmu_store import fmu_paths
        try:
            setup = pid_scenario(self.species, self.w0, self.t_end, self.step, gains, self.native).setup
            result = simulate(setup.system, fmu_paths(worker_fmu_dir(self.fmu_hash, self.native)), self.step,
                              self.t_end)
        except Exception:  # an FMU rejected its set-up: a failed simulation
            return failure_cost(self.t_end, self.step, 0.0)
        if result.status != "ok":
            return failure_cost(self.t_end, self.step, result.failed_at_s)
        z_desired = setup.controller["z_desired"]
        return float(np.sum((z_desired - result.column("z")) ** 2))


@dataclass
class TuningResult:
    """Best gains, the search's record and the check runs.

    ``evaluations``: (generation, kp, ki, kd, cost) of every evaluation,
    generation 0 being the initial population; ``history``: per generation
    (generation, evaluations so far, best cost so far, its kp, ki, kd,
    completed share of the generation's runs); ``checks``: 'found' and, when
    published, 'paper' -> gains, tuning cost and the summary of a
    CHECK_T_END run.
    """

    settings: dict
    gains: tuple
    cost: float
    nfev: int
    nit: int
    message: str
    failure_cost: float
    evaluations: list = field(default_factory=list)
    history: list = field(default_factory=list)
    checks: dict = field(default_factory=dict)
    wall_time_s: float = 0.0


def paper_gains(species, w0):
    """The paper's GA-optimal gains for (species, w0), or None where none are published."""
    if species == "hawkmoth" and w0 in paper.HAWKMOTH_GA_PID_GAINS:
        return paper.HAWKMOTH_GA_PID_GAINS[w0]
    return paper.GA_PID_GAINS.get(species) if w0 == 0.2 else None


def tune_pid(client, fmu_hash, species, w0=0.2, popsize=15, maxiter=30, seed=0, t_end=10.0,
             step=None, check_t_end=CHECK_T_END, progress=False, native=False):
    """Tune (kp, ki, kd) for ``species`` at initial velocity ``w0`` (m/s); return a :class:`TuningResult`.

    Population = popsize x 3 candidates, evaluated once initially and once per
    generation: popsize x 3 x (maxiter + 1) simulations of t_end s, at the
    communication step ``step`` (s; None: the scenario's default for the PID).
    ``progress``: a bar per generation on a terminal's stderr.
    """
    import time

    started = time.perf_counter()
    step = pid_scenario(species, w0, t_end, step, paper.GA_BOUNDS[0]).step  # validates, before any work
    cost = PidCost(species, float(w0), float(t_end), float(step), fmu_hash, native)
    bar = _generation_bar(maxiter + 1, failure_cost(t_end, step), progress)
    mapper = ClientMap(client, bar.after_call)
    try:
        found = differential_evolution(cost, list(zip(*paper.GA_BOUNDS)), popsize=popsize, maxiter=maxiter,
                                       rng=seed, tol=0.0, updating="deferred", workers=mapper, polish=False)
    finally:
        bar.close()
    settings = dict(species=species, w0=float(w0), popsize=popsize, maxiter=maxiter, seed=seed, t_end=float(t_end),
                    step=float(step), bounds=paper.GA_BOUNDS, population=len(mapper.calls[0][0]), native=native)
    result = TuningResult(settings, tuple(float(g) for g in found.x), float(found.fun), int(found.nfev),
                          int(found.nit), str(found.message), failure_cost(t_end, step))
    result.evaluations, result.history = _logs(mapper.calls, result.failure_cost)
    result.checks = _checks(client, cost, result.gains, paper_gains(species, w0), check_t_end)
    result.wall_time_s = time.perf_counter() - started
    return result


class _generation_bar:
    """tqdm over generations showing the best cost so far and the share of completed runs."""

    def __init__(self, total, failed, enabled):
        import sys

        from tqdm import tqdm

        self.bar = tqdm(total=total, unit="gen", dynamic_ncols=True, disable=not (enabled and sys.stderr.isatty()))
        self.failed, self.best = failed, None

    def after_call(self, items, costs):
        low = min(costs)
        self.best = low if self.best is None else min(self.best, low)
        completed = sum(c < self.failed for c in costs)
        self.bar.set_postfix_str(f"best cost {self.best:.4g}, completed {completed}/{len(costs)}", refresh=False)
        self.bar.update(1)

    def close(self):
        self.bar.close()


def _logs(calls, failed):
    evaluations, history, best, count = [], [], None, 0
    for generation, (items, costs) in enumerate(calls):
        for gains, value in zip(items, costs):
            evaluations.append((generation, *map(float, gains), float(value)))
            if best is None or value < best[0]:
                best = (float(value), tuple(map(float, gains)))
        count += len(items)
        completed = sum(value < failed for value in costs) / len(costs)
        history.append((generation, count, best[0], *best[1], completed))
    return evaluations, history


def _checks(client, cost, found, published, t_end):
    """Tuning cost and a t_end-s run of the found gains and of the paper's (on the cluster)."""
    from hoverfmu.cosim.studies.sweep import canonical, run_task

    cases = {"found": found, **({"paper": published} if published is not None else {})}
    futures = {name: (client.submit(cost, np.array(gains), pure=False),
                      client.submit(run_task, canonical(pid_scenario(cost.species, cost.w0, t_end, cost.step, gains,
                                                                     cost.native)),
                                    cost.fmu_hash, False, pure=False))
               for name, gains in cases.items()}
    checks = {}
    for name, (cost_future, run_future) in futures.items():
        summary = run_future.result()["summary"]
        checks[name] = {"gains": dict(zip(GAIN_NAMES, map(float, cases[name]))), "cost": cost_future.result(),
                        "t_end": t_end, "summary": summary}
    return checks


# --- output ------------------------------------------------------------------------

def write_tuning(out, result):
    """best_gains.json, history.csv, evaluations.csv and convergence.png into ``out`` (each atomically)."""
    from pathlib import Path

    from hoverfmu.cosim.hover.results import write_json, write_trace

    out = Path(out)
    write_trace(out / "evaluations.csv", ["generation", *GAIN_NAMES, "cost"], np.array(result.evaluations))
    write_trace(out / "history.csv", ["generation", "evaluations", "best_cost", *GAIN_NAMES, "completed_share"],
                np.array(result.history))
    write_json(out / "best_gains.json", {
        **dict(zip(GAIN_NAMES, result.gains)), "cost": result.cost,
        "cost_definition": "sum over every communication step (both ends) of (z_desired - z)^2, m^2; "
                           f"a run failing at t: F x (2 - t / t_end), F = {result.failure_cost:.6g}",
        "settings": result.settings, "nfev": result.nfev, "nit": result.nit, "message": result.message,
        "checks": result.checks, "wall_time_s": result.wall_time_s})
    write_convergence_plot(out / "convergence.png", result)


def write_convergence_plot(path, result):
    """Costs of every completed evaluation and the best so far, per generation; and the best gains."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from hoverfmu.cosim.hover.results import save_figure

    evaluations, history = np.array(result.evaluations), np.array(result.history)
    completed = evaluations[:, 4] < result.failure_cost
    figure, (costs, gains) = plt.subplots(2, 1, sharex=True, figsize=(8, 7))
    costs.scatter(evaluations[completed, 0], evaluations[completed, 4], s=6, color="0.6", label="evaluations")
    costs.plot(history[:, 0], history[:, 2], color="C0", lw=1.5, label="best so far")
    costs.set_yscale("log")
    costs.set_ylabel("cost sum (0.1 - z)^2 [m^2]")
    costs.legend()
    costs.set_title(f"{result.settings['species']}, w0 = {result.settings['w0']} m/s: differential evolution, "
                    f"seed {result.settings['seed']}")
    for column, name in enumerate(GAIN_NAMES, start=3):
        gains.plot(history[:, 0], history[:, column], label=name)
    gains.set_yscale("log")
    gains.set_ylabel("best gains")
    gains.set_xlabel("generation (0 = initial population)")
    gains.legend()
    for axis in (costs, gains):
        axis.grid(alpha=0.3)
    figure.tight_layout()
    save_figure(figure, path)
