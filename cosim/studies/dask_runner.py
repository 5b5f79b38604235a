"""Many co-simulations on Dask distributed: the cluster, and how the FMUs reach its workers.

By default a ``LocalCluster`` of worker *processes* with one thread each: a
run is FMU model code in Python that holds the GIL, so threads in one process
would not run in parallel.  With a scheduler address, an existing cluster.

The FMUs are not expected on the workers.  Their bytes travel once, inside a
worker plugin registered under a name made of their content hash; each worker
writes them into its own local directory when the plugin is set up, which
Dask repeats for every worker that joins or restarts later (a worker killed
mid-sweep comes back with its FMUs).  A remote worker therefore needs only
hoverfmu and its dependencies installed, with the same Python minor version as
the machine that built the FMUs (pythonfmu runs the models in the worker's own
interpreter).
"""

import hashlib
import itertools
import logging
import os
import platform
import shutil
import statistics
import sys
import tempfile
import time
import uuid
from collections import deque, namedtuple
from contextlib import contextmanager
from pathlib import Path

from distributed import Client, LocalCluster, get_worker
from distributed.diagnostics.plugin import WorkerPlugin

from hoverfmu.cosim.hover.fmu_store import fmu_paths
from hoverfmu.cosim.studies.errors import ClusterError
from hoverfmu.fmus.kinds import FmuKind

CONNECT_TIMEOUT_S = 20
"""How long to wait for a scheduler at --scheduler, and for its first worker, s."""


def default_workers():
    """Worker processes for a LocalCluster: one per core this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


@contextmanager
def open_client(workers=None, scheduler=None):
    """A Dask client: on a new LocalCluster of ``workers`` processes, or on ``scheduler``.

    Closes the client (and the LocalCluster it started) on exit, also on
    Ctrl-C.  An unreachable scheduler raises :class:`ClusterError`.
    """
    if scheduler is not None:
        try:
            client = Client(scheduler, timeout=CONNECT_TIMEOUT_S)
        except (OSError, TimeoutError, ValueError) as error:
            raise ClusterError(f"cannot connect to the Dask scheduler at {scheduler}: "
                               f"{' '.join(str(error).split()) or type(error).__name__}") from None
        try:
            _wait_for_a_worker(client, scheduler)
            yield client
        finally:
            _close_quietly(client)
        return
    # the dashboard on a free port of loopback: None does not turn it off, and a second cluster on the
    # machine would find 8787 taken (a warning on every start).  Logs below CRITICAL are silenced: as the
    # cluster closes, a worker's heartbeat can meet the scheduler's closed stream and log an ERROR with a
    # traceback after a sweep that went well (dask/distributed#7105); what fails in a run is in its record
    cluster = LocalCluster(n_workers=workers or default_workers(), threads_per_worker=1, processes=True,
                           dashboard_address="127.0.0.1:0", silence_logs=logging.CRITICAL)
    try:
        with Client(cluster) as client:
            yield client
    finally:
        cluster.close()


def _close_quietly(client):
    """Close the client; a scheduler that died takes Dask's reconnection tracebacks with it (the
    sweep has said in one line what happened)."""
    loggers = [logging.getLogger(name) for name in ("distributed.client", "distributed.comm")]
    levels = [logger.level for logger in loggers]
    for logger in loggers:
        logger.setLevel(logging.CRITICAL)
    try:
        client.close()
    finally:
        for logger, level in zip(loggers, levels):
            logger.setLevel(level)


def _wait_for_a_worker(client, scheduler):
    try:
        client.wait_for_workers(1, timeout=CONNECT_TIMEOUT_S)
    except TimeoutError:
        raise ClusterError(f"the Dask scheduler at {scheduler} has no worker "
                           f"(waited {CONNECT_TIMEOUT_S} s)") from None


# --- FMUs to the workers ------------------------------------------------------

def read_fmus(fmu_dir=None, kinds=(FmuKind.PYTHONFMU,)):
    """{"<kind>/<name>.fmu": bytes} of the three FMUs of each of ``kinds`` (FmuKinds); ``fmu_dir``: the folder
    of the first kind's, the others, and without ``fmu_dir`` all, from the build cache, built on first use.
    FMUs in ``fmu_dir`` of another FMI version than the first kind's are a ScenarioError."""
    files = {}
    for i, kind in enumerate(kinds):
        kind = FmuKind.named(kind)
        paths = fmu_paths(fmu_dir if i == 0 else None, kind=kind)
        files.update({f"{kind}/{path.name}": path.read_bytes() for path in paths.values()})
    return files


def controller_files(paths):
    """{"controllers/<key>.fmu": bytes} of controller FMUs from outside (``Scenario.controller_fmu``), shipped with
    hoverfmu's; a worker finds each by its path on the client (:func:`shipped_controller`)."""
    return {f"controllers/{_controller_key(path)}.fmu": Path(path).read_bytes() for path in paths}


def _controller_key(path):
    return hashlib.sha256(str(path).encode()).hexdigest()[:16]


def shipped_controller(fmu_hash, path):
    """On a worker: the shipped copy of the controller FMU that was at ``path`` on the client."""
    folder = Path(get_worker().local_directory) / _folder_name(fmu_hash) / "controllers"
    copy = folder / f"{_controller_key(path)}.fmu"
    if not copy.is_file():
        raise RuntimeError(f"controller FMU {path} was not shipped to worker {get_worker().address}")
    return str(copy)


def content_hash(files):
    """Hash of {name: bytes}: names the FMU set on workers and in sweep stores."""
    digest = hashlib.sha256()
    for name in sorted(files):
        digest.update(name.encode() + b"\0" + hashlib.sha256(files[name]).digest())
    return digest.hexdigest()[:16]


def _folder_name(fmu_hash):
    return f"hoverfmu-fmus-{fmu_hash}"


def _runtime():
    """(Python minor version, OS, machine): what pythonfmu's binary in our FMUs needs to match."""
    return f"{sys.version_info[0]}.{sys.version_info[1]}", sys.platform, platform.machine()


class FmuPlugin(WorkerPlugin):
    """Writes the FMU files into a worker's local directory when the worker sets the plugin up.

    ``idempotent``: registering the same FMUs again (a second sweep on a shared
    cluster) keeps the plugin that is already there.
    """

    idempotent = True

    def __init__(self, files):
        self.files = files
        self.fmu_hash = content_hash(files)
        self.needs = _runtime()
        self.needs_python = any(name.startswith("pythonfmu/") for name in files)  # native FMUs need none

    def setup(self, worker):
        if self.needs_python and _runtime() != self.needs:
            raise RuntimeError(f"worker {worker.address} runs Python %s on %s %s; the FMUs need Python %s on %s %s"
                               % (*_runtime(), *self.needs))
        import hoverfmu.cosim.hover.api  # noqa: F401  warm the worker: the first run then costs what a run costs

        folder = Path(worker.local_directory) / _folder_name(self.fmu_hash)
        if folder.is_dir():
            return
        staging = Path(tempfile.mkdtemp(prefix=".fmus-", dir=worker.local_directory))
        try:
            for name, data in self.files.items():
                (staging / name).parent.mkdir(parents=True, exist_ok=True)
                (staging / name).write_bytes(data)
            os.replace(staging, folder)
        except OSError:
            if not folder.is_dir():
                raise
        finally:
            shutil.rmtree(staging, ignore_errors=True)


def ship_fmus(client, files):
    """Register the FMU plugin on ``client``'s cluster; return the FMUs' content hash."""
    plugin = FmuPlugin(files)
    try:
        client.register_plugin(plugin, name=_folder_name(plugin.fmu_hash))
    except Exception as error:  # a worker refused them (wrong Python, disk full)
        raise ClusterError(f"cannot install the FMUs on the workers: {' '.join(str(error).split())}") from None
    return plugin.fmu_hash


def worker_fmu_dir(fmu_hash, kind=FmuKind.PYTHONFMU):
    """On a worker: the folder where :class:`FmuPlugin` put the FMUs of ``kind`` of the set named by
    ``fmu_hash``."""
    folder = Path(get_worker().local_directory) / _folder_name(fmu_hash) / kind
    if not folder.is_dir():
        raise RuntimeError(f"{kind} FMUs {fmu_hash} are not on worker {get_worker().address} "
                           "(plugin not registered, or that kind not shipped)")
    return folder


# --- many small calls as fewer tasks -------------------------------------------------

BATCH_TARGET_S = 1.0
"""Work per task the batching aims at, s: long enough that Dask's own cost per task (a few ms:
scheduling, transfer, the client's bookkeeping) is about 1 % of it, short enough to balance."""
MIN_BATCH_S = 0.05
"""Least work per task near the end of a map, when batches shrink so that the workers finish together."""
MAX_BATCH_ITEMS = 2000
IN_FLIGHT_PER_THREAD = 2
"""Tasks in flight per worker thread: one running, one waiting, so no worker idles between tasks."""
PROBES = 2
"""Items of a group run one per task until this many have been timed."""
TIMINGS_KEPT = 64


BatchResult = namedtuple("BatchResult", "item ok value seconds")
"""One item's outcome: ``ok`` and func's return ``value``, or not ``ok`` and a one-line error in
``value``; ``seconds`` its time on the worker (None if its worker died)."""


def call_batch(func, items):
    """On a worker: ``func(item)`` for each item; [(ok, value or error line, seconds)]."""
    results = []
    for item in items:
        started = time.perf_counter()
        try:
            results.append((True, func(item), time.perf_counter() - started))
        except Exception as error:  # one bad item must not lose the batch's other results
            results.append((False, f"{type(error).__name__}: {' '.join(str(error).split())}",
                            time.perf_counter() - started))
    return results


class _Planner:
    """Cuts a stream of items into batches of about ``target_s`` of measured work, per group."""

    def __init__(self, items, total, cost, group, target_s):
        self.items, self.total, self.cost, self.group, self.target_s = iter(items), total, cost, group, target_s
        self.buffers, self.timings, self.retries = {}, {}, deque()
        self.taken, self.cost_taken, self.exhausted = 0, 0.0, False

    def observe(self, item, seconds):
        timings = self.timings.setdefault(self.group(item), deque(maxlen=TIMINGS_KEPT))
        timings.append(seconds / max(self.cost(item), 1e-12))

    def _rate(self, group):
        """Measured seconds per unit of cost of ``group`` (median: robust to a worker's first run)."""
        timings = self.timings.get(group)
        return statistics.median(timings) if timings and len(timings) >= PROBES else None

    def _target(self, threads):
        """target_s, less near the end: the work left split in two rounds over the threads."""
        rates = [r for r in map(self._rate, self.timings) if r is not None]
        if self.total is None or not rates:
            return self.target_s
        left = max(self.total - self.taken, 0) + sum(map(len, self.buffers.values()))
        seconds = left * statistics.mean(rates) * self.cost_taken / max(self.taken, 1)
        return min(self.target_s, max(MIN_BATCH_S, seconds / (2 * max(threads, 1))))

    def _ready(self, group, buffer, target):
        rate = self._rate(group)
        if rate is None:
            return len(buffer) >= 1
        return len(buffer) >= MAX_BATCH_ITEMS or rate * sum(map(self.cost, buffer)) >= target

    def next_batch(self, threads):
        """The next batch (a list of items), or None when every item is handed out."""
        target = self._target(threads)
        while True:
            for group, buffer in self.buffers.items():
                if buffer and self._ready(group, buffer, target):
                    self.buffers[group] = []
                    return buffer
            item = next(self.items, _END) if not self.exhausted else _END
            if item is _END:
                self.exhausted = True
                fullest = max(self.buffers.values(), key=len, default=[])
                if not fullest:
                    return None
                batch = list(fullest)
                fullest.clear()
                return batch
            self.taken += 1
            self.cost_taken += self.cost(item)
            self.buffers.setdefault(self.group(item), []).append(item)


_END = object()


def map_batched(client, func, items, total=None, cost=None, group=None, target_s=BATCH_TARGET_S, key="hoverfmu"):
    """Evaluate ``func(item)`` for every item on the cluster, several items per task; yield each finished
    task's [BatchResult] as it completes (in completion order).

    Items are taken from the iterable only as tasks are submitted, and at most
    IN_FLIGHT_PER_THREAD tasks per worker thread are in flight, so the client's
    memory stays flat for any number of items.  The first PROBES items of each
    ``group(item)`` (default: one group) run one per task; after that a task
    carries items of one group adding up to about ``target_s`` of work, from the
    median of the measured seconds per ``cost(item)`` (default 1: items of equal
    work), and less near the end (``total``: the number of items, if known) so the
    workers finish together.  An item whose func raises is a result with ``ok``
    False.  A task whose worker died is rescheduled by Dask (allowed-failures);
    when Dask gives up on it, each of its items is retried alone, with nothing else
    in flight (a task queued on a dying worker counts as suspect too), so only an
    item that kills its worker every time it runs alone ends as not ``ok``.  A cluster that
    goes away raises :class:`ClusterError`.  Closing the generator cancels what is
    in flight.  ``func`` must be picklable (a module-level function or a
    functools.partial of one).
    """
    from distributed import as_completed

    cost = cost or (lambda item: 1.0)
    group = group or (lambda item: None)
    planner = _Planner(items, total, cost, group, target_s)
    token, count = uuid.uuid4().hex[:8], itertools.count()
    in_flight, alone, done = {}, set(), as_completed()
    threads, checked = _threads(client), time.monotonic()

    def fill():
        while True:
            careful = bool(planner.retries) or not alone.isdisjoint(in_flight)
            if len(in_flight) >= (1 if careful else max(2, IN_FLIGHT_PER_THREAD * threads)):
                return
            batch = [planner.retries.popleft()] if planner.retries else planner.next_batch(threads)
            if batch is None:
                return
            future = client.submit(call_batch, func, batch, key=f"{key}-batch-{token}-{next(count)}", pure=False)
            in_flight[future] = batch
            if careful:
                alone.add(future)
            done.add(future)

    try:
        fill()
        for future in done:
            batch = in_flight.pop(future)
            results = _batch_results(future, batch, planner, future in alone)
            alone.discard(future)
            future.release()
            if time.monotonic() - checked > 1.0:  # workers come and go
                threads, checked = _threads(client), time.monotonic()
            fill()
            if results:
                yield results
    finally:
        if in_flight:
            client.cancel(list(in_flight))


def _threads(client):
    try:
        return sum(client.nthreads().values())
    except Exception:  # the scheduler is going away; the futures will say so
        return 1


def _batch_results(future, batch, planner, alone):
    if future.status == "finished":
        results = [BatchResult(item, ok, value, seconds) for item, (ok, value, seconds) in zip(batch, future.result())]
        for result in results:
            planner.observe(result.item, result.seconds)
        return results
    if future.status == "error":
        error = future.exception()
        if type(error).__name__ == "KilledWorker":
            if not alone:  # a worker died with it: the culprit, or only beside it (queued on that worker)
                planner.retries.extend(batch)
                return []
            message = f"its worker died each time it ran the task ({' '.join(str(error).split())})"
        else:
            message = f"{type(error).__name__}: {' '.join(str(error).split())}"
        return [BatchResult(item, False, message, None) for item in batch]
    raise ClusterError(f"the Dask cluster went away (a task was {future.status}); "
                       "the finished results are kept")
