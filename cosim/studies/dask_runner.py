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
import logging
import os
import platform
import shutil
import sys
import tempfile
from contextlib import contextmanager
from pathlib import Path

from distributed import Client, LocalCluster, get_worker
from distributed.diagnostics.plugin import WorkerPlugin

from hoverfmu.cosim.hover.fmu_store import fmu_paths, kind_name

CONNECT_TIMEOUT_S = 20
"""How long to wait for a scheduler at --scheduler, and for its first worker, s."""


class ClusterError(RuntimeError):
    """The cluster could not be reached or set up; the message is one line."""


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
            client.close()
        return
    # the dashboard on a free port: None does not turn it off, and a second cluster on the machine
    # would find 8787 taken (a warning on every start)
    cluster = LocalCluster(n_workers=workers or default_workers(), threads_per_worker=1, processes=True,
                           dashboard_address=":0", silence_logs=logging.ERROR)
    try:
        with Client(cluster) as client:
            yield client
    finally:
        cluster.close()


def _wait_for_a_worker(client, scheduler):
    try:
        client.wait_for_workers(1, timeout=CONNECT_TIMEOUT_S)
    except TimeoutError:
        raise ClusterError(f"the Dask scheduler at {scheduler} has no worker "
                           f"(waited {CONNECT_TIMEOUT_S} s)") from None


# --- FMUs to the workers ------------------------------------------------------

def read_fmus(fmu_dir=None, kinds=("pythonfmu",)):
    """{"<kind>/<name>.fmu": bytes} of the three FMUs of each kind (``fmu_dir``: the folder of the first
    kind's; the others, and without ``fmu_dir`` all, from the build cache, built on first use)."""
    files = {}
    for i, kind in enumerate(kinds):
        paths = fmu_paths(fmu_dir if i == 0 else None, native=kind == "native")
        files.update({f"{kind}/{path.name}": path.read_bytes() for path in paths.values()})
    return files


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


def worker_fmu_dir(fmu_hash, native=False):
    """On a worker: the folder where :class:`FmuPlugin` put the FMUs of one kind named by ``fmu_hash``."""
    folder = Path(get_worker().local_directory) / _folder_name(fmu_hash) / kind_name(native)
    if not folder.is_dir():
        raise RuntimeError(f"{kind_name(native)} FMUs {fmu_hash} are not on worker {get_worker().address} "
                           "(plugin not registered, or that kind not shipped)")
    return folder


class ClientMap:
    """``map(func, items)`` over a Dask client, results in input order.

    The map-like ``workers`` argument of scipy's ``differential_evolution``:
    the whole population is submitted at once and gathered.  ``calls`` holds
    (items, results) of every call, so the caller can log each generation;
    ``after_call(items, results)``, if given, is called after each.
    """

    def __init__(self, client, after_call=None):
        self.client = client
        self.calls = []
        self.after_call = after_call

    def __call__(self, func, items):
        items = list(items)
        futures = self.client.map(func, items, pure=False)
        try:
            results = self.client.gather(futures)
        finally:
            self.client.cancel(futures)
        self.calls.append((items, results))
        if self.after_call is not None:
            self.after_call(items, results)
        return results
