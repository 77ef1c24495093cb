"""Ctrl-C inside CasADi: raised again as KeyboardInterrupt, never taken for a failed solve.

CasADi polls for Ctrl-C inside its numerics (an integrator's right-hand side, Ipopt's
evaluations), where Python's SIGINT handler raises KeyboardInterrupt, and then handles it as
any error of the evaluation: an integrator call raises RuntimeError ("rhs failed:
KeyboardInterrupt", then ``CV_RHSFUNC_FAIL``), and inside Ipopt the failed evaluation ends
the solve with a failure status (``NonIpopt_Exception_Thrown``, or a retried step) instead of
raising. A KeyboardInterrupt raised in a Python ``casadi.Callback`` (e.g.
:class:`ocp.periodic.multiple_shooting.VariationalInterval`) is turned into an error the same
way. Code that reads a RuntimeError or a solver status as "this solve failed" would swallow
the interrupt and go on with another trust region, start or case.

So every interrupt is counted where it happens, before CasADi can hide it: by this module's
SIGINT handler (installed on import, see :func:`install`) and by :func:`note_interrupt` in a
Callback. Code that calls CasADi and then judges the outcome runs the call inside
:class:`reraise_interrupt`, which raises KeyboardInterrupt when the count grew meanwhile.

The other way round, a block that must not be cut in two (a study's final writes) runs inside
:class:`deferred_interrupt`: a Ctrl-C there takes effect when the block has ended.
"""
from __future__ import annotations

import functools
import signal
import threading

_count = 0
"""Interrupts seen by this process (SIGINTs and KeyboardInterrupts noted in callbacks)."""


def interrupts() -> int:
    """How many interrupts this process has seen (only ever grows)."""
    return _count


def note_interrupt() -> None:
    """Count an interrupt that CasADi is about to turn into an error (call it from a Callback
    that caught KeyboardInterrupt, then re-raise it)."""
    global _count
    _count += 1


def _on_sigint(signum, frame):
    note_interrupt()
    signal.default_int_handler(signum, frame)  # raises KeyboardInterrupt, as Python's own


def install() -> bool:
    """Count every SIGINT of this process before it raises KeyboardInterrupt as usual.

    Installed only from the main thread (the only one signals reach) and only over Python's
    default handler: a handler someone else set (an IDE's, a caller's) is left alone, and
    then only interrupts noted in callbacks are counted. Idempotent.

    Returns
    -------
    bool
        Whether this module's handler is the SIGINT handler now.
    """
    if threading.current_thread() is not threading.main_thread():
        return False
    current = signal.getsignal(signal.SIGINT)
    if current is signal.default_int_handler:
        signal.signal(signal.SIGINT, _on_sigint)
        return True
    return current is _on_sigint


class reraise_interrupt:
    """Context manager: raise KeyboardInterrupt if an interrupt was counted inside the block.

    Wrap each CasADi call whose error or status is read as an outcome (``solver(**args)``,
    an integrator call), inside the ``try`` that catches its RuntimeError or around it: on
    leaving the block, normally or with any exception other than KeyboardInterrupt, an
    interrupt counted since entering raises KeyboardInterrupt (chained to that exception).
    A KeyboardInterrupt leaving the block passes unchanged. Interrupts counted before the
    block (already handled, or seen by another caller) do not count.
    """

    def __enter__(self):
        self.start = _count
        return self

    def __exit__(self, typ, value, tb):
        if _count > self.start and not (typ is not None and issubclass(typ, KeyboardInterrupt)):
            raise KeyboardInterrupt("interrupted (inside CasADi, which reported it as a failure)") from value
        return False


class deferred_interrupt:
    """Context manager: a SIGINT inside the block is held, and delivered when the block ends.

    For a block of writes that must all happen or none (a study's final result files, each
    written atomically: Ctrl-C between two of them would leave new ``optima.csv`` beside an
    old ``summary.json``). Inside the block this process's SIGINT handler is replaced by one
    that only notes the signal; on leaving the block the first held SIGINT is handed to the
    handler that was there before (this module's counts it and raises KeyboardInterrupt, so
    a study's ``run_main`` exits 130 as for any Ctrl-C), chained to the exception leaving the
    block, if any. A KeyboardInterrupt already leaving the block passes unchanged. Every
    further SIGINT is held too: the block runs to its end, so keep it to writing.

    Holds nothing outside the main thread (signals reach only it) or when SIGINT is ignored
    or at the OS default (``SIG_IGN``/``SIG_DFL``: no Python handler would see it).
    Re-entrant: an inner block hands its SIGINT to the outer one's holder.

    Attributes
    ----------
    held : int
        SIGINTs received inside the block (so far).
    """

    def __init__(self):
        self.held = 0
        self._previous = None

    def _hold(self, signum, frame):
        self.held += 1

    def __enter__(self):
        self.held, self._previous = 0, None
        if threading.current_thread() is threading.main_thread():
            current = signal.getsignal(signal.SIGINT)
            if callable(current):
                self._previous = current
                signal.signal(signal.SIGINT, self._hold)
        return self

    def __exit__(self, typ, value, tb):
        previous, self._previous = self._previous, None
        if previous is None:
            return False
        if signal.getsignal(signal.SIGINT) == self._hold:
            signal.signal(signal.SIGINT, previous)
        if not self.held or (typ is not None and issubclass(typ, KeyboardInterrupt)):
            return False
        try:
            previous(signal.SIGINT, None)  # the held Ctrl-C, to whoever would have had it
        except KeyboardInterrupt as err:
            raise err from value
        return False


def interruptible(fn):
    """Decorator: ``fn`` runs inside :class:`reraise_interrupt`.

    For a method that calls CasADi several times and reports its failures in what it returns
    (``PeriodicSolver.solve``): an interrupt counted during any of those calls ends it with
    KeyboardInterrupt instead of a failed result or a RuntimeError.
    """
    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        with reraise_interrupt():
            return fn(*args, **kwargs)
    return wrapper


install()
