"""Observers: record the co-simulation, one row per recorded communication point."""

import numpy as np


class TimeSeriesObserver:
    """Keeps every ``every``-th row (and always the last one) in memory.

    Rows are appended as tuples and stacked into one float array at the end,
    which is cheaper per step than writing into a preallocated array.
    """

    def __init__(self, columns, every=1):
        if every < 1:
            raise ValueError(f"record_every must be >= 1, got {every!r}")
        self.columns = ["time"] + list(columns)
        self.every = every
        self.rows = []
        self._pending = None

    def observe(self, k, t, values):
        if k % self.every == 0:
            self.rows.append((t, *values))
            self._pending = None
        else:
            self._pending = (t, *values)

    def finish(self):
        """Add the final row if decimation skipped it; return (columns, data)."""
        if self._pending is not None:
            self.rows.append(self._pending)
            self._pending = None
        data = np.array(self.rows, dtype=float).reshape(-1, len(self.columns))
        return self.columns, data
