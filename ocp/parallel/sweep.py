"""Parameter sweeps of transients from rest, resumable, in this process, a local pool or on dask.

A sweep is a list of cases ``(k_r, k_d, k_s, C_in)`` (:mod:`ocp.parallel.grid`), each a shooting
transient whose cycle means and amplitudes make one CSV row. Rows are appended and flushed as
cases finish (:class:`ocp.parallel.store.SweepStore`), keyed by their exact parameter tuple, so
a killed sweep restarted on the same file computes only the missing cases. The model is sent
to every worker (process, or thread of a dask worker) as its ``dynamics.ModelSpec``
(conventions and morphology) and rebuilt there by ``spec.build()`` (deterministic, so every
worker integrates the same model); the integrator (:class:`ocp.simulate.rk4.SweepSimulator`)
is built once per worker with the coefficients as parameters. ``<stem>.model.json`` beside the
CSV records that spec, and a file computed with another one is not resumed.
"""
from __future__ import annotations

import functools
import math
import multiprocessing
import queue
import threading
import time
from collections.abc import Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import asdict, dataclass
from pathlib import Path

from dynamics import Model, ModelSpec
from ocp.interrupt import reraise_interrupt
from ocp.parallel.grid import KEY_COLUMNS, RESULT_COLUMNS, SweepGrid
from ocp.parallel.progress import Progress
from ocp.parallel.store import SweepStore, model_record
from ocp.parallel.workers import call_held, default_workers, spawn_holding_pool
from ocp.simulate.rk4 import SweepOptions, SweepSimulator
from ocp.simulate.shooting import SimulationResult, Simulator, check_params
from ocp.status import Status, finite_outcome


def result_row(key: Sequence[float], res: SimulationResult) -> dict:
    """CSV row of a simulated case; numbers are NaN unless the result succeeded.

    "ok" only with every result column finite: a success whose row would hold a NaN (any
    simulator's) is written as "failed: <column> is not finite", since the store takes an
    "ok" row with a blank for an unfinished case and would compute it again on every resume.
    """
    row = dict(zip(KEY_COLUMNS, (float(v) for v in key)))
    vals = dict(zip(RESULT_COLUMNS, (float(v) for v in (
        res.L, res.PL, math.degrees(res.stroke_amp), math.degrees(res.rotation_amp),
        math.degrees(res.deviation_min), math.degrees(res.deviation_max)))))
    status = res.status
    if res.success:
        outcome = finite_outcome(vals)
        status = res.status if outcome.ok else str(outcome)
    ok = Status.parse(status) is Status.OK
    row.update({c: (v if ok else math.nan) for c, v in vals.items()})
    row.update(region="", status=status)
    return row


def failed_row(key: Sequence[float], status: str) -> dict:
    row = dict(zip(KEY_COLUMNS, (float(v) for v in key)))
    row.update({c: math.nan for c in RESULT_COLUMNS})
    row.update(region="", status=status)
    return row


def case_row(simulator: Simulator, key: Sequence[float]) -> dict:
    """One CSV row (dict over :data:`ocp.parallel.grid.COLUMNS`, region blank) of the case
    ``key = (k_r, k_d, k_s, C_in)`` run by ``simulator``.

    Never raises for a failing case: an exception becomes the row's status.
    """
    k_r, k_d, k_s, C_in = (float(v) for v in key)
    try:
        with reraise_interrupt():  # Ctrl-C must stop the sweep, not fail one case
            res = simulator.run(k_s, k_r, k_d, C_in)
    except Exception as err:  # a case must not stop the sweep; its row says why
        msg = str(err).strip().splitlines()
        return failed_row(key, f"failed: {type(err).__name__}: {msg[-1] if msg else ''}")
    return result_row(key, res)


@functools.lru_cache(maxsize=8)
def _worker_simulator(options: SweepOptions, spec: ModelSpec, thread: int) -> SweepSimulator:
    """The simulator of one worker thread and model: built on first use, then reused.

    Cached per thread because a CasADi Function's work memory is not shared safely
    between threads (dask workers may run several threads in one process).
    """
    return SweepSimulator(spec.build(), options)


def run_chunk(options: SweepOptions, keys: Sequence[Sequence[float]],
              spec: ModelSpec | None = None, send=None) -> tuple[list[dict], bool]:
    """Rows of ``keys`` by this worker's simulator (what executors ship to workers),
    and whether the simulator runs compiled code.

    The model is ``spec.build()`` (default ``ModelSpec()``: ``Conventions()``, the fruit
    fly): a model travels as its spec, small, frozen and picklable, and is rebuilt once per
    worker. ``send``, if given, is called with each row as soon as it is computed, before the
    next case runs (a local pool worker's :meth:`_RowSender.run_chunk`); the rows are returned
    all the same.
    """
    spec = spec if spec is not None else ModelSpec()
    if not isinstance(spec, ModelSpec):
        raise TypeError(f"run_chunk: spec must be a dynamics.ModelSpec, got {type(spec).__name__}")
    sim = _worker_simulator(options, spec, threading.get_ident())
    rows = []
    for row in case_rows(sim, keys):
        rows.append(row)
        if send is not None:
            # each finished case goes to the parent now, not with its chunk: a kill of the
            # sweep then loses only the cases still running
            send(row)
    return rows, sim.compiled


BATCH = 25
"""Cases per compiled call of a batched simulator (:meth:`SweepSimulator.run_many`): large
enough that the call, not Python, is the cost; small enough that a killed sweep loses little."""


def case_rows(simulator: Simulator, keys: Sequence[Sequence[float]], batch: int = BATCH):
    """Rows of ``keys`` (:func:`case_row` each), ``batch`` cases per call where the simulator
    integrates batches in one compiled call (``SweepSimulator.batched``); yields each row.

    Equal to :func:`case_row` case by case (the same samples and formulas; tested). A batch
    that raises is redone case by case, so a failing case is still only its own row.
    """
    if not getattr(simulator, "batched", False):
        for k in keys:
            yield case_row(simulator, k)
        return
    for i in range(0, len(keys), batch):
        block = keys[i:i + batch]
        try:
            with reraise_interrupt():
                results = simulator.run_many([(k[2], k[0], k[1], k[3]) for k in block], batch=batch)
        except Exception:  # noqa: BLE001 - each case then says what failed, in its own row
            yield from (case_row(simulator, k) for k in block)
            continue
        yield from (result_row(k, r) for k, r in zip(block, results))


class _RowSender:
    """What a local pool worker holds (``ocp.parallel.workers.spawn_holding_pool``): the queue
    on which it sends the parent each row as it finishes."""

    def __init__(self, row_queue):
        # rows are also returned with their chunk, so an unread row may be lost at exit: never
        # block a worker's exit on the queue
        row_queue.cancel_join_thread()
        self.row_queue = row_queue

    def run_chunk(self, options: SweepOptions, keys: Sequence[Sequence[float]],
                  spec: ModelSpec | None = None) -> tuple[list[dict], bool]:
        """:func:`run_chunk`, each row also sent on the queue as it finishes."""
        return run_chunk(options, keys, spec, send=self.row_queue.put)



@dataclass
class SweepReport:
    """What one call of :func:`run_sweep` did.

    Attributes
    ----------
    n_cases : int
        Cases of the grid.
    n_resumed : int
        Cases already in the CSV, not recomputed.
    n_computed : int
        Cases computed by this call.
    n_failed : int
        Failed cases among the grid's rows (any run).
    wall_time : float
        Seconds spent by this call computing [s].
    complete : bool
        Every case of the grid has a row.
    compiled : bool or None
        Whether the RK4 scheme ran compiled (None: not known, e.g. remote workers).
    """

    n_cases: int
    n_resumed: int
    n_computed: int
    n_failed: int
    wall_time: float
    complete: bool
    executor: str
    workers: int
    compiled: bool | None = None

    def as_dict(self) -> dict:
        return asdict(self)


def run_sweep(cases: SweepGrid | Sequence[Sequence[float]], path: Path | str,
              options: SweepOptions | None = None, *, workers: int | None = None,
              executor: str = "local", scheduler=None, max_cases: int | None = None,
              chunk_size: int | None = None, progress: bool | None = None, stream=None,
              model: Model | None = None, spec: ModelSpec | None = None) -> SweepReport:
    """Compute the cases missing from the CSV at ``path`` and append their rows.

    Parameters
    ----------
    cases : SweepGrid or sequence of (k_r, k_d, k_s, C_in)
    path : path of ``sweep.csv`` (created, or resumed when it exists)
    options : SweepOptions
    workers : int, optional
        Local processes (default: the usable cores; 1 runs in this process). Ignored by
        the dask executor, which uses the cluster's workers.
    executor : {"local", "dask"}
    scheduler : str or distributed.Client, optional
        dask only: the scheduler's address (``tcp://host:8786``) or a connected Client.
    max_cases : int, optional
        Stop after computing this many cases (the rest stays missing, for a later call).
    chunk_size : int, optional
        Cases per task (default: enough tasks to balance the workers, at most 50 a task;
        on dask, 1 a task for the error-controlled schemes, whose cases are slow). Local
        workers send each finished row at once, whatever the chunk, and every row is
        written and flushed as it arrives.
    progress : bool, optional
        Draw a progress bar (:class:`Progress`, tqdm) on ``stream`` (default stderr).
        Default: only when that stream is a terminal.
    model : dynamics.Model, optional
        The model of every case (default ``build_model()``), or give
    spec : dynamics.ModelSpec, optional
        the model as its spec (not both). Workers, and this process, rebuild it from its
        spec (see :func:`run_chunk`). A CSV computed with another model is refused
        (ValueError; see :class:`SweepStore`).

    Returns
    -------
    SweepReport
        A failed case is a row with its status, never an exception; the region column is
        left blank (``studies.regions.finish_regions`` fills it).
    """
    options = options or SweepOptions()
    keys = cases.cases() if isinstance(cases, SweepGrid) else [tuple(float(v) for v in k) for k in cases]
    for k in keys:
        if len(k) != 4:
            raise ValueError(f"a case is (k_r, k_d, k_s, C_in), got {k!r}")
        check_params(k[2], k[0], k[1], k[3])
    if executor not in ("local", "dask"):
        raise ValueError(f"executor must be 'local' or 'dask', got {executor!r}")
    if executor == "dask" and scheduler is None:
        raise ValueError("the dask executor needs a scheduler address (--scheduler tcp://HOST:PORT)")
    if max_cases is not None and max_cases < 0:
        raise ValueError(f"max_cases must be >= 0, got {max_cases}")
    keys = list(dict.fromkeys(keys))  # a grid given twice is one case
    if model is not None and spec is not None and ModelSpec.of(model) != spec:
        raise ValueError("run_sweep: give the model or its spec, not two different models")
    spec = spec if spec is not None else (ModelSpec.of(model) if model is not None else ModelSpec())
    if not isinstance(spec, ModelSpec):
        raise TypeError(f"run_sweep: spec must be a dynamics.ModelSpec, got {type(spec).__name__}")
    store = SweepStore(path, model=model_record(spec))
    todo = [k for k in keys if k not in store.done]
    n_resumed = len(keys) - len(todo)
    if max_cases is not None:
        todo = todo[:max_cases]
    workers = default_workers() if workers is None else int(workers)
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    bar = Progress(len(keys), n_resumed, stream=stream, enabled=progress)
    tic = time.perf_counter()
    compiled = None
    if todo:
        if executor == "dask":
            workers, compiled = _dask_run(todo, options, spec, scheduler, store, bar, chunk_size)
        elif workers == 1:
            # the workers' simulator, so that a run does not depend on the number of workers
            sim = _worker_simulator(options, spec, threading.get_ident())
            compiled = sim.compiled
            for row in case_rows(sim, todo):
                if store.append(row):
                    bar.update()
        else:
            compiled = _pool_run(todo, options, spec, workers, store, bar, chunk_size)
    bar.close()
    wall = time.perf_counter() - tic
    rows = store.rows(keys)
    n_failed = sum(1 for r in rows if r["status"] != "ok")
    return SweepReport(len(keys), n_resumed, len(todo), n_failed, wall, len(rows) == len(keys),
                       executor, workers, compiled)


def _chunks(todo: list, slots: int, chunk_size: int | None, cap: int = 50) -> list[list]:
    size = chunk_size or max(1, min(cap, len(todo) // (8 * slots)))
    return [todo[i:i + size] for i in range(0, len(todo), size)]


def _pool_run(todo, options, spec, workers, store, bar, chunk_size):
    """Local processes, one simulator each; a bounded number of chunks in flight.

    Workers are spawned, not forked, so that they import numpy with a single-threaded BLAS
    whatever the parent imported (``spawn_holding_pool`` starts them under
    :func:`ocp.threads.single_threaded_blas_env`).
    """
    chunks = _chunks(todo, workers, chunk_size)
    ctx = multiprocessing.get_context("spawn")
    row_queue = ctx.Queue()

    def arrived():
        # every row a worker has sent so far (rows of a chunk in flight included)
        out = []
        while True:
            try:
                out.append(row_queue.get_nowait())
            except queue.Empty:
                return out

    def first_done(fs):
        # wake up often: rows arrive one by one, before their chunk completes
        return wait(fs, timeout=0.2, return_when=FIRST_COMPLETED)[0]

    before = set(multiprocessing.active_children())
    try:
        pool, _ = spawn_holding_pool(workers, _RowSender, (row_queue,))  # each worker started single-threaded
        try:
            compiled = _drain(chunks, lambda c: pool.submit(call_held, _RowSender.run_chunk, (options, c, spec)),
                              4 * workers, store, bar, first_done, arrived)
            pool.shutdown(wait=True)
        except BaseException:
            _stop_pool(pool, before)
            raise
        return compiled
    finally:
        row_queue.close()
        row_queue.cancel_join_thread()


def _stop_pool(pool: ProcessPoolExecutor, before: set):
    """End ``pool`` now (Ctrl-C, or an error): its queued chunks cancelled, its workers terminated.

    Waiting for the chunks in flight would delay the exit by their cases, whose rows are not
    stored anyway (they are computed again on resume); and a worker still starting when this
    process exits fails on its vanished queue, printing a traceback after the study's one-line
    message. The pool's workers are the children started since ``before``.
    """
    pool.shutdown(wait=False, cancel_futures=True)
    mine = [p for p in multiprocessing.active_children() if p not in before]
    for p in mine:
        p.terminate()
    for p in mine:
        p.join(timeout=10)
    # the pool's manager thread, seeing its workers gone, winds down: wait for it here, or its
    # closing races the interpreter's exit hook (an "OSError: Bad file descriptor" on stderr)
    pool.shutdown(wait=True)


def _dask_run(todo, options, spec, scheduler, store, bar, chunk_size) -> tuple[int, bool]:
    try:
        import distributed
    except ImportError:
        raise ValueError("the dask executor needs dask.distributed: pip install 'wingbeat[dask]'") from None
    client = scheduler if isinstance(scheduler, distributed.Client) else distributed.Client(scheduler)
    try:
        slots = max(1, sum(client.nthreads().values()))
        # a dask task returns its rows only when done: one slow (error-controlled) case a task,
        # so that a killed sweep loses only the cases running
        chunks = _chunks(todo, slots, chunk_size, cap=50 if options.scheme == "rk4" else 1)
        seq = distributed.as_completed()

        def submit(c):
            fut = client.submit(run_chunk, options, c, spec, pure=False)
            seq.add(fut)
            return fut

        def first_done(fs):
            return {next(seq)}

        compiled = _drain(chunks, submit, 4 * slots, store, bar, first_done)
    finally:
        if client is not scheduler:
            client.close()
    return slots, compiled


def _drain(chunks, submit, in_flight, store, bar, first_done, arrived=None):
    """Keep ``in_flight`` chunks submitted; write each row as it arrives.

    ``first_done(running)`` waits for (some of) the running futures and returns those done
    (possibly none, if it has a timeout); ``arrived()``, if given, returns the rows the
    workers have sent since the last call, ahead of their chunks. A chunk's result
    holds all its rows again, so that none is lost if the queue drops one; a row already
    stored is not written twice. Returns whether every worker ran compiled code.
    """
    pending = iter(chunks)
    running = set()
    compiled = True

    def store_rows(rows):
        for row in rows:
            if store.append(row):
                bar.update()

    for c in pending:
        running.add(submit(c))
        if len(running) >= in_flight:
            break
    while running:
        done = first_done(running)
        if arrived is not None:
            store_rows(arrived())
        for fut in done:
            running.discard(fut)
            rows, chunk_compiled = fut.result()
            compiled = compiled and chunk_compiled
            store_rows(rows)
            nxt = next(pending, None)
            if nxt is not None:
                running.add(submit(nxt))
    return compiled
