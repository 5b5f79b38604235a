"""``python -m conformance JOB.json RESULTS.json``: run the suite as a job describes, write the outcomes.

JOB.json::

    {"fmus": {"pythonfmu": {"FlappingPlant": "/path/FlappingPlant.fmu", ...}, "native": {...},
              "native-fmi3": {...}},  # FMUs of either FMI version, as their model descriptions say
     "work": "/a/scratch/folder",
     "cases": true,                 # or a list of substrings: only the cases whose name has one
     "fuzz": {"2": {"seed": 11, "sequences": 330, "batch": 11},    # per FMI version, or null
              "3": {"seed": 11, "sequences": 96, "batch": 12}},
     "jobs": 2,                     # children at once
     "timeout_factor": 1.0}         # e.g. 50 under valgrind

RESULTS.json: per task its FMI version, its exit (clean, crash, unclean, hang,
exception), the call in progress when a child died, the number of calls,
statuses, and every call that did not do what was expected; plus the totals
per FMI version.  The explicit cases of both versions run in one pool of
children, then the fuzz batches of both.

The runner must stay single-threaded (it forks), and nothing above
``run_tasks`` may hold a ``with`` or ``finally`` block (see runner.py).
"""

import json
import re
import sys
from collections import Counter
from pathlib import Path

from . import cases as case_module
from . import sweep  # noqa: F401 (registers its case)
from .cases import Trial
from .cases3 import Trial3
from .fuzz import fuzz_tasks, single_sequence_tasks
from .host import Fmu, Host
from .runner import Task, run_tasks

TRIALS = {2: Trial, 3: Trial3}


def _safe(name):
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name)


def _case_task(name, function, subjects, fmus, every, work, timeout, each):
    """A child that runs the case for each of subjects (each: announced as a case of its own)."""
    def run(channel):
        for fmu in subjects:
            label = f"{fmu.label}/{function.__name__}" if each else name
            if each:
                channel.emit({"case": label})
            folder = work / "cases" / _safe(label)
            folder.mkdir(parents=True, exist_ok=True)
            host = Host(channel, fmu.version)
            try:
                function(TRIALS[fmu.version](fmu, fmus, host, folder, every))
            finally:  # in the child: what was recorded before an exception still counts
                host.flush()
    return Task(name, run, timeout * len(subjects), tuple(f"{f.label}/{function.__name__}" for f in subjects)
                if each else (), subjects[0].version)


def case_tasks(fmus, work, selection, factor):
    """One task per (case, FMU), per (case, kind), per case, or per case for each FMU it applies to, as each
    case's scope says (the FMUs of its FMI version)."""
    tasks = []
    for case_name, function, scope, when, timeout, version in case_module.CASES:
        if selection is not True and not any(s in case_name for s in selection):
            continue
        same = [f for f in fmus if f.version == version]
        if scope == "fmu":
            groups = [(f.label, [f], same) for f in same if when(f)]
        elif scope == "each":
            subjects = [f for f in same if when(f)]
            groups = [(f"FMI {version}.0 each", subjects, same)] if subjects else []
        elif scope == "kind":
            groups = []
            for kind in sorted({f.kind for f in same}):
                group = [f for f in same if f.kind == kind]
                groups.append((kind, group[:1], group))
        else:
            groups = [("all", same[:1], same)] if same else []
        for label, subjects, group in groups:
            tasks.append(_case_task(f"{label}/{case_name}", function, subjects, group, fmus, work,
                                    timeout * factor, scope == "each"))
    return tasks


def summarize(outcome, version):
    statuses = Counter(record["status"] for _, record in outcome.records if record["expect"] != "check")
    return {"name": outcome.name, "fmi": version, "exit": outcome.exit, "detail": outcome.detail,
            "last_call": outcome.last_call,
            "last_case": outcome.last_case, "pid": outcome.pid,
            "ambiguous": outcome.ambiguous, "seconds": round(outcome.seconds, 3), "cpu": round(outcome.cpu, 3),
            "calls": sum(statuses.values()), "checks": sum(1 for _, r in outcome.records if r["expect"] == "check"),
            "statuses": dict(statuses),
            "ok_calls": dict(Counter(record["call"].split("(")[0] for _, record in outcome.records
                                     if record["status"] == "OK")),
            "problems": [dict(record, case=case) for case, record in outcome.records if record["problem"]]}


def _per_version(counts):
    """{"2": total, "3": total} of (FMI version, count) pairs."""
    totals = Counter()
    for version, count in counts:
        totals[str(version)] += count
    return dict(totals)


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
    batches = []
    for version, config in sorted((job.get("fuzz") or {}).items()):
        same = [f for f in fmus if f.version == int(version)]
        batches += fuzz_tasks(same, config, factor) if same else []
    batch_outcomes = run_tasks(batches, jobs)
    # a failing batch is run again sequence by sequence, each in its own child, to name the culprit
    singles = [single for batch, outcome in zip(batches, batch_outcomes) if outcome.failed
               for single in single_sequence_tasks(batch, factor)]
    single_outcomes = run_tasks(singles, jobs)
    results = {"tasks": [summarize(o, t.fmi) for t, o in zip(tasks + batches, outcomes + batch_outcomes)],
               "reruns": [summarize(o, t.fmi) for t, o in zip(singles, single_outcomes)],
               "n_cases": _per_version((t.fmi, max(1, len(t.subcases))) for t in tasks),
               "n_batches": _per_version((b.fmi, 1) for b in batches),
               "n_sequences": _per_version((b.fmi, len(b.subcases)) for b in batches)}
    Path(results_path).write_text(json.dumps(results, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(*sys.argv[1:3]))
