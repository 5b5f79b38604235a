"""Observers: record the co-simulation, one row per recorded communication point."""

import numpy as np


class TimeSeriesObserver:
    """Keeps every ``every``-th row (and always the last one) of a ctypes double array ``row``.

    A recorded row is its bytes appended to one buffer (no Python object per value);
    :meth:`finish` picks the ``indices`` of ``row`` that are the ``columns`` and adds the
    time k*step of each recorded point k.
    """

    def __init__(self, columns, row, indices, step, every=1):
        if every < 1:
            raise ValueError(f"record_every must be >= 1, got {every!r}")
        self.columns = ["time"] + list(columns)
        self.every = every
        self._row = row
        self._indices = list(indices)
        self._step = step
        self._data = bytearray()
        self._pending = None  # (k, bytes) of the last row when decimation skipped it
        self.observe = self._observe_every if every == 1 else self._observe_decimated

    def _observe_every(self, k):
        self._data += self._row

    def _observe_decimated(self, k):
        if k % self.every == 0:
            self._data += self._row
            self._pending = None
        else:
            self._pending = (k, bytes(self._row))

    def add_rows(self, data, pending=None):
        """Rows recorded elsewhere (the compiled loop): their bytes, and (k, bytes) of a skipped last row."""
        self._data += data
        self._pending = pending

    def finish(self):
        """Add the final row if decimation skipped it; return (columns, data)."""
        width = len(self._row)
        rows = np.frombuffer(self._data, dtype=np.float64).reshape(-1, width)
        steps = np.arange(len(rows), dtype=np.int64) * self.every
        if self._pending is not None:
            k, values = self._pending
            rows = np.vstack([rows, np.frombuffer(values, dtype=np.float64)])
            steps = np.append(steps, k)
        data = np.empty((len(rows), len(self.columns)))
        data[:, 0] = steps * self._step  # k * step, as the loop computes t
        data[:, 1:] = rows[:, self._indices]
        return self.columns, data
