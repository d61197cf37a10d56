"""Observers of a run: the recorder (every output, every step) and the progress bar.

Observers read the output cache; they never write to it or to a slave (STYLE 10).
"""

import math
import sys

import numpy as np


class Recorder:
    """Keeps ``time`` and every output of every slave, every ``every`` steps, in memory.

    The array is allocated once when the run starts. When the run fails, what was recorded up
    to the failure is kept (``rows``), and :attr:`stopped_at` says where it stopped.

    With ``stream`` (a path), the rows also go to that CSV file as the run goes, a block of
    ``chunk`` rows at a time, flushed: a process killed outright (a crash inside an FMU, a
    SIGKILL) still leaves everything up to the last block on disk.
    """

    def __init__(self, every=1, stream=None, chunk=1000):
        if every < 1:
            raise ValueError("the recording interval must be at least one step")
        self.every = int(every)
        self.stream = stream
        self.chunk = int(chunk)
        self._file = None
        self._flushed = 0
        self.columns = ()
        self.data = np.zeros((0, 1))
        self.rows = 0
        self.completed = False
        self.stopped_at = None
        self.error = None

    def started(self, master):
        self.columns = ("time",) + tuple(master.system.columns)
        n_rows = master.n_steps // self.every + 1
        self.data = np.full((n_rows, len(self.columns)), np.nan)
        self.rows = 0
        self._flushed = 0
        if self.stream is not None:
            self._file = open(self.stream, "w")
            self._file.write(",".join(self.columns) + "\n")
            self._file.flush()

    def observe(self, k, t, cache):
        if k % self.every == 0:
            row = self.data[self.rows]
            row[0] = t
            row[1:] = cache
            self.rows += 1
            if self._file is not None and self.rows - self._flushed >= self.chunk:
                self._flush()

    def _flush(self):
        np.savetxt(self._file, self.data[self._flushed:self.rows], delimiter=",", fmt="%.17g")
        self._file.flush()
        self._flushed = self.rows

    def finished(self, master, error):
        self.completed = error is None
        self.error = error
        self.stopped_at = master.time
        if self._file is not None:
            self._flush()
            self._file.close()
            self._file = None

    @property
    def table(self):
        """The recorded rows, ``(rows, 1 + outputs)``."""
        return self.data[: self.rows]

    def column(self, name):
        return self.table[:, self.columns.index(name)]



class Progress:
    """A tqdm progress bar on stderr, updated every 1 % of the run."""

    def __init__(self, enabled=True, description=None):
        self.enabled = enabled and sys.stderr is not None
        self.description = description
        self._bar = None

    def started(self, master):
        if not self.enabled:
            return
        from tqdm import tqdm

        # No monitor thread: a thread still alive when the interpreter exits makes the
        # pythonfmu runtime abort the process at shutdown (seen here, "corrupted double-linked list").
        tqdm.monitor_interval = 0
        self._chunk = max(1, master.n_steps // 100)
        self._bar = tqdm(total=master.n_steps, desc=self.description or master.system.name,
                         unit="step", file=sys.stderr, leave=False, mininterval=0.2)

    def observe(self, k, t, cache):
        if self._bar is not None and k and k % self._chunk == 0:
            self._bar.update(self._chunk)

    def finished(self, master, error):
        if self._bar is not None:
            self._bar.close()
            self._bar = None
