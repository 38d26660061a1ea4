"""Observers watch a run at its output interval: start(columns) once the instances are
initialised, observe(t, values) per sample (every Real output of every instance, named
instance.port), stop(result) when the run ends on any path. An observer may raise StopRun."""
from __future__ import annotations

import csv

import numpy as np


class Observer:
    def start(self, columns: list[str]):
        pass

    def observe(self, t: float, values: list[float]):
        pass

    def stop(self, result):
        pass


class CsvRecorder(Observer):
    """Streams every sample to a CSV file (first column `time`), flushed regularly, so that a
    run that fails or is stopped keeps what it computed."""

    def __init__(self, path, flush_every: int = 200):
        self.path, self._flush_every = path, flush_every
        self._file = None

    def start(self, columns):
        self._file = open(self.path, "w", newline="")
        self._writer = csv.writer(self._file)
        self._writer.writerow(["time"] + columns)
        self._rows = 0

    def observe(self, t, values):
        self._writer.writerow([f"{t:.10g}"] + [f"{x:.10g}" for x in values])
        self._rows += 1
        if self._rows % self._flush_every == 0:
            self._file.flush()

    def stop(self, result):
        if self._file is not None and not self._file.closed:
            self._file.close()


class TimeSeries(Observer):
    """Keeps every sample in memory, in one float array allocated at start for the expected
    number of rows (doubled should a run go beyond it): the memory of a run is known before it
    starts and does not grow while it runs. table() gives the columns as numpy arrays by name."""

    def __init__(self, rows: int = 1024):
        self.columns, self._capacity = ["time"], max(int(rows), 16)
        self._data, self._n = np.empty((0, 1)), 0

    def start(self, columns):
        self.columns = ["time"] + columns
        self._data, self._n = np.empty((self._capacity, len(self.columns))), 0

    def observe(self, t, values):
        if self._n == len(self._data):
            self._data = np.concatenate([self._data, np.empty_like(self._data)])
        row = self._data[self._n]
        row[0] = t
        row[1:] = values
        self._n += 1

    @property
    def rows(self) -> np.ndarray:
        """The samples so far, one row each: time, then the columns."""
        return self._data[:self._n]

    def table(self) -> dict:
        data = self.rows
        return {name: data[:, i] for i, name in enumerate(self.columns)}


def read_results(path) -> dict:
    """A CSV written by CsvRecorder, as columns of numpy arrays by name."""
    data = np.genfromtxt(path, delimiter=",", names=True, deletechars="")
    return {name: np.atleast_1d(data[name]) for name in data.dtype.names}
