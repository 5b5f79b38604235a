"""``python -m conformance JOB.json RESULTS.json``: run the suite as a job describes, write the outcomes.

JOB.json::

    {"fmus": {"pythonfmu": {"FlappingPlant": "/path/FlappingPlant.fmu", ...}, "native": {...}},
     "work": "/a/scratch/folder",
     "cases": true,                 # or a list of substrings: only the cases whose name has one
     "fuzz": {"seed": 11, "sequences": 330, "batch": 11},   # or null
     "jobs": 2,                     # children at once
     "timeout_factor": 1.0}         # e.g. 50 under valgrind

RESULTS.json: per task its exit (clean, crash, unclean, hang, exception), the
call in progress when a child died, the number of calls, statuses, and every
call that did not do what was expected; plus the totals.

The runner must stay single-threaded (it forks), and nothing above
``run_tasks`` may hold a ``with`` or ``finally`` block (see runner.py).
"""

import json
import re
import sys
from collections import Counter
from pathlib import Path

from . import cases as case_module
from .cases import Trial
from .fuzz import fuzz_tasks, single_sequence_tasks
from .host import Fmu, Host
from .runner import Task, run_tasks


def _safe(name):
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name)


def _case_task(name, function, fmu, fmus, work, timeout):
    def run(channel):
        folder = work / "cases" / _safe(name)
        folder.mkdir(parents=True, exist_ok=True)
        host = Host(channel)
        try:
            function(Trial(fmu, fmus, host, folder))
        finally:  # in the child: what was recorded before an exception still counts
            host.flush()
    return Task(name, run, timeout)


def case_tasks(fmus, work, selection, factor):
    """One task per (case, FMU), per (case, kind) or per case, as each case's scope says."""
    tasks = []
    for case_name, function, scope, when, timeout in case_module.CASES:
        if selection is not True and not any(s in case_name for s in selection):
            continue
        if scope == "fmu":
            groups = [(f.label, f, fmus) for f in fmus if when(f)]
        elif scope == "kind":
            groups = []
            for kind in sorted({f.kind for f in fmus}):
                group = [f for f in fmus if f.kind == kind]
                groups.append((kind, group[0], group))
        else:
            groups = [("all", fmus[0], fmus)]
        for label, fmu, group in groups:
            tasks.append(_case_task(f"{label}/{case_name}", function, fmu, group, work, timeout * factor))
    return tasks


def summarize(outcome):
    statuses = Counter(record["status"] for _, record in outcome.records if record["expect"] != "check")
    return {"name": outcome.name, "exit": outcome.exit, "detail": outcome.detail, "last_call": outcome.last_call,
            "last_case": outcome.last_case, "pid": outcome.pid,
            "ambiguous": outcome.ambiguous, "seconds": round(outcome.seconds, 3), "cpu": round(outcome.cpu, 3),
            "calls": sum(statuses.values()), "checks": sum(1 for _, r in outcome.records if r["expect"] == "check"),
            "statuses": dict(statuses),
            "ok_calls": dict(Counter(record["call"].split("(")[0] for _, record in outcome.records
                                     if record["status"] == "OK")),
            "problems": [dict(record, case=case) for case, record in outcome.records if record["problem"]]}


def main(job_path, results_path):
    job = json.loads(Path(job_path).read_text())
    work = Path(job["work"])
    fmus = [Fmu(kind, name, path, work / "fmus" / kind / name)
            for kind, models in sorted(job["fmus"].items()) for name, path in sorted(models.items())]
    factor, jobs = job.get("timeout_factor", 1.0), job.get("jobs", 2)
    tasks = case_tasks(fmus, work, job.get("cases", True), factor) if job.get("cases", True) else []
    outcomes = run_tasks(tasks, jobs)
    # the fuzz sequences are generated only now, so that the explicit cases' children do not inherit them
    # (a child's exit touches, and so copies, every page of the runner's heap)
    batches = fuzz_tasks(fmus, job["fuzz"], factor) if job.get("fuzz") else []
    batch_outcomes = run_tasks(batches, jobs)
    # a failing batch is run again sequence by sequence, each in its own child, to name the culprit
    singles = [single for batch, outcome in zip(batches, batch_outcomes) if outcome.failed
               for single in single_sequence_tasks(batch, factor)]
    single_outcomes = run_tasks(singles, jobs)
    outcomes += batch_outcomes
    results = {"tasks": [summarize(o) for o in outcomes],
               "reruns": [summarize(o) for o in single_outcomes],
               "n_cases": len(tasks), "n_batches": len(batches),
               "n_sequences": sum(len(b.subcases) for b in batches)}
    Path(results_path).write_text(json.dumps(results, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(*sys.argv[1:3]))
