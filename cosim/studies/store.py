"""The store of a sweep: a journal of finished runs and a Parquet table of them, safe against SIGKILL.

Layout of a store folder (STORE_FORMAT 2)::

    sweep.json                         what was swept and the FMUs' content hash
    results.parquet/part-NNNNNN.parquet  the records: one row per finished run, many runs per file
    journal/NNNNNN.jsonl               runs finished since the last part: one JSON record per line
    results.csv                        the same table as CSV (small stores, or on request)
    traces/<id>.csv                    a run's trace, with keep_traces (written before its record)
    .lock                              flock held by the one process that writes

A finished run is first appended to the open journal file (one ``write`` of
whole lines per batch of runs, flushed: it survives a SIGKILL of the client).
Every :data:`PART_ROWS` records, every :data:`PART_EVERY_S` seconds and when
the sweep ends, the journal's records become one Parquet part, written to a
temporary file and renamed into place (the commit), after which that journal
file is deleted.  Opening the store (under the lock) finishes whatever a kill
interrupted: records of leftover journal files whose ids no part holds become
a new part, then those files go.  A run is therefore in a part, or in a
journal, or both only between a commit and the deletion of its journal; no
reader counts it twice (ids are unique per store) and none is lost.  A torn
last line of a journal (a kill in the middle of a write) does not parse and
counts as not finished.

Every part has the same columns (a sweep that adds a parameter to a store
rewrites the older parts, each atomically, with that column empty), so
``pandas.read_parquet("DIR/results.parquet")``, ``polars.read_parquet`` and
``dask.dataframe.read_parquet`` read the folder as one table.

A folder of STORE_FORMAT 1 (``runs/<id>.json``, one file per run) is read as
it is; the first sweep into it, or :func:`convert_store`, moves its records
into a part and removes ``runs/``.
"""

import csv
import fcntl
import itertools
import json
import os
import shutil
import time
from dataclasses import MISSING, fields
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from hoverfmu.cosim.hover.results import atomic_path, write_json, write_trace
from hoverfmu.cosim.hover.scenario import Scenario
from hoverfmu.fmus.errors import InputError

STORE_FORMAT = 2
FORMATS = (1, 2)
"""Store formats this version reads (1: one JSON file per run)."""
OPTIONS = tuple(f.name for f in fields(Scenario))
DEFAULTS = {f.name: f.default for f in fields(Scenario) if f.default is not MISSING}
INPUT_COLUMNS = tuple(name for name in OPTIONS if name != "params")
METRIC_COLUMNS = ("final_z", "peak_z", "overshoot_pct", "settling_time_s", "flap_amplitude_rad", "steps",
                  "wall_time_s")
RECORD_COLUMNS = ("id", "status", "message", "failed_at_s")
AFTER_COLUMNS = ("task_time_s", "worker", "finished_at", "trace")
PARQUET_ONLY = ("fmu_hash", "scenario")
"""Columns of the Parquet table only: the FMUs' hash and the run's scenario as canonical JSON (the
exact input of its id), from which a record is rebuilt without loss."""
PART_ROWS = 10000
PART_EVERY_S = 30.0
"""A part is committed when the journal holds PART_ROWS records or is PART_EVERY_S old (and at the end)."""
CSV_MAX_RUNS = 10_000
"""results.csv is written for stores of at most this many runs (or on request)."""
TABLE_EVERY_S = 1.0
"""Least interval between two rewrites of results.csv while a sweep runs, s."""


class SweepError(InputError):
    """A bad sweep file or an unusable output folder; the message is one line."""


def _type_of(name):
    """The Arrow type of a fixed column (a scenario option: its annotation), or None for one whose type
    comes from its values (params, options of a newer version)."""
    import pyarrow as pa

    if name == "steps":
        return pa.int64()
    if name in ("failed_at_s", "task_time_s", *METRIC_COLUMNS):
        return pa.float64()
    if name in ("id", "status", "message", "worker", "finished_at", "trace", *PARQUET_ONLY):
        return pa.string()
    annotation = next((f.type for f in fields(Scenario) if f.name == name), None)
    kinds = [a for a in getattr(annotation, "__args__", (annotation,)) if a is not type(None)]
    return {float: pa.float64(), int: pa.int64(), bool: pa.bool_(), str: pa.string()}.get(kinds[0]) \
        if len(kinds) == 1 else None


def _inferred_type(values):
    import pyarrow as pa

    kinds = {type(v) for v in values if v is not None}
    if not kinds:
        return None  # no value: says nothing of the type
    if kinds == {bool}:
        return pa.bool_()
    if kinds <= {int}:
        return pa.int64()
    if kinds <= {int, float}:
        return pa.float64()
    return pa.string()


def _merged_type(a, b):
    import pyarrow as pa

    if a == b:
        return a
    if {a, b} == {pa.int64(), pa.float64()}:
        return pa.float64()
    return pa.string()


def column_order(names):
    """Table columns in their order: the record's, the inputs, params.* sorted, metrics, the rest."""
    params = sorted(n for n in names if n.startswith("params."))
    known = (*RECORD_COLUMNS, *INPUT_COLUMNS, *params, *METRIC_COLUMNS, *AFTER_COLUMNS, *PARQUET_ONLY)
    extra = sorted(set(names) - set(known))  # inputs of a newer version's records
    return [n for n in known if n in names] + extra


# --- records and table rows ------------------------------------------------------------

def make_record(identity, options, outcome, fmu_hash, trace=None):
    """The record of one finished run: ``options`` its canonical scenario, ``outcome`` what the worker returned."""
    summary = outcome["summary"]
    return {"id": identity, "status": summary["status"], "message": summary.get("message") or "",
            "failed_at_s": summary.get("failed_at_s"), "scenario": options,
            "summary": {name: summary.get(name) for name in METRIC_COLUMNS},
            "task_time_s": outcome.get("task_time_s"), "worker": outcome.get("worker"),
            "finished_at": datetime.now(timezone.utc).isoformat(timespec="seconds"),
            "fmu_hash": fmu_hash, "trace": trace}


def option(record, name):
    """An option of a record's scenario; an option its version left out (at its default) is the default."""
    return record["scenario"].get(name, DEFAULTS.get(name))


def table_row(record):
    """The flat table row of a record (Parquet columns; CSV leaves out PARQUET_ONLY)."""
    scenario = record["scenario"]
    row = {name: record.get(name) for name in (*RECORD_COLUMNS, *AFTER_COLUMNS, "fmu_hash")}
    row.update({name: option(record, name) for name in INPUT_COLUMNS})
    row.update({name: value for name, value in scenario.items() if name not in OPTIONS})
    row.update({f"params.{k}": v for k, v in scenario.get("params", {}).items()})
    row.update({name: record["summary"].get(name) for name in METRIC_COLUMNS})
    row["scenario"] = json.dumps(scenario, sort_keys=True, separators=(",", ":"))
    return row


def record_of_row(row):
    """The record a table row was made from (inverse of :func:`table_row`)."""
    return {"id": row["id"], "status": row["status"], "message": row["message"] or "",
            "failed_at_s": row["failed_at_s"], "scenario": json.loads(row["scenario"]),
            "summary": {name: row.get(name) for name in METRIC_COLUMNS},
            "task_time_s": row.get("task_time_s"), "worker": row.get("worker"),
            "finished_at": row.get("finished_at"), "fmu_hash": row.get("fmu_hash"), "trace": row.get("trace")}


def _is_record(record, identity=None):
    return (isinstance(record, dict) and isinstance(record.get("id"), str) and "status" in record
            and isinstance(record.get("scenario"), dict) and isinstance(record.get("summary"), dict)
            and (identity is None or record["id"] == identity))


# --- reading a store (no lock needed) ---------------------------------------------------------

def _parts(out):
    folder = Path(out) / "results.parquet"
    return sorted(folder.glob("part-*.parquet")) if folder.is_dir() else []


def _journals(out):
    folder = Path(out) / "journal"
    return sorted(folder.glob("*.jsonl")) if folder.is_dir() else []


def _journal_records(path):
    """The whole records of a journal file; a torn last line (a kill mid-write) is skipped."""
    try:
        text = path.read_text()
    except OSError:
        return
    for line in text.split("\n")[:-1]:  # after the last newline: nothing, or a torn line
        try:
            record = json.loads(line)
        except ValueError:
            continue
        if _is_record(record):
            yield record


def _legacy_records(out):
    """Records of a STORE_FORMAT 1 folder (runs/<id>.json); an unreadable file counts as not finished."""
    folder = Path(out) / "runs"
    for path in sorted(folder.glob("*.json")) if folder.is_dir() else ():
        try:
            record = json.loads(path.read_text())
        except (OSError, ValueError):
            continue
        if _is_record(record, path.stem):
            yield record


def _is_in(column, ids):
    import pyarrow as pa
    import pyarrow.compute as pc

    return pc.is_in(column, value_set=pa.array(sorted(ids), type=pa.string()))


def _read_part(path, columns=None):
    import pyarrow.parquet as pq

    return pq.read_table(path, columns=columns)


def _loose_records(out, known=()):
    """{id: record} of the journals and old run files, ids in ``known`` left out."""
    found = {}
    for record in (*(r for path in _journals(out) for r in _journal_records(path)), *_legacy_records(out)):
        if record["id"] not in known:
            found.setdefault(record["id"], record)
    return found


def finished(out):
    """{id: status} of every finished run in the store at ``out`` (parts, journals, old run files).

    Safe while a sweep writes: the journals are read before the parts, so a commit in between
    shows its runs twice (counted once), never not at all.
    """
    loose = _loose_records(out)
    found = {}
    for path in _parts(out):
        table = _read_part(path, ["id", "status"])
        for identity, status in zip(table.column("id").to_pylist(), table.column("status").to_pylist()):
            found.setdefault(identity, status)
    for identity, record in loose.items():
        found.setdefault(identity, record["status"])
    return found


def read_records(out, ids=None):
    """The records of the store at ``out``, each once: the parts' (in commit order), then the journals'.

    ``ids`` (a set) keeps only those.  Each record is a dict as :func:`make_record` makes it.
    Safe while a sweep writes (as :func:`finished`).
    """
    loose, seen = _loose_records(out), set()
    for path in _parts(out):
        table = _read_part(path)
        if ids is not None:
            table = table.filter(_is_in(table.column("id"), ids))
        for row in table.to_pylist():
            if row["id"] not in seen and (ids is None or row["id"] in ids):
                seen.add(row["id"])
                yield record_of_row(row)
    for identity, record in loose.items():
        if identity not in seen and (ids is None or identity in ids):
            yield record


def failures(out, ids, limit):
    """[(id, status, message)] of at most ``limit`` runs among ``ids`` (a set) whose status is not ok."""
    import pyarrow.compute as pc

    found, seen = [], set()
    loose = _loose_records(out)
    tables = (_read_part(path, ["id", "status", "message"]) for path in _parts(out))
    rows = (row for table in tables for row in table.filter(pc.not_equal(table.column("status"), "ok")).to_pylist())
    for row in itertools.chain(rows, loose.values()):
        if len(found) >= limit:
            break
        if row["id"] in ids and row["id"] not in seen and row["status"] != "ok":
            seen.add(row["id"])
            found.append((row["id"], row["status"], row["message"] or ""))
    return found


def read_manifest(out):
    """sweep.json of a store, or None if there is none; SweepError if it cannot be read."""
    path = Path(out) / "sweep.json"
    if not path.is_file():
        return None
    try:
        manifest = json.loads(path.read_text())
    except (OSError, ValueError):
        raise SweepError(f"cannot read {path}; choose a new folder") from None
    if not isinstance(manifest, dict):
        raise SweepError(f"{path} is not a sweep manifest; choose a new folder")
    return manifest


# --- writing: the store of one sweep ---------------------------------------------------------

class ResultStore:
    """The output folder of a sweep, open for writing by one process (layout in the module docstring).

    Use :meth:`check` before touching anything (it only reads), then :meth:`open`;
    :meth:`add` stores finished runs, :meth:`close` commits them and releases the lock.
    ``csv``: write results.csv (None: when the store holds at most CSV_MAX_RUNS runs).
    """

    def __init__(self, out, csv=None):
        self.out = Path(out)
        self.table_dir = self.out / "results.parquet"
        self.journal_dir = self.out / "journal"
        self.traces_dir = self.out / "traces"
        self.csv = csv
        self.statuses = {}  # id -> status of every finished run
        self._lock = None
        self._schema = None
        self._pending = []  # table rows of the open journal, not yet in a part
        self._journal = None
        self._journal_opened = 0.0
        self._sequence = 0
        self._csv_written = 0.0
        self._csv_cost = 0.0
        self._order = ()

    # --- opening ---
    def check(self, fmu_hash):
        """Raise :class:`SweepError` if the folder cannot take this sweep's runs; writes nothing."""
        if self.out.exists() and not self.out.is_dir():
            raise SweepError(f"--out {self.out} is a file, not a folder")
        if not self.out.is_dir():
            return
        manifest = read_manifest(self.out)
        if manifest is None:
            foreign = sorted({p.name for p in self.out.iterdir()} - {".lock", "runs", "traces", "journal",
                                                                    "results.parquet"})
            if foreign:
                raise SweepError(f"--out {self.out} is not empty and holds no sweep (no sweep.json); "
                                 "choose a new folder")
            return
        if manifest.get("format", 1) not in FORMATS:
            raise SweepError(f"{self.out} is a store of format {manifest.get('format')!r}, which this version "
                             f"of hoverfmu does not know (it reads {', '.join(map(str, FORMATS))})")
        stored = manifest.get("fmu_hash")
        if stored != fmu_hash:
            raise SweepError(f"{self.out} holds runs made with other FMUs ({stored}, now {fmu_hash}); "
                             "choose a new folder, or --fmu-dir with the FMUs it was made with")

    def open(self, fmu_hash, manifest):
        """Take the lock, finish what a kill interrupted, load the finished runs' ids, write sweep.json."""
        self.check(fmu_hash)
        self.out.mkdir(parents=True, exist_ok=True)
        self._take_lock()
        for folder in (self.out, self.table_dir, self.journal_dir, self.traces_dir, self.out / "runs"):
            for stale in folder.glob(".*.part") if folder.is_dir() else ():
                stale.unlink(missing_ok=True)
        self._schema = self._stored_schema()
        self.statuses = finished_in_parts = {}
        for path in _parts(self.out):
            table = _read_part(path, ["id", "status"])
            for identity, status in zip(table.column("id").to_pylist(), table.column("status").to_pylist()):
                finished_in_parts.setdefault(identity, status)
        self._sequence = max((int(p.stem.split("-")[1]) for p in _parts(self.out)), default=0)
        self._sequence = max([self._sequence, *(int(p.stem) for p in _journals(self.out) if p.stem.isdigit())])
        loose = list(_loose_records(self.out, finished_in_parts).values())
        rows = [table_row(r) for r in loose]
        if rows:
            self._commit(rows)
        for path in _journals(self.out):  # every record in them is in a part now
            path.unlink()
        if (self.out / "runs").is_dir():
            shutil.rmtree(self.out / "runs")
        for record in loose:
            self.statuses[record["id"]] = record["status"]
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

    # --- the table's columns ---
    def _stored_schema(self):
        import pyarrow as pa
        import pyarrow.parquet as pq

        types = {}
        for path in _parts(self.out):
            for field in pq.read_schema(path):
                types[field.name] = _merged_type(types[field.name], field.type) if field.name in types else field.type
        return pa.schema([(n, types[n]) for n in column_order(types)]) if types else None

    def _extend_schema(self, rows):
        """Make the table's schema cover ``rows`` (new columns, a type they need); rewrite older parts if it changed."""
        import pyarrow as pa

        types = {f.name: f.type for f in self._schema} if self._schema is not None else {}
        for name in {name for row in rows for name in row}:
            found = _type_of(name) or _inferred_type([row.get(name) for row in rows])
            if name not in types:
                types[name] = found or pa.string()
            elif found is not None:
                types[name] = _merged_type(types[name], found)
        schema = pa.schema([(n, types[n]) for n in column_order(types)])
        if schema != self._schema:
            for path in _parts(self.out):
                self._conform(path, schema)
            self._schema = schema

    def _conform(self, path, schema):
        import pyarrow as pa
        import pyarrow.parquet as pq

        table = _read_part(path)
        if table.schema == schema:
            return
        columns = [table.column(f.name).cast(f.type) if f.name in table.column_names else pa.nulls(len(table), f.type)
                   for f in schema]
        with atomic_path(path) as tmp:
            pq.write_table(pa.Table.from_arrays(columns, schema=schema), tmp)

    def _commit(self, rows):
        """Write ``rows`` as the next part (atomically): from then on they are the record."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        self._extend_schema(rows)
        columns = []
        for field in self._schema:
            values = [row.get(field.name) for row in rows]
            if field.type == pa.string():  # a column of mixed types is text: a value not a str as JSON
                values = [v if v is None or isinstance(v, str) else json.dumps(v) for v in values]
            columns.append(pa.array(values, type=field.type))
        table = pa.Table.from_arrays(columns, schema=self._schema)
        self._sequence += 1
        with atomic_path(self.table_dir / f"part-{self._sequence:06d}.parquet") as tmp:
            pq.write_table(table, tmp)

    # --- adding runs ---
    def add(self, records):
        """Store finished runs (records of :func:`make_record`): one journal write, flushed."""
        if not records:
            return
        if self._journal is None:
            self.journal_dir.mkdir(exist_ok=True)
            self._journal = open(self.journal_dir / f"{self._sequence + 1:06d}.jsonl", "a")
            self._journal_opened = time.monotonic()
        # pending before the journal: a SIGINT between the two must not leave a record in the journal that
        # the commit (which deletes the journal) leaves out
        self._pending.extend([table_row(record) for record in records])
        self.statuses.update((record["id"], record["status"]) for record in records)
        self._journal.write("".join(json.dumps(r, separators=(",", ":")) + "\n" for r in records))
        self._journal.flush()  # in the kernel now: a SIGKILL of this process keeps it
        if len(self._pending) >= PART_ROWS or time.monotonic() - self._journal_opened >= PART_EVERY_S:
            self.commit()

    def write_trace(self, identity, trace):
        """Write a run's trace (before its record); return its path relative to the store."""
        name = f"traces/{identity}.csv"
        write_trace(self.out / name, *trace)
        return name

    def commit(self):
        """Move the journal's records into a part, then delete the journal file."""
        if self._journal is None:
            return
        self._journal.close()
        path, self._journal = Path(self._journal.name), None
        if self._pending:
            self._commit(self._pending)
            self._pending = []
        path.unlink()

    # --- results.csv ---
    def writes_csv(self):
        return self.csv if self.csv is not None else len(self.statuses) <= CSV_MAX_RUNS

    def write_csv(self, order=(), force=False):
        """Rewrite results.csv atomically (runs in the order of the ids ``order``, then the others);
        unless ``force``, only if the last rewrite is old enough (at least 20 times its cost ago).
        A store too large for it (and no csv=True) has none: a stale one is removed."""
        path = self.out / "results.csv"
        if not self.writes_csv():
            path.unlink(missing_ok=True)
            return
        now = time.monotonic()
        if not force and now - self._csv_written < max(TABLE_EVERY_S, 20 * self._csv_cost):
            return
        write_csv(path, self._rows_in_order(order))
        self._csv_cost = time.monotonic() - now
        self._csv_written = time.monotonic()

    def _rows_in_order(self, order):
        rows = {}
        for path in _parts(self.out):
            for row in _read_part(path).to_pylist():
                rows.setdefault(row["id"], row)
        for row in self._pending:
            rows.setdefault(row["id"], row)
        listed = [rows[i] for i in order if i in rows]
        chosen = set(order)
        return listed + [rows[i] for i in sorted(rows) if i not in chosen]

    def close(self):
        """Commit what the journal holds and release the lock."""
        try:
            self.commit()
        finally:
            if self._lock is not None:
                self._lock.close()  # closing the descriptor releases the flock
                self._lock = None


def write_csv(path, rows):
    """results.csv of table rows: the Parquet columns without PARQUET_ONLY; floats in full precision."""
    names = {name for row in rows for name in row if name not in PARQUET_ONLY}
    columns = [c for c in column_order(names) if c not in PARQUET_ONLY]
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(columns)
        for row in rows:
            writer.writerow(["" if row.get(c) is None else row[c] for c in columns])


def convert_store(out, write_table_csv=None):
    """Bring a store to STORE_FORMAT 2 without running anything: old run files and journals into a part.

    Returns the number of runs in the store.  SweepError if ``out`` is not a store or another
    process writes into it.
    """
    manifest = read_manifest(out)
    if manifest is None:
        raise SweepError(f"{out} is not a sweep store (no sweep.json)")
    store = ResultStore(out, csv=write_table_csv)
    store.open(manifest.get("fmu_hash"), {k: v for k, v in manifest.items() if k not in ("format", "fmu_hash")})
    try:
        store.write_csv(force=True)
    finally:
        store.close()
    return len(store.statuses)


def id_array(ids):
    """16-hex-digit run ids as a numpy uint64 array (compact membership tests over 10^6 runs)."""
    return np.fromiter((int(i, 16) for i in ids), dtype=np.uint64)
