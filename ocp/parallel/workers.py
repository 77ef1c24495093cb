"""Side-by-side calls on objects held by spawned worker processes (and by this process).

The stiffness optimizer runs several Ipopt starts per phase and two checks per optimum; each
is a method call on an object that is expensive to build (its NLPs) and cheap to call. A
:class:`SideBySide` builds that object once in this process and once in each of ``n - 1``
spawned workers, then runs a list of calls at once: while fewer than ``n - 1`` calls are
in the workers, the next call goes to a worker, otherwise this process runs it itself. The
results come back in the order of the calls, whoever ran them, so a run does not depend on
the number of workers (the calls are deterministic).

Workers are spawned, not forked: forking a process that has loaded CasADi/SUNDIALS is not
safe. Each worker ends itself when this process is gone (:func:`exit_with_parent`). If a
worker dies, the calls it had are run here again and the pool is not used any more
(``broken`` says why): a run loses time, never results.
"""
from __future__ import annotations

import contextlib
import multiprocessing
import os
import threading
import time
import warnings
import weakref
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from typing import Callable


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


BLAS_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


@contextlib.contextmanager
def single_threaded_blas_env():
    """Set the BLAS thread variables to 1 (unless set) while worker processes start.

    A multithreaded BLAS in every worker spins on a loaded machine: a sweep case's small
    least-squares Fourier fit ran ~10x slower (measured 53 ms vs 8 ms). Spawned workers read these variables when they import numpy.
    """
    saved = {v: os.environ.get(v) for v in BLAS_THREAD_VARIABLES}
    for v in BLAS_THREAD_VARIABLES:
        os.environ.setdefault(v, "1")
    try:
        yield
    finally:
        for v, old in saved.items():
            if old is None:
                os.environ.pop(v, None)
            else:
                os.environ[v] = old


def exit_with_parent(parent: int, every: float = 1.0):
    """Worker initializer: end this worker when the process ``parent`` is gone.

    A parent killed with SIGKILL cannot stop its pool; its workers would idle forever.
    """
    def watch():
        while os.getppid() == parent:
            time.sleep(every)
        os._exit(1)

    threading.Thread(target=watch, name="exit-with-parent", daemon=True).start()


def _worker_init(parent: int, factory: Callable, args: tuple):
    exit_with_parent(parent)
    _worker_init.held = factory(*args)  # per-process slot, set only inside pool workers


def _worker_call(name: str, args: tuple):
    return getattr(_worker_init.held, name)(*args)


def _ping() -> bool:
    return hasattr(_worker_init, "held")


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
            with single_threaded_blas_env():
                self._pool = ProcessPoolExecutor(n_processes - 1, mp_context=multiprocessing.get_context("spawn"),
                                                 initializer=_worker_init, initargs=(os.getpid(), factory, args))
                # start every worker now: they build their objects while this process builds ``local``
                self._starting = [self._pool.submit(_ping) for _ in range(n_processes - 1)]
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
        self.broken = why
        warnings.warn(f"worker processes lost ({why}); the remaining calls run in this process", RuntimeWarning,
                      stacklevel=3)
        if self._pool is not None:
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = None

    def run(self, calls: list[tuple]) -> list:
        """Run ``calls`` (each ``(method name, args tuple)``), side by side; results in call order.

        An exception raised by a call is raised here (after the other calls finished).
        """
        self.wait_ready()
        results: list = [None] * len(calls)
        errors: list = [None] * len(calls)
        inflight: dict = {}
        todo = list(range(len(calls)))

        def collect(i, f):
            try:
                results[i] = f.result()
            except BrokenProcessPool as err:
                self._lose_pool(f"worker died: {err}")
                todo.append(i)  # run here instead
            except Exception as err:  # a call's own error: raised below, like a local call's
                errors[i] = err

        while todo or inflight:
            if todo and self._pool is not None and len(inflight) < self.n_workers:
                i = todo.pop(0)
                try:
                    inflight[i] = self._pool.submit(_worker_call, calls[i][0], tuple(calls[i][1]))
                except (BrokenProcessPool, RuntimeError) as err:
                    self._lose_pool(f"worker pool unusable: {err}")
                    todo.insert(0, i)
                continue
            if todo:
                i = todo.pop(0)
                try:
                    results[i] = getattr(self.local, calls[i][0])(*calls[i][1])
                except Exception as err:
                    errors[i] = err
                for j, f in list(inflight.items()):
                    if f.done():
                        collect(j, inflight.pop(j))
                continue
            j = next(iter(inflight))
            collect(j, inflight.pop(j))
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
