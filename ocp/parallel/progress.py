"""Progress of a long run: a tqdm bar of cases with a moving-average ETA."""
from __future__ import annotations

import sys

from tqdm import tqdm


class Progress:
    """The sweep's progress bar: a :class:`tqdm.tqdm` of cases on a stream (default stderr).

    The time left is tqdm's own estimate, an exponential moving average of the rate
    (``smoothing``), so one slow first chunk (workers starting, code compiling) does not
    fix the ETA for the whole run. Cases resumed from the CSV count as done from the
    start but not in the rate.

    Parameters
    ----------
    total : int
        Cases of the grid.
    done : int
        Cases already done (resumed).
    stream : file-like, optional
        Where the bar is drawn (default ``sys.stderr``).
    enabled : bool, optional
        Draw it (default: only when ``stream`` is a terminal, so that logs and pipes get
        no bar redraws).
    smoothing : float
        tqdm's smoothing factor of the rate: 0 averages over the whole run, 1 uses the
        last update only (default 0.3, tqdm's own).
    """

    def __init__(self, total: int, done: int = 0, stream=None, enabled: bool | None = None,
                 smoothing: float = 0.3):
        stream = stream if stream is not None else sys.stderr
        if enabled is None:
            enabled = bool(getattr(stream, "isatty", lambda: False)())
        self.total, self.done = total, done
        self.bar = tqdm(total=total, initial=done, file=stream, disable=not enabled, desc="sweep",
                        unit="case", smoothing=smoothing, mininterval=0.1, dynamic_ncols=True,
                        leave=True)

    def update(self, n: int = 1):
        self.done += n
        self.bar.update(n)

    def close(self):
        self.bar.close()
