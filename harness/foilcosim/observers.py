"""Observers of a master run: in-memory recording, CSV streaming, a progress bar.

The master (:class:`foilcosim.master.Master`) calls, in this order::

    set_horizon(k0, k_end, t0, h)     # optional: first and last step index, t0 [s], h [s]
    on_start(names, units)            # 'component.variable' names and their units (or None)
    on_sample(k, t, values)           # at t_k = t0 + k h: after initialization, then after
                                      # every macro step; values is a float64 vector in names
                                      # order, valid only during the call (copy to keep it)
    on_end(status)                    # 'ok', 'error' or 'interrupted'; always called

:class:`MemoryRecorder` keeps everything in numpy arrays (result as a structured array or a dict
of arrays), :class:`CsvRecorder` streams to disk (header ``time,comp.var,...``; numbers written
with ``repr`` so that :func:`read_csv` gives back the exact floats; flushed every N samples and
at the end, so a failed run keeps what it recorded), :class:`ProgressBar` draws on stderr when it
is a terminal, :class:`RunningMetrics` accumulates the metrics of :mod:`foilsim.metrics` without a
record. Times are in s; values in the units reported by ``on_start``.

Output files: a CsvRecorder writes a temporary file next to its path
(``.<name>.<pid>.part``) and renames it over the path when the run ends, whatever the status
(``os.replace``: readers see the old file or the new one, never a mix), and holds an exclusive
lock (``fcntl.flock`` on ``.<name>.lock``, released by the kernel if the process dies) from
:meth:`CsvRecorder.claim` to the end: a second run on the same path is refused with
:class:`OutputError` before it simulates anything. :func:`check_output_file` and
:func:`check_output_dir` check a path up front (a one-line error instead of a traceback after
the simulations).
"""

from __future__ import annotations

import csv
import errno
import fcntl
import os
import sys
import time as _time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from foilsim.metrics import BLOCK, MetricAccumulator, MetricSettings, Signals

__all__ = [
    "Observer", "MemoryRecorder", "CsvRecorder", "ProgressBar", "RunningMetrics",
    "SYSTEM_SIGNALS", "read_csv", "OutputError", "check_output_file", "check_output_dir",
]


class OutputError(ValueError):
    """An output path that cannot be written, or is held by another run (one line)."""


def _probe_dir(folder: Path, what: str) -> None:
    """Create `folder` (and parents) and check a file can be created in it."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        raise OutputError(f"{what}: {folder} (or a parent) exists and is not a folder") from None
    except OSError as e:
        raise OutputError(f"{what}: cannot create folder {folder}: "
                          f"{e.strerror or e}") from None
    if not folder.is_dir():
        raise OutputError(f"{what}: {folder} is not a folder")
    probe = folder / f".foilcosim-write-check.{os.getpid()}"
    try:
        fd = os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        os.close(fd)
        os.unlink(probe)
    except OSError as e:
        raise OutputError(f"{what}: cannot write in {folder}: {e.strerror or e}") from None


def check_output_file(path: str | os.PathLike, what: str = "output file") -> Path:
    """Check that `path` can be written as a file (its folder is created); returns it."""
    path = Path(path)
    if path.name in ("", ".", ".."):
        raise OutputError(f"{what} {str(path)!r} is not a file name")
    if path.is_dir():
        raise OutputError(f"{what} {path} is a folder")
    _probe_dir(path.parent if str(path.parent) else Path("."), what)
    if path.exists() and not os.access(path, os.W_OK):
        raise OutputError(f"{what} {path} is not writable")
    return path


def check_output_dir(path: str | os.PathLike, what: str = "output folder") -> Path:
    """Check that `path` is (or can be created as) a writable folder; returns it."""
    path = Path(path)
    _probe_dir(path, what)
    return path


class Observer:
    """Base class with no-op hooks (see the module docstring for the call order)."""

    def set_horizon(self, k0: int, k_end: int, t0: float, h: float) -> None:
        """Steps k0..k_end will be run from t0 with step h [s]."""

    def on_start(self, names: Sequence[str], units: Sequence[str | None]) -> None:
        """Recording starts with these variables."""

    def on_sample(self, k: int, t: float, values: np.ndarray) -> None:
        """One sample at t_k [s]."""

    def on_end(self, status: str) -> None:
        """The run ended with status 'ok', 'error' or 'interrupted'."""


def _selection(names: Sequence[str], wanted: Sequence[str] | None) -> np.ndarray | None:
    if wanted is None:
        return None
    index = {n: i for i, n in enumerate(names)}
    missing = [w for w in wanted if w not in index]
    if missing:
        raise ValueError(
            f"recorder variables {missing}: not recorded by the master; recorded: {list(names)}"
        )
    return np.array([index[w] for w in wanted], dtype=np.intp)


class MemoryRecorder(Observer):
    """Keep every sample in memory.

    Parameters
    ----------
    variables : sequence of str, optional
        Keep only these ``'component.variable'`` (default: all the master records).
    capacity : int
        Initial number of samples allocated (doubled when full).

    Attributes
    ----------
    names : list of str
    units : list of str or None
    status : str or None
        The ``on_end`` status.
    """

    def __init__(self, variables: Sequence[str] | None = None, capacity: int = 1024):
        if capacity < 1:
            raise ValueError(f"MemoryRecorder.capacity: {capacity}; a positive int is required")
        self._wanted = None if variables is None else list(variables)
        self._capacity = int(capacity)
        self.names: list[str] = []
        self.units: list[str | None] = []
        self.status: str | None = None
        self._n = 0
        self._k = np.zeros(0, dtype=np.int64)
        self._t = np.zeros(0)
        self._data = np.zeros((0, 0))
        self._idx = None

    def set_horizon(self, k0: int, k_end: int, t0: float, h: float) -> None:
        self._capacity = max(self._capacity, self._n + (k_end - k0) + 1)

    def on_start(self, names, units):
        self._idx = _selection(names, self._wanted)
        if self._idx is None:
            self.names, self.units = list(names), list(units)
        else:
            self.names = [names[i] for i in self._idx]
            self.units = [units[i] for i in self._idx]
        cap = self._capacity
        self._n = 0
        self._k = np.zeros(cap, dtype=np.int64)
        self._t = np.zeros(cap)
        self._data = np.zeros((cap, len(self.names)))
        self.status = None

    def on_sample(self, k, t, values):
        n = self._n
        if n == self._t.shape[0]:
            self._grow()
        self._k[n] = k
        self._t[n] = t
        if self._idx is None:
            self._data[n] = values
        else:
            np.take(values, self._idx, out=self._data[n])
        self._n = n + 1

    def _grow(self) -> None:
        cap = max(2 * self._t.shape[0], 1)
        self._k = np.resize(self._k, cap)
        self._t = np.resize(self._t, cap)
        data = np.zeros((cap, self._data.shape[1]))
        data[: self._n] = self._data[: self._n]
        self._data = data

    def on_end(self, status):
        self.status = status

    @property
    def k(self) -> np.ndarray:
        """Step indices of the samples."""
        return self._k[: self._n]

    @property
    def time(self) -> np.ndarray:
        """Sample times t_k [s]."""
        return self._t[: self._n]

    @property
    def data(self) -> np.ndarray:
        """Samples x variables (``names`` order)."""
        return self._data[: self._n]

    def __len__(self) -> int:
        return self._n

    def __getitem__(self, name: str) -> np.ndarray:
        if name == "time":
            return self.time
        try:
            return self.data[:, self.names.index(name)]
        except ValueError:
            raise KeyError(f"{name!r} not recorded; recorded: {self.names}") from None

    def as_dict(self) -> dict[str, np.ndarray]:
        """``{'time': t, name: values, ...}`` (copies)."""
        out = {"time": self.time.copy()}
        for i, n in enumerate(self.names):
            out[n] = self.data[:, i].copy()
        return out

    def result(self) -> np.ndarray:
        """Structured array with fields ``time`` and every recorded name (float64)."""
        dtype = np.dtype([("time", "f8")] + [(n, "f8") for n in self.names])
        out = np.empty(self._n, dtype=dtype)
        out["time"] = self.time
        for i, n in enumerate(self.names):
            out[n] = self.data[:, i]
        return out


class CsvRecorder(Observer):
    """Stream samples to a CSV file, written atomically and under an exclusive lock.

    Parameters
    ----------
    path : str or os.PathLike
        The file (parent folders are created). Header ``time,comp.var,...``; one line per
        sample; numbers written with ``repr`` (exact round trip). Written to a temporary file in
        the same folder and renamed over `path` at the end of the run (also after an error or
        an interrupt: what was recorded is kept).
    variables : sequence of str, optional
        Write only these ``'component.variable'`` (default: all the master records).
    flush_every : int
        Flush to disk every this many samples (and at the end, also after an error).

    Raises
    ------
    OutputError
        From :meth:`claim` (or ``on_start``): the path cannot be written, or another run holds
        it (its pid is named).
    """

    def __init__(
        self,
        path: str | os.PathLike,
        variables: Sequence[str] | None = None,
        flush_every: int = 100,
    ):
        if flush_every < 1:
            raise ValueError(f"CsvRecorder.flush_every: {flush_every}; a positive int is required")
        self.path = Path(path)
        self._wanted = None if variables is None else list(variables)
        self.flush_every = int(flush_every)
        self.status: str | None = None
        self.names: list[str] = []
        self._f = None
        self._count = 0
        self._idx = None
        self._lock = None

    @property
    def lock_path(self) -> Path:
        return self.path.parent / f".{self.path.name}.lock"

    @property
    def part_path(self) -> Path:
        return self.path.parent / f".{self.path.name}.{os.getpid()}.part"

    def claim(self) -> None:
        """Check the path and take its lock (idempotent); OutputError if that fails."""
        if self._lock is not None:
            return
        check_output_file(self.path)
        lock = open(self.lock_path, "a+", encoding="utf-8")  # noqa: SIM115 - held until release
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as e:
            lock.seek(0)
            holder = lock.read().strip() or "unknown"
            lock.close()
            if e.errno in (errno.EAGAIN, errno.EACCES):
                raise OutputError(f"{self.path} is being written by another run (pid {holder}); "
                                  "choose another --output or wait for it to end") from None
            raise OutputError(f"{self.path}: cannot lock: {e.strerror or e}") from None
        lock.seek(0)
        lock.truncate()
        lock.write(str(os.getpid()))
        lock.flush()
        self._lock = lock

    def release(self) -> None:
        """Drop the lock (and its file); idempotent."""
        if self._lock is not None:
            try:
                os.unlink(self.lock_path)
            except OSError:
                pass
            self._lock.close()  # closing releases the flock
            self._lock = None

    def on_start(self, names, units):
        self._idx = _selection(names, self._wanted)
        self.names = list(names) if self._idx is None else [names[i] for i in self._idx]
        for n in self.names:
            if "," in n or '"' in n or "\n" in n:
                raise ValueError(f"CsvRecorder: variable name {n!r} cannot be a CSV header field")
        self.claim()
        self._f = open(self.part_path, "w", encoding="utf-8", newline="\n")  # noqa: SIM115
        self._f.write(",".join(["time", *self.names]) + "\n")
        self._f.flush()
        self._count = 0
        self.status = None

    def on_sample(self, k, t, values):
        row = values.tolist() if self._idx is None else values[self._idx].tolist()
        self._f.write(repr(float(t)) + "," + ",".join(map(repr, row)) + "\n")
        self._count += 1
        if self._count % self.flush_every == 0:
            self._f.flush()

    def on_end(self, status):
        self.status = status
        try:
            if self._f is not None:
                self._f.flush()
                os.fsync(self._f.fileno())
                self._f.close()
                self._f = None
                os.replace(self.part_path, self.path)  # atomic: the whole file appears at once
        finally:
            self.release()


def read_csv(path: str | os.PathLike) -> np.ndarray:
    """Read a file written by :class:`CsvRecorder` into a structured array.

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    numpy.ndarray
        Fields ``time`` and every column name, float64, exactly the values written. A last line
        cut short (a run killed while writing) is dropped.
    """
    with open(path, encoding="utf-8", newline="") as f:
        reader = csv.reader(f)
        try:
            header = next(reader)
        except StopIteration:
            raise ValueError(f"{path}: empty file, no header") from None
        rows = [r for r in reader if len(r) == len(header)]
    dtype = np.dtype([(n, "f8") for n in header])
    out = np.empty(len(rows), dtype=dtype)
    for j, n in enumerate(header):
        out[n] = [float(r[j]) for r in rows]
    return out


class ProgressBar(Observer):
    """A progress bar on stderr (only when it is a terminal, unless forced).

    Parameters
    ----------
    stream : file, optional
        Default ``sys.stderr``.
    force : bool
        Draw even when the stream is not a terminal.
    min_interval : float
        Minimum wall time between redraws [s] (throttling).
    width : int
        Bar width in characters.
    """

    def __init__(self, stream=None, force: bool = False, min_interval: float = 0.2,
                 width: int = 30):
        self.stream = stream if stream is not None else sys.stderr
        isatty = getattr(self.stream, "isatty", None)
        self.enabled = bool(force or (isatty is not None and isatty()))
        self.min_interval = float(min_interval)
        self.width = int(width)
        self._k0 = 0
        self._k_end: int | None = None
        self._t0 = 0.0
        self._h = 0.0
        self._last = -float("inf")
        self._wall0 = 0.0
        self._k = 0
        self._t = 0.0

    def set_horizon(self, k0, k_end, t0, h):
        self._k0, self._k_end, self._t0, self._h = k0, k_end, t0, h

    def on_start(self, names, units):
        self._wall0 = _time.monotonic()
        self._last = -float("inf")

    def on_sample(self, k, t, values):
        if not self.enabled:
            return
        self._k, self._t = k, t
        now = _time.monotonic()
        if now - self._last < self.min_interval:
            return
        self._last = now
        self._draw(now)

    def _draw(self, now: float) -> None:
        done = self._k - self._k0
        rate = done / max(now - self._wall0, 1e-9)
        if self._k_end is not None and self._k_end > self._k0:
            frac = min(max(done / (self._k_end - self._k0), 0.0), 1.0)
            fill = int(round(frac * self.width))
            t_end = self._t0 + self._k_end * self._h
            text = (
                f"\r[{'#' * fill}{'-' * (self.width - fill)}] {100 * frac:5.1f}% "
                f"t = {self._t:.3f}/{t_end:.3f} s  {rate:,.0f} steps/s"
            )
        else:
            text = f"\rt = {self._t:.3f} s  {done} steps  {rate:,.0f} steps/s"
        self.stream.write(text)
        self.stream.flush()

    def on_end(self, status):
        if not self.enabled:
            return
        self._draw(_time.monotonic())
        self.stream.write(f"  [{status}]\n")
        self.stream.flush()


SYSTEM_SIGNALS = Signals(
    z="plant.z", z_ref="reference.z_ref", theta="plant.theta", theta_ref="reference.theta_ref",
    flap_fore="actuator.flap_fore", flap_aft="actuator.flap_aft",
    cmd_fore="controller.cmd_fore", cmd_aft="controller.cmd_aft",
    saturated_fore="actuator.saturated_fore", saturated_aft="actuator.saturated_aft",
    dist_z="plant.dist_z", dist_theta="plant.dist_theta",
    observers=(("obs", "observer.dhat_z", "observer.dhat_theta"),),
    s_z="controller.s_z", s_theta="controller.s_theta",
    z_dot="plant.z_dot", theta_dot="plant.theta_dot", est_z="estimator.z",
    est_theta="estimator.theta", est_z_dot="estimator.z_dot", est_theta_dot="estimator.theta_dot",
)
"""The columns of the closed-loop system (:mod:`foilcosim.system`) the metrics read."""


class RunningMetrics(Observer):
    """The metrics of :mod:`foilsim.metrics`, accumulated while the master runs.

    Buffers :data:`foilsim.metrics.BLOCK` samples of the columns ``signals`` names and feeds
    each full buffer (and the last one, at the end) to the one
    :class:`~foilsim.metrics.MetricAccumulator`, the way the batch form cuts a whole record, so
    the results are bit for bit those of :func:`foilsim.metrics.batch_metrics` on the record
    (e.g. ``foilcosim.studies.case_metrics``), with memory independent of the run length: used
    with a streaming :class:`CsvRecorder` (``foilcosim run --output``).

    Parameters
    ----------
    settings : foilsim.metrics.MetricSettings
        Window, tracking step and bands.
    signals : foilsim.metrics.Signals
        The recorded column of each role (default: the closed-loop system's names); roles whose
        column is not recorded give NaN metrics, the required ones an error at the start.
    """

    def __init__(self, settings: MetricSettings, signals: Signals = SYSTEM_SIGNALS):
        self.settings = settings
        self.signals = signals
        self.status: str | None = None
        self._acc = None

    def on_start(self, names, units):
        index = {n: i for i, n in enumerate(names)}
        roles = {r: c for r, c in self.signals.columns().items()
                 if r != "time" and c is not None and c in index}
        self._roles = ("time", *roles)
        self._cols = np.array([index[c] for c in roles.values()], dtype=np.intp)
        self._acc = MetricAccumulator(self.settings, self._roles,
                                      [p for p, _, _ in self.signals.observers])
        self._buf = np.zeros((BLOCK, len(self._roles)))
        self._n = 0

    def on_sample(self, k, t, values):
        row = self._buf[self._n]
        row[0] = t
        np.take(values, self._cols, out=row[1:])
        self._n += 1
        if self._n == BLOCK:
            self._flush()

    def _flush(self) -> None:
        buf = self._buf[: self._n]
        self._acc.add({r: buf[:, j] for j, r in enumerate(self._roles)})
        self._n = 0

    def on_end(self, status):
        self.status = status
        if self._acc is not None and self._n:
            self._flush()

    def result(self) -> dict[str, float]:
        """The metrics of the samples seen (names and units of foilsim.metrics.METRICS)."""
        return self._acc.result()
