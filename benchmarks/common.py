"""What the benchmark scripts share: the machine they ran on, its load, a timer around a function, and FMUs
built elsewhere (``--fmu-dir KIND=DIR``).

The scripts run as ``python benchmarks/NAME.py``, which puts this folder first on the import path.
"""

import argparse
import os
import platform
import time
from pathlib import Path


def machine():
    """CPU model, logical and usable cores, operating system: the line a figure in docs/ names its machine by."""
    model = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as cpuinfo:
            model = next(line.split(":", 1)[1].strip() for line in cpuinfo if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    usable = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return f"{model}, {os.cpu_count()} logical cores ({usable} usable), {platform.system()} {platform.release()}"


def load_average():
    """The 1, 5 and 15 minute load averages as "a/b/c", or "n/a" where the system has none."""
    return "/".join(f"{x:.2f}" for x in os.getloadavg()) if hasattr(os, "getloadavg") else "n/a"


def timed(function, times):
    """``function``, appending the wall seconds of each call to the list ``times`` (also when it raises)."""
    def timed_call(*args, **kwargs):
        started = time.perf_counter()
        try:
            return function(*args, **kwargs)
        finally:
            times.append(time.perf_counter() - started)
    return timed_call


def add_fmu_dir_option(parser, kinds):
    """``--fmu-dir KIND=DIR`` (repeatable): FMUs already built, of a kind in ``kinds``, used as they are instead
    of a build of that kind (tests/test_benchmarks.py hands the session's FMUs to the smoke runs this way)."""
    def kind_and_folder(text):
        kind, _, folder = text.partition("=")
        if kind not in kinds or not folder:
            raise argparse.ArgumentTypeError(f"expected KIND=DIR with KIND one of {', '.join(kinds)}, got {text!r}")
        return kind, Path(folder)
    parser.add_argument("--fmu-dir", type=kind_and_folder, action="append", default=[], metavar="KIND=DIR",
                        help=f"built FMUs of one kind ({', '.join(kinds)}) to use instead of building them")


def fmu_folders(given, kinds, scratch, build):
    """{kind: folder} for every kind: the ``--fmu-dir`` one, else ``build(kind, folder)`` into ``scratch``/kind."""
    folders = dict(given)
    for kind in kinds:
        if kind not in folders:
            folders[kind] = Path(scratch) / kind
            build(kind, folders[kind])
    return folders
