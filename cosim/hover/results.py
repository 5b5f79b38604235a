"""Writing results: trace.csv, summary.json and plot.png, each atomically, of a scenario's run and of a
system file's (``hoverfmu run SYSTEM.toml|SYSTEM.ssp``).

Every file is written to a temporary name in the target folder and renamed
into place, so an interrupted run never leaves a truncated file.
"""

import csv
import json
import math
import os
import tempfile
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from hoverfmu.cosim.hover.metrics import cycle_mean


@contextmanager
def atomic_path(path):
    """Yield a temporary path beside ``path``; rename it into place on success."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent)
    os.close(handle)
    umask = os.umask(0)
    os.umask(umask)
    try:
        yield Path(tmp)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp's 0600 is not what a result file should have
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


TRACE_FORMAT = "%.10g"
_ROWS_PER_WRITE = 4096


def write_trace(path, columns, data):
    """The CSV text of ``np.savetxt(..., delimiter=",", header=",".join(columns), comments="",
    fmt="%.10g")``, formatted a block of rows at a time: one %-operation per block instead of
    one per row (about 1.3x faster; the %.10g conversions, about 0.2 us a value, are the rest)."""
    data = np.asarray(data)
    if data.ndim == 1:  # as savetxt: one column
        data = data.reshape(-1, 1)
    if data.ndim != 2:
        raise ValueError(f"Expected 1D or 2D array, got {data.ndim}D array instead")
    line = ",".join([TRACE_FORMAT] * data.shape[1]) + "\n"
    with atomic_path(path) as tmp, open(tmp, "w") as handle:
        handle.write(",".join(columns) + "\n")
        for start in range(0, len(data), _ROWS_PER_WRITE):
            block = data[start:start + _ROWS_PER_WRITE]
            handle.write(line * len(block) % tuple(block.ravel().tolist()))


def read_trace(path):
    """(columns, data) of a trace CSV written by :func:`write_trace`."""
    with open(path) as handle:
        columns = handle.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return columns, data


def write_json(path, payload):
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(payload, indent=2, sort_keys=False) + "\n")


def save_figure(figure, path, dpi=110):
    """Write a matplotlib figure as PNG to ``path`` (atomically) and close it."""
    import matplotlib.pyplot as plt

    try:
        with atomic_path(path) as tmp:
            figure.savefig(tmp, dpi=dpi, format="png")
    finally:
        plt.close(figure)


def write_plot(path, result, title, frequency=None):
    """z, w, lift-to-weight and the controller's mean input against time.

    With the flapping ``frequency`` (Hz), L/(mg) is also drawn as its mean over
    a flapping cycle, which shows the hover balance under the ripple.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = result.column("time")
    every = max(1, len(t) // 20000)  # enough points for a figure, not more
    panels = [("z", "z [m] (positive down)"), ("w", "w [m/s]"), ("lift_to_weight", "L/(mg)")]
    if "tau_hat" in result.columns or "U" in result.columns:
        panels.append(("tau_hat", "tau_hat [rad/s^2]") if "tau_hat" in result.columns else ("U", "U [N m]"))
    else:  # a controller FMU from outside: its first output
        panels += [(c, c) for c in result.columns if c.startswith("controller.")][:1]
    figure, axes = plt.subplots(len(panels), 1, sharex=True, figsize=(8, 8))
    for axis, (name, label) in zip(axes, panels):
        values = result.column(name)
        if name == "lift_to_weight" and frequency and len(t) > 2:
            axis.plot(t[::every], values[::every], lw=0.5, color="0.75", label="instantaneous")
            axis.plot(t[::every], cycle_mean(t, values, frequency)[::every], lw=1.0, label="mean over a cycle")
            axis.legend(fontsize=7, loc="lower right")
        else:
            axis.plot(t[::every], values[::every], lw=0.8)
        axis.set_ylabel(label)
        axis.grid(alpha=0.3)
    axes[-1].set_xlabel("time [s]")
    axes[0].set_title(title)
    figure.tight_layout()
    save_figure(figure, path)


def write_run(out_dir, result, summary, title, frequency=None, plot=True):
    """trace.csv, summary.json and (with ``plot``) plot.png of one run into ``out_dir``."""
    out_dir = Path(out_dir)
    write_trace(out_dir / "trace.csv", result.columns, result.data)
    write_json(out_dir / "summary.json", summary)
    if plot:
        write_plot(out_dir / "plot.png", result, title, frequency)


# --- a system file's run ---------------------------------------------------------------------

def summary_of(result, loaded):
    """summary.json of a system run: how it ended, the experiment, and every numeric column's final value."""
    final = {}
    for column in result.columns[1:]:
        values = result.column(column)
        if len(values) and column not in result.texts:
            value = float(values[-1])
            final[column] = value if math.isfinite(value) else None
    ended = {"terminated_at_s": result.terminated_at_s} if result.status == "terminated" else {}
    return {"status": result.status, "message": result.message, "failed_at_s": result.failed_at_s, **ended,
            "component": result.component, "steps": result.steps, "wall_time_s": result.wall_time_s,
            "system": str(loaded.source), "t_end": loaded.t_end, "step": loaded.step, "step_from": loaded.step_from,
            "record_every": loaded.record_every,
            "components": {c.name: loaded.origins.get(c.name, str(loaded.fmu_paths.get(c.model, c.model)))
                           for c in loaded.system.components},
            **({"tolerance": loaded.tolerance, **result.step_control} if result.step_control else {}),
            **({"tolerance_derivatives": True} if result.step_control and loaded.tolerance_derivatives else {}),
            "final": final}


PLOT_PANELS = 8
WIDE_INTEGERS = ("Int64", "UInt64")
"""Integer types whose values %.10g can round (up to 2^53 in the master's row): written digit for digit."""


def _integer(value):
    return str(int(value)) if math.isfinite(value) else f"{value:.10g}"


def write_system_run(out, result, summary, title, plot=False):
    """trace.csv (numeric columns; a String column as its text), summary.json and, with ``plot``, plot.png
    (a panel for each of the first PLOT_PANELS numeric columns) into ``out``, each atomically."""
    out = Path(out)
    wide = [c for c in result.columns if result.types.get(c) in WIDE_INTEGERS]
    if result.texts or wide:
        with atomic_path(out / "trace.csv") as tmp, open(tmp, "w", newline="") as handle:
            writer = csv.writer(handle)
            writer.writerow(result.columns)
            columns = [result.column(c) if c not in wide else [_integer(v) for v in result.column(c)]
                       for c in result.columns]
            for row in zip(*columns):
                writer.writerow([v if isinstance(v, str) else f"{v:.10g}" for v in row])
    else:
        write_trace(out / "trace.csv", result.columns, result.data)
    write_json(out / "summary.json", summary)
    if plot:
        write_columns_plot(out / "plot.png", result, title)


def write_columns_plot(path, result, title):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    columns = [c for c in result.columns[1:] if c not in result.texts][:PLOT_PANELS]
    t = result.column("time")
    figure, axes = plt.subplots(max(len(columns), 1), 1, sharex=True, figsize=(8, 1.6 + 1.3 * len(columns)),
                                squeeze=False)
    for axis, column in zip(axes[:, 0], columns):
        axis.plot(t, result.column(column), lw=0.8)
        axis.set_ylabel(column, fontsize=8)
        axis.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("time [s]")
    hidden = len(result.columns) - 1 - len(columns)
    axes[0, 0].set_title(title + (f" (first {len(columns)} columns; {hidden} more in trace.csv)" if hidden else ""),
                         fontsize=9)
    figure.tight_layout()
    save_figure(figure, path)
