"""Sweeps: a grid of scenarios run as Dask tasks into a store that a killed sweep resumes from.

A sweep file has a ``[base]`` table (any option of a scenario file, with its
``[base.params]``) and a ``[grid]`` table of lists (``[grid.params]`` for FMU
parameters); the runs are the Cartesian product of the grid lists, the last
key varying fastest, each over the base.

Every run is identified by a hash of its fully expanded scenario (numbers as
floats, params sorted), so duplicate grid points collapse into one run and a
rerun recognises what is finished.  The store under the output folder:

``runs/<id>.json``
    one finished run (inputs, summary metrics, status, message, the time a diverged
    run stopped, times), written to a temporary file and renamed into place: it
    exists whole or not at all.
    These files are the record.
``traces/<id>.csv``
    the run's trace, with ``keep_traces`` (written before its run file).
``results.csv``
    the table, one row per finished run; rebuilt atomically from the records,
    at most about once a second while the sweep runs and at its end, and from
    the run files when a sweep starts.
``sweep.json``
    what was swept and the content hash of the FMUs used.  A folder made with
    other FMUs is refused, so a table never mixes two model versions.
``.lock``
    held with ``flock`` while a sweep writes; the kernel drops it when the
    process dies, even by SIGKILL.

A sweep killed at any moment (Ctrl-C or SIGKILL) therefore loses no finished
run and leaves no partial file under a final name; leftover temporary
``.*.part`` files are removed when the next sweep takes the lock.
"""

import csv
import fcntl
import hashlib
import itertools
import json
import os
import sys
import time
import uuid
from dataclasses import dataclass, fields
from datetime import datetime, timezone
from pathlib import Path

from hoverfmu.cosim.hover.results import atomic_path, write_json, write_trace
from hoverfmu.cosim.hover.scenario import Scenario, ScenarioError, read_toml

OPTIONS = tuple(f.name for f in fields(Scenario))
FLOAT_OPTIONS = ("w0", "t_end", "step", "delay", "noise_var")  # native stays a bool
INPUT_COLUMNS = tuple(name for name in OPTIONS if name != "params")
METRIC_COLUMNS = ("final_z", "peak_z", "overshoot_pct", "settling_time_s", "flap_amplitude_rad", "steps",
                  "wall_time_s")
TABLE_EVERY_S = 1.0
"""Least interval between two rewrites of results.csv while a sweep runs, s."""
STORE_FORMAT = 1


class SweepError(ValueError):
    """A bad sweep file or an unusable output folder; the message is one line."""


# --- the sweep file -------------------------------------------------------------

@dataclass(frozen=True)
class Sweep:
    """A parsed sweep: its tables, and the unique runs in grid order as (id, Scenario)."""

    path: str
    base: dict
    grid: dict
    grid_points: int
    runs: tuple

    def axes(self):
        """Column names of the grid's axes (``params.NAME`` for an FMU parameter)."""
        return [name for name, _ in _axes(self.grid)]


def load_sweep(path, base_overrides=None):
    """Read and fully validate a sweep file; raise :class:`SweepError` (one line) if it is bad.

    Every grid point is built as a :class:`Scenario`, so an invalid value
    anywhere in the grid is reported before anything runs.  ``base_overrides``
    (command-line options, e.g. {"native": True}) replace the [base] values.
    """
    table = _read_toml(path)
    unknown = sorted(set(table) - {"base", "grid"})
    if unknown:
        raise SweepError(f"unknown table(s) in {path}: {', '.join(unknown)}; a sweep file has [base] and [grid]")
    base, grid = table.get("base", {}), table.get("grid")
    if not isinstance(base, dict):
        raise SweepError(f"[base] in {path} must be a table")
    base = {**base, **(base_overrides or {})}
    _check_names(path, "base", base)
    _check_grid(path, grid)
    runs, seen, count = [], set(), 0
    for count, point in enumerate(itertools.product(*(values for _, values in _axes(grid))), 1):
        scenario = _scenario(path, base, grid, point, count)
        identity = run_id(scenario)
        if identity not in seen:
            seen.add(identity)
            runs.append((identity, scenario))
    return Sweep(str(path), base, grid, count, tuple(runs))


def _read_toml(path):
    return read_toml(path, "sweep", SweepError)


def _check_names(path, table, options):
    unknown = sorted(set(options) - set(OPTIONS))
    if unknown:
        raise SweepError(f"unknown option(s) in [{table}] of {path}: {', '.join(unknown)}")
    if "params" in options and not isinstance(options["params"], dict):
        raise SweepError(f"[{table}.params] in {path} must be a table of NAME = VALUE")


def _check_grid(path, grid):
    if grid is None:
        raise SweepError(f"{path} has no [grid] table")
    if not isinstance(grid, dict):
        raise SweepError(f"[grid] in {path} must be a table")
    _check_names(path, "grid", grid)
    axes = _axes(grid)
    if not axes:
        raise SweepError(f"[grid] in {path} is empty; give at least one list of values")
    for name, values in axes:
        if not isinstance(values, list):
            raise SweepError(f"grid value {name} in {path} must be a list, got {values!r}")
        if not values:
            raise SweepError(f"grid value {name} in {path} is an empty list")


def _axes(grid):
    """[(column name, values)] of a grid table, in file order."""
    axes = [(name, values) for name, values in grid.items() if name != "params"]
    return axes + [(f"params.{name}", values) for name, values in grid.get("params", {}).items()]


def _scenario(path, base, grid, point, number):
    options = {**base, "params": dict(base.get("params", {}))}
    for (name, _), value in zip(_axes(grid), point):
        if name.startswith("params."):
            options["params"][name[len("params."):]] = value
        else:
            options[name] = value
    try:
        return Scenario(**options)
    except (ScenarioError, TypeError) as error:
        values = ", ".join(f"{name} = {value!r}" for (name, _), value in zip(_axes(grid), point))
        raise SweepError(f"grid point {number} of {path} ({values}): {error}") from None


# --- run identity ------------------------------------------------------------------

def canonical(scenario):
    """The scenario as a dict with one spelling per run: numbers as floats, params sorted."""
    options = scenario.to_dict()
    for name in FLOAT_OPTIONS:
        options[name] = float(options[name])
    options["params"] = {name: _canonical_value(value) for name, value in sorted(options["params"].items())}
    return options


def _canonical_value(value):
    return float(value) if isinstance(value, int) and not isinstance(value, bool) else value


def run_id(scenario):
    """16 hex digits naming a run: a hash of :func:`canonical`, stable across processes and versions of Python."""
    text = json.dumps(canonical(scenario), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(f"hoverfmu-run:{text}".encode()).hexdigest()[:16]


# --- one run on a worker -------------------------------------------------------------

def failed_summary(message):
    """The summary of a run that raised: no metrics, status 'failed' and the one-line message."""
    summary = {name: None for name in METRIC_COLUMNS}
    summary.update(failed_at_s=None, status="failed", message=" ".join(str(message).split()))
    return summary


def error_line(error):
    return f"{type(error).__name__}: {' '.join(str(error).split())}"


def run_task(options, fmu_hash, keep_trace):
    """Co-simulate one scenario (its :func:`canonical` dict) on a Dask worker.

    Never raises for a failing run: an exception becomes a 'failed' summary with
    its message, so one bad run cannot stop a sweep.  Returns the summary, the
    task's wall time (s, including loading the FMUs), the worker's address and,
    with ``keep_trace``, (columns, data) of the trace.
    """
    from hoverfmu.cosim.hover.api import run
    from hoverfmu.cosim.studies.dask_runner import worker_fmu_dir

    started = time.perf_counter()
    trace, worker = None, None
    try:
        from distributed import get_worker

        worker = get_worker().address
        scenario = Scenario(**options)
        result, summary = run(scenario, worker_fmu_dir(fmu_hash, scenario.native))
        if keep_trace:
            trace = (list(result.columns), result.data)
    except Exception as error:
        summary = failed_summary(error_line(error))
    return {"summary": summary, "task_time_s": time.perf_counter() - started, "worker": worker, "trace": trace}


# --- the store -----------------------------------------------------------------------

class ResultStore:
    """The output folder of a sweep (layout in the module docstring).

    Use :meth:`check` before touching anything (it only reads), then
    :meth:`open`; :meth:`close` releases the lock.
    """

    def __init__(self, out):
        self.out = Path(out)
        self.runs_dir = self.out / "runs"
        self.traces_dir = self.out / "traces"
        self.records = {}
        self._lock = None
        self._table_written = 0.0
        self._table_cost = 0.0

    def check(self, fmu_hash):
        """Raise :class:`SweepError` if the folder cannot take this sweep's runs; writes nothing."""
        if self.out.exists() and not self.out.is_dir():
            raise SweepError(f"--out {self.out} is a file, not a folder")
        if not self.out.is_dir():
            return
        manifest = self.out / "sweep.json"
        if not manifest.is_file():
            foreign = sorted({p.name for p in self.out.iterdir()} - {".lock", "runs", "traces"})
            if foreign:
                raise SweepError(f"--out {self.out} is not empty and holds no sweep (no sweep.json); "
                                 "choose a new folder")
            return
        try:
            stored = json.loads(manifest.read_text())["fmu_hash"]
        except (OSError, ValueError, KeyError, TypeError):
            raise SweepError(f"cannot read {manifest}; choose a new folder") from None
        if stored != fmu_hash:
            raise SweepError(f"{self.out} holds runs made with other FMUs ({stored}, now {fmu_hash}); "
                             "choose a new folder, or --fmu-dir with the FMUs it was made with")

    def open(self, fmu_hash, manifest):
        """Take the lock, remove stale temporary files, load finished runs, write sweep.json."""
        self.check(fmu_hash)
        self.runs_dir.mkdir(parents=True, exist_ok=True)
        self._take_lock()
        for folder in (self.out, self.runs_dir, self.traces_dir):
            for stale in folder.glob(".*.part") if folder.is_dir() else ():
                stale.unlink(missing_ok=True)
        self.records = dict(self._load_records())
        write_json(self.out / "sweep.json", {"format": STORE_FORMAT, "fmu_hash": fmu_hash, **manifest})

    def _take_lock(self):
        handle = open(self.out / ".lock", "a+")
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.seek(0)
            holder = handle.read().strip() or "?"
            handle.close()
            raise SweepError(f"another sweep (pid {holder}) is writing into {self.out}") from None
        handle.seek(0)
        handle.truncate()
        handle.write(f"{os.getpid()}\n")
        handle.flush()
        self._lock = handle

    def _load_records(self):
        """(id, record) of every readable run file; an unreadable one counts as not finished."""
        for path in sorted(self.runs_dir.glob("*.json")):
            try:
                record = json.loads(path.read_text())
            except (OSError, ValueError):
                continue
            if isinstance(record, dict) and record.get("id") == path.stem and "status" in record:
                yield path.stem, record

    def record(self, identity, scenario, outcome, fmu_hash):
        """Store one finished run: its trace first (if any), then its run file."""
        trace_name = None
        if outcome.get("trace") is not None:
            trace_name = f"traces/{identity}.csv"
            write_trace(self.out / trace_name, *outcome["trace"])
        summary = outcome["summary"]
        record = {"id": identity, "status": summary["status"], "message": summary.get("message") or "",
                  "failed_at_s": summary.get("failed_at_s"), "scenario": canonical(scenario),
                  "summary": {name: summary.get(name) for name in METRIC_COLUMNS},
                  "task_time_s": outcome.get("task_time_s"), "worker": outcome.get("worker"),
                  "finished_at": datetime.now(timezone.utc).isoformat(timespec="seconds"),
                  "fmu_hash": fmu_hash, "trace": trace_name}
        write_json(self.runs_dir / f"{identity}.json", record)
        self.records[identity] = record
        return record

    def ordered(self, order):
        """Records in the order of the ids ``order``, then any others (earlier grids) by id."""
        known = [self.records[i] for i in order if i in self.records]
        listed = set(order)
        return known + [self.records[i] for i in sorted(self.records) if i not in listed]

    def write_table(self, order, force=False):
        """Rewrite results.csv atomically; unless ``force``, only if the last rewrite is old enough.

        The interval grows with the cost of a rewrite (at least 20 times it), so
        the table of a very large sweep costs at most ~5 % of the client's time.
        """
        now = time.monotonic()
        if not force and now - self._table_written < max(TABLE_EVERY_S, 20 * self._table_cost):
            return
        records = self.ordered(order)
        params = sorted({name for r in records for name in r["scenario"]["params"]})
        columns = (["id", "status", "message", "failed_at_s", *INPUT_COLUMNS, *(f"params.{p}" for p in params),
                    *METRIC_COLUMNS, "task_time_s", "worker", "finished_at", "trace"])
        with atomic_path(self.out / "results.csv") as tmp, open(tmp, "w", newline="") as handle:
            writer = csv.writer(handle)
            writer.writerow(columns)
            for r in records:
                row = {**{k: r.get(k) for k in ("id", "status", "message", "failed_at_s", "task_time_s", "worker",
                                                "finished_at", "trace")},  # .get: runs of older versions
                       **{k: r["scenario"].get(k) for k in INPUT_COLUMNS},  # .get: runs of older versions
                       **{f"params.{k}": v for k, v in r["scenario"]["params"].items()}, **r["summary"]}
                writer.writerow(["" if row.get(c) is None else row[c] for c in columns])
        self._table_cost = time.monotonic() - now
        self._table_written = time.monotonic()

    def close(self):
        if self._lock is not None:
            self._lock.close()  # closing the descriptor releases the flock
            self._lock = None


# --- running a sweep ---------------------------------------------------------------------

@dataclass
class SweepReport:
    """How a sweep went: runs in the sweep, already finished before, run now, outcomes, records."""

    total: int
    skipped: int
    ran: int
    counts: dict
    wall_time_s: float
    records: list

    @property
    def failed(self):
        return sum(n for status, n in self.counts.items() if status != "ok")


def manifest_of(sweep):
    return {"sweep_file": sweep.path, "base": sweep.base, "grid": sweep.grid, "grid_points": sweep.grid_points,
            "runs": len(sweep.runs)}


def unique_runs(scenarios):
    """((id, Scenario), ...) of ``scenarios`` in their order, each run once (duplicates share an id)."""
    return tuple(dict((run_id(s), s) for s in scenarios).items())


def execute_sweep(sweep, out, client, fmu_hash, keep_traces=False, progress=False, task=run_task):
    """Run the unfinished runs of ``sweep`` on ``client`` into the store at ``out``.

    ``fmu_hash`` names FMUs already shipped to the cluster
    (:func:`hoverfmu.cosim.studies.dask_runner.ship_fmus`).  Each run is one task; a task whose
    worker dies is rescheduled by Dask (``distributed.scheduler.allowed-failures``,
    3 by default) and recorded as failed only after that.  ``task`` is the
    function run on the worker (:func:`run_task`; replaceable for
    instrumentation).  Ctrl-C cancels the outstanding tasks and keeps every
    finished run.
    """
    return execute_runs(sweep.runs, out, client, fmu_hash, manifest_of(sweep), keep_traces, progress, task)


def execute_runs(runs, out, client, fmu_hash, manifest, keep_traces=False, progress=False, task=run_task):
    """Run the unfinished ones of ``runs`` ((id, Scenario) pairs, e.g. :func:`unique_runs`) into the store at ``out``.

    The engine under :func:`execute_sweep`, for callers whose runs come from
    code rather than a sweep file (``hoverfmu reproduce``).  ``manifest`` is
    what ``sweep.json`` records about them besides the FMU hash (a dict).
    Same store, resumption and failure handling as :func:`execute_sweep`; the
    returned report's records are in the order of ``runs``.
    """
    started = time.perf_counter()
    store = ResultStore(out)
    store.open(fmu_hash, manifest)
    order = [identity for identity, _ in runs]
    try:
        pending = [(i, s) for i, s in runs if i not in store.records]
        skipped = len(runs) - len(pending)
        store.write_table(order, force=True)
        _run_pending(client, store, pending, order, fmu_hash, keep_traces, task,
                     _progress_bar(len(runs), skipped, progress))
    finally:
        store.write_table(order, force=True)
        store.close()
    records = [store.records[i] for i in order if i in store.records]
    counts = {}
    for record in records:
        counts[record["status"]] = counts.get(record["status"], 0) + 1
    return SweepReport(len(runs), skipped, len(pending), counts, time.perf_counter() - started, records)


def _run_pending(client, store, pending, order, fmu_hash, keep_traces, task, bar):
    from distributed import as_completed

    token = uuid.uuid4().hex[:8]  # fresh task keys: a rerun on the same cluster must really run
    scenarios = dict(pending)
    futures = {client.submit(task, canonical(scenario), fmu_hash, keep_traces, key=f"hoverfmu-run-{i}-{token}"): i
               for i, scenario in pending}
    counts = {}
    try:
        for future in as_completed(list(futures)):
            identity = futures.pop(future)
            record = store.record(identity, scenarios[identity], _outcome(future), fmu_hash)
            future.release()
            counts[record["status"]] = counts.get(record["status"], 0) + 1
            bar.set_postfix_str(", ".join(f"{s} {n}" for s, n in sorted(counts.items())), refresh=False)
            bar.update(1)
            store.write_table(order)
    finally:
        bar.close()
        if futures:
            client.cancel(list(futures))


def _outcome(future):
    """The task's result; a task that raised or whose worker kept dying becomes a failed run.

    A cancelled or lost task (the cluster went away) raises instead: that run
    is not finished, and a rerun does it.
    """
    if future.status == "error":
        error = future.exception()
        if type(error).__name__ == "KilledWorker":
            message = f"its worker died each time it ran the task ({' '.join(str(error).split())})"
        else:
            message = error_line(error)
        return {"summary": failed_summary(message)}
    return future.result()


def _progress_bar(total, done, enabled):
    from tqdm import tqdm

    return tqdm(total=total, initial=done, unit="run", dynamic_ncols=True,
                disable=not (enabled and sys.stderr.isatty()))


# --- the final summary ---------------------------------------------------------------------

SUMMARY_ROWS = 40


def summary_lines(report, sweep, out):
    """A plain-text table of the runs (the first SUMMARY_ROWS) and the counts."""
    axes = sweep.axes()
    header = ["id", *axes, "status", "final_z", "overshoot_%", "settling_s", "task_s"]
    rows = [[r["id"][:8], *(_axis_value(r, a) for a in axes), r["status"], _g(r["summary"]["final_z"]),
             _g(r["summary"]["overshoot_pct"]), _g(r["summary"]["settling_time_s"]), _g(r["task_time_s"], 3)]
            for r in report.records[:SUMMARY_ROWS]]
    widths = [max(len(str(x)) for x in column) for column in zip(header, *rows)]
    lines = ["  ".join(str(x).rjust(w) for x, w in zip(row, widths)) for row in [header, *rows]]
    if len(report.records) > SUMMARY_ROWS:
        lines.append(f"... {len(report.records) - SUMMARY_ROWS} more rows in {Path(out) / 'results.csv'}")
    for record in [r for r in report.records if r["status"] != "ok"][:10]:
        lines.append(f"{record['id'][:8]} {record['status']}: {record['message']}")
    counts = ", ".join(f"{n} {s}" for s, n in sorted(report.counts.items()))
    lines.append(f"{report.total} runs ({sweep.grid_points} grid points): {counts}; {report.skipped} were "
                 f"already done, {report.ran} ran now in {report.wall_time_s:.1f} s -> {Path(out) / 'results.csv'}")
    return lines


def _axis_value(record, axis):
    if axis.startswith("params."):
        return record["scenario"]["params"].get(axis[len("params."):], "")
    return record["scenario"][axis]


def _g(value, digits=4):
    return "" if value is None else f"{value:.{digits}g}"
