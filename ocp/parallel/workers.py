"""Side-by-side calls on objects held by spawned worker processes (and by this process).

The stiffness optimizer runs several Ipopt starts per phase and two checks per optimum; each
is a method call on an object that is expensive to build (its NLPs) and cheap to call. A
:class:`SideBySide` builds that object once in this process and once in each of ``n - 1``
spawned workers, then runs a list of calls at once: each worker takes the next call from the
front of the list as soon as it is free, and this process takes calls from the back. The
results come back in the order of the calls, whoever ran them, so a run does not depend on
the number of workers (the calls are deterministic). Every call runs with one BLAS/OpenMP thread
(:func:`one_thread`), here and in the workers: the summation order of a multithreaded BLAS
depends on its thread count, and a long Ipopt solve that MUMPS factorizes with it can end at
another local optimum (``docs/performance.md`` has a case), so a call would otherwise depend on
where it ran.

A call is ``(func, args)``: ``func(obj, *args)`` on the object of whichever process runs it,
``func`` a picklable callable (a module-level function, or an unbound method such as
``StartSolvers.attempt``, pickled by its qualified name). No call names a method by a string.

Workers are spawned, not forked: forking a process that has loaded CasADi/SUNDIALS is not
safe. Each worker ends itself when this process is gone (:func:`exit_with_parent`). If a
worker dies, the calls it had are run here again and the pool is not used any more
(``broken`` says why): a run loses time, never results.
"""
from __future__ import annotations

import collections
import multiprocessing
import os
import threading
import time
import warnings
import weakref
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from typing import Callable

from ocp.threads import one_thread, single_threaded_blas_env


def default_workers() -> int:
    """Cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def resolve_workers(workers: int) -> int:
    """Processes to use for ``workers`` (0: every core this process may use)."""
    if not (isinstance(workers, int) and workers >= 0):
        raise ValueError(f"workers must be an integer >= 0 (0: every core), got {workers!r}")
    return workers or default_workers()


def exit_with_parent(parent: int, every: float = 1.0):
    """Worker initializer: end this worker when the process ``parent`` is gone.

    A parent killed with SIGKILL cannot stop its pool; its workers would idle forever.
    """
    def watch():
        while os.getppid() == parent:
            time.sleep(every)
        os._exit(1)

    threading.Thread(target=watch, name="exit-with-parent", daemon=True).start()


class _HeldSlot:
    """What a pool worker's initializer built, for the tasks that worker runs afterwards.

    This is the one per-process state of the package's worker processes, and it cannot be
    avoided with :class:`concurrent.futures.ProcessPoolExecutor`: the executor drops the
    initializer's return value and calls each task as ``fn(*args)`` with only what was pickled
    for it, so an object built once per worker is reachable by a task only through state of an
    imported module. Only :func:`_hold` (the initializer of :func:`spawn_holding_pool`) fills it,
    once per worker; this process, which never runs that initializer, keeps it empty, and its
    own objects are passed explicitly (``SideBySide.local``).
    """

    __slots__ = ("_obj", "_full")

    def __init__(self):
        self._obj, self._full = None, False

    def fill(self, obj):
        if self._full:
            raise RuntimeError("a worker process holds one object, built once by its initializer")
        self._obj, self._full = obj, True

    def get(self):
        if not self._full:
            raise RuntimeError("no object held: call_held runs only in a worker of spawn_holding_pool")
        return self._obj

    @property
    def full(self) -> bool:
        return self._full


_HELD = _HeldSlot()  # the slot of this process (see _HeldSlot: filled in pool workers only)


def _hold(parent: int, factory: Callable, args: tuple):
    exit_with_parent(parent)
    _HELD.fill(factory(*args))


def call_held(func: Callable, args: tuple = ()):
    """Pool task: ``func(obj, *args)`` on the object this worker built (:func:`spawn_holding_pool`),
    with one BLAS/OpenMP thread (:func:`one_thread`).

    ``func`` and ``args`` are pickled with the task; the object never travels.
    """
    with one_thread():
        return func(_HELD.get(), *args)


def _ping() -> bool:
    return _HELD.full


def spawn_holding_pool(n: int, factory: Callable, args: tuple) -> tuple[ProcessPoolExecutor, list[Future]]:
    """``n`` spawned worker processes, each building ``factory(*args)`` once when it starts.

    Tasks reach that object with :func:`call_held`. Workers import numpy with a single-threaded
    BLAS (:func:`single_threaded_blas_env`) and end themselves when this process is gone
    (:func:`exit_with_parent`). ``factory`` and ``args`` must be picklable (``args`` may hold
    multiprocessing queues of the spawn context: they travel when the workers start).

    Returns
    -------
    pool : ProcessPoolExecutor
    starting : list of Future
        ``n`` futures, done once the workers built their objects (raising BrokenProcessPool if
        one could not). Every worker is started now, not on demand, so that all of them read
        the BLAS variables set here and build their objects while the caller goes on.
    """
    with single_threaded_blas_env():
        pool = ProcessPoolExecutor(n, mp_context=multiprocessing.get_context("spawn"),
                                   initializer=_hold, initargs=(os.getpid(), factory, args))
        return pool, [pool.submit(_ping) for _ in range(n)]


def _check_calls(calls) -> list[tuple[Callable, tuple]]:
    out = []
    for c in calls:
        func, args = c
        if not callable(func):
            raise TypeError(f"a SideBySide call is (callable, args), func(obj, *args); got {func!r} "
                            "(a method is given as Class.method, not by its name)")
        out.append((func, tuple(args)))
    return out


class SideBySide:
    """One object here and one in each of ``n_processes - 1`` spawned workers; calls side by side.

    Parameters
    ----------
    local : object
        This process's object; may be set after construction (workers start building theirs
        at once), before the first :meth:`run`.
    factory : callable
        Picklable; ``factory(*args)`` builds a worker's object (once, when the worker starts).
    args : tuple
        Picklable arguments of ``factory``.
    n_processes : int
        Processes that run calls, this one included (1: no workers, every call runs here).
    """

    def __init__(self, local, factory: Callable, args: tuple, n_processes: int):
        if not (isinstance(n_processes, int) and n_processes >= 1):
            raise ValueError(f"n_processes must be an integer >= 1, got {n_processes!r}")
        self.local = local
        self.n_processes = n_processes
        self.broken = ""
        self._pool = None
        self._finalizer = None
        self._starting = []
        if n_processes > 1:
            # every worker starts now: they build their objects while this process builds ``local``
            self._pool, self._starting = spawn_holding_pool(n_processes - 1, factory, args)
            self._finalizer = weakref.finalize(self, self._pool.shutdown, wait=False, cancel_futures=True)

    def wait_ready(self):
        """Block until every worker has built its object (``local`` may be set meanwhile)."""
        try:
            for f in self._starting:
                f.result()
        except BrokenProcessPool as err:
            self._lose_pool(f"worker failed to start: {err}")
        self._starting = []

    @property
    def n_workers(self) -> int:
        """Worker processes in use (0 when none, or when the pool broke)."""
        return 0 if self._pool is None else self.n_processes - 1

    def _lose_pool(self, why: str):
        if self._pool is None and self.broken:  # lost already: said once
            return
        self.broken = why
        warnings.warn(f"worker processes lost ({why}); the remaining calls run in this process", RuntimeWarning,
                      stacklevel=3)
        if self._pool is not None:
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = None

    def run(self, calls: list[tuple]) -> list:
        """Run ``calls``, side by side; results in call order.

        Parameters
        ----------
        calls : list of (callable, tuple)
            ``(func, args)``: ``func(obj, *args)`` with ``obj`` the object of the process that
            runs the call (its worker's, built once by ``factory``, or ``local``). ``func`` and
            ``args`` are pickled when a worker runs the call: ``func`` a module-level function
            or an unbound method (``Class.method``).

        The workers take the calls from the front of the list, one each at a time, the next sent
        the moment one ends (even while this process is inside a call); this process takes them
        from the back. So no process waits while a call is left, whatever the calls' durations.

        An exception raised by a call is raised here (after the other calls finished). A ``func``
        that is not callable (e.g. a method's name) is refused (TypeError) before any call runs.
        """
        calls = _check_calls(calls)
        self.wait_ready()
        results: list = [None] * len(calls)
        errors: list = [None] * len(calls)
        todo = collections.deque(range(len(calls)))
        sent: dict = {}  # call index -> Future
        lock = threading.RLock()  # a future already done runs its callback at once, in this thread
        lost: list = []  # why the pool became unusable while feeding it

        def feed(_future=None):
            # called here and by the pool's thread as a call ends: the next call goes to the free worker
            with lock:
                pool = self._pool
                while todo and pool is not None and not lost \
                        and sum(not f.done() for f in sent.values()) < self.n_workers:
                    i = todo.popleft()
                    try:
                        f = pool.submit(call_held, *calls[i])
                    except Exception as err:  # broken or shut down: this process runs the rest
                        todo.appendleft(i)
                        lost.append(f"worker died: {err}" if isinstance(err, BrokenProcessPool)
                                    else f"worker pool unusable: {err}")
                        return
                    sent[i] = f
                    f.add_done_callback(feed)

        def run_here(i):
            func, args = calls[i]
            try:
                with one_thread():
                    results[i] = func(self.local, *args)
            except Exception as err:  # raised below, after the other calls
                errors[i] = err

        feed()
        try:
            while True:
                with lock:
                    i = todo.pop() if todo else None
                if i is None:
                    break
                run_here(i)
        finally:  # an interrupt here: the workers are sent nothing more
            with lock:
                todo.clear()
        if lost:
            self._lose_pool(lost[0])
        for i in sorted(sent):
            try:
                results[i] = sent[i].result()
            except BrokenProcessPool as err:
                self._lose_pool(f"worker died: {err}")
                run_here(i)  # instead
            except Exception as err:  # a call's own error: raised below, like a local call's
                errors[i] = err
        for err in errors:
            if err is not None:
                raise err
        return results

    def close(self):
        """Stop the workers (calls then run here)."""
        if self._finalizer is not None:
            self._finalizer.detach()
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None
