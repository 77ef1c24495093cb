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
