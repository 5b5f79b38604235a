"""How the report's runs are carried out: runners for its grids (:func:`sequential_runner` in this process,
:func:`dask_runner` through the sweep engine on Dask) and the GA tuner of section 6 (:func:`dask_tuner`).  They
write no section.

A runner is ``runner(scenarios, name) -> summaries``, one summary per scenario in order; a tuner is
``tuner(species, w0) -> TuningResult``.
"""

import time
from pathlib import Path

from hoverfmu.fmus.kinds import FmuKind

from .ga_pid import PROFILE_POINTS


def sequential_runner(scenarios, name=None, fmu_dir=None):
    """Summaries of ``scenarios`` run one after the other in this process (``name``, the grid's label, is
    unused; :func:`dask_runner` is the parallel, resumable runner).  ``fmu_dir``: FMUs of the scenarios' kind."""
    from hoverfmu.cosim.hover.api import run

    return [run(s, fmu_dir)[1] for s in scenarios]


def dask_runner(client, fmu_hash, store, progress=True):
    """A runner that evaluates each grid through the sweep engine on Dask, into a resumable store.

    The grid named ``name`` goes to ``store/<fmu_hash>/<name>``: a rerun
    with the same FMUs skips its finished runs; other FMUs get folders of
    their own.  ``runner.workers`` (:class:`WorkerCalls`): the report's
    :meth:`.report.Report.compute` on the same workers (the direct runs,
    whose traces the figures need, and the sections' other work).
    """
    from hoverfmu.cosim.studies.sweep import execute_runs, run_id

    def runner(scenarios, name):
        ids = [run_id(s) for s in scenarios]
        runs = tuple(dict(zip(ids, scenarios)).items())
        manifest = {"made_by": "hoverfmu reproduce", "grid": name, "runs": len(runs)}
        report = execute_runs(runs, Path(store) / fmu_hash / name, client, fmu_hash, manifest, progress=progress)
        records = {r["id"]: r for r in report.records}
        return [{**records[i]["summary"], "status": records[i]["status"], "message": records[i]["message"],
                 "failed_at_s": records[i].get("failed_at_s")} for i in ids]

    runner.workers = WorkerCalls(client, fmu_hash)
    return runner


class WorkerCalls:
    """The report's calls (:meth:`.report.Report.compute`) on the Dask workers of ``client``, with the FMUs shipped
    as ``fmu_hash``: one task per call."""

    def __init__(self, client, fmu_hash):
        self.client, self.fmu_hash = client, fmu_hash

    def submit(self, calls, priority=0):
        """Futures of ``calls`` ([(function, args)]), all submitted at once; a lower ``priority`` runs after."""
        return [self.client.submit(_on_worker, function, self.fmu_hash, args, pure=False, priority=priority)
                for function, args in calls]

    def gather(self, futures):
        return self.client.gather(futures)

    def cpu_s(self):
        """s: the CPU time the workers' processes have used so far, summed."""
        return sum(self.client.run(time.process_time).values())


def _on_worker(function, fmu_hash, args):
    """On a worker: ``function(place, *args)`` with the FMUs shipped as ``fmu_hash`` and the worker's pool."""
    from hoverfmu.cosim.studies.dask_runner import worker_fmu_dir
    from hoverfmu.cosim.studies.sweep import worker_pool

    from .report import Place

    return function(Place(lambda kind: worker_fmu_dir(fmu_hash, kind), worker_pool()), *args)


def dask_tuner(client, fmu_hash, budget, kind=FmuKind.PYTHONFMU, checkpoints=None):
    """A tuner running :func:`hoverfmu.cosim.studies.tuning.tune_pid` with ``budget`` on the same cluster
    (``kind``: the FmuKind, which must be among those shipped); it returns the
    :class:`~hoverfmu.cosim.studies.tuning.TuningResult`.  ``checkpoints``: a folder for each tuning's
    checkpoint, so that a report run again resumes (or reuses) its tunings.  ``tuner.profile(species, w0,
    start, end)``: the cost along the line between two gain sets (:func:`hoverfmu.cosim.studies.tuning.cost_along`)."""
    from hoverfmu.cosim.studies import tuning

    def tuner(species, w0):
        checkpoint = None if checkpoints is None else Path(checkpoints) / f"{species}_w0_{w0:g}.pkl"
        return tuning.tune_pid(client, fmu_hash, species, w0, budget["popsize"], budget["maxiter"], budget["stall"],
                               0, 10.0, budget["step"], progress=True, kind=kind, checkpoint=checkpoint)

    def profile(species, w0, start, end):
        step = tuning.pid_scenario(species, w0, 10.0, budget["step"], start).step
        case = tuning.PidCost(species, float(w0), 10.0, float(step), fmu_hash, kind)
        return tuning.cost_along(client, case, start, end, points=PROFILE_POINTS)
    tuner.profile = profile
    return tuner
