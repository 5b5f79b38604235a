"""What the benchmark scripts share: the machine they ran on, its load, and a timer around a function.

The scripts run as ``python benchmarks/NAME.py``, which puts this folder first on the import path.
"""

import os
import platform
import time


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
