"""ocp.parallel.workers.SideBySide: calls run here and in spawned workers, results in call order."""
import os

import pytest

from ocp.parallel.workers import SideBySide, call_held, resolve_workers

from tests.ocp.parallel._parallel_helper import Doubler, blas_threads, environment, failing_factory, slow_who


def test_resolve_workers():
    assert resolve_workers(3) == 3
    assert resolve_workers(0) >= 1
    with pytest.raises(ValueError, match="workers"):
        resolve_workers(-1)
    with pytest.raises(ValueError, match="n_processes"):
        SideBySide(Doubler(os.getpid()), Doubler, (os.getpid(),), 0)


def test_one_process_runs_everything_here():
    side = SideBySide(Doubler(os.getpid()), Doubler, (os.getpid(),), 1)
    assert side.n_workers == 0
    out = side.run([(Doubler.double, (i,)) for i in range(5)])
    assert [v for v, _ in out] == [0, 2, 4, 6, 8]
    assert {pid for _, pid in out} == {os.getpid()}


def test_a_call_is_a_callable_not_a_method_name():
    side = SideBySide(Doubler(os.getpid()), Doubler, (os.getpid(),), 1)
    local = side.local
    assert side.run([(slow_who, (7,))]) == [(7, os.getpid(), local.token)]
    with pytest.raises(TypeError, match="Class.method"):
        side.run([(Doubler.double, (1,)), ("double", (2,))])
    # this process holds no worker object: its calls go to ``local`` only
    with pytest.raises(RuntimeError, match="no object held"):
        call_held(Doubler.double, (1,))


@pytest.mark.slow
def test_a_worker_builds_its_object_once_and_runs_the_callables_it_is_sent():
    here = Doubler(os.getpid())
    side = SideBySide(here, Doubler, (os.getpid(),), 2)
    try:
        out = side.run([(slow_who, (i,)) for i in range(6)]) + side.run([(Doubler.who, (i,)) for i in range(6, 8)])
        out += side.run([(slow_who, (i,)) for i in range(8, 12)])
    finally:
        side.close()
    assert [x for x, _, _ in out] == list(range(12))
    tokens = {}
    for _, pid, token in out:
        tokens.setdefault(pid, set()).add(token)
    assert tokens.pop(os.getpid()) == {here.token}  # this process's calls ran on ``local``
    # one worker ran calls of each run, on the one object it built when it started
    (worker_pid, worker_tokens), = tokens.items()
    assert worker_pid != os.getpid() and len(worker_tokens) == 1 and worker_tokens != {here.token}
    assert {r for r, (_, pid, _) in enumerate(out) if pid == worker_pid} & {0, 1, 2, 3, 4, 5}
    assert {r for r, (_, pid, _) in enumerate(out) if pid == worker_pid} & {8, 9, 10, 11}


@pytest.mark.slow
def test_calls_are_shared_with_a_worker_and_come_back_in_order():
    side = SideBySide(Doubler(os.getpid()), Doubler, (os.getpid(),), 2)
    try:
        assert side.n_workers == 1
        out = side.run([(Doubler.slow_double, (i,)) for i in range(6)])
        assert [v for v, _ in out] == [0, 2, 4, 6, 8, 10]
        pids = {pid for _, pid in out}
        assert os.getpid() in pids and len(pids) == 2  # both processes did some of the work
        with pytest.raises(ZeroDivisionError):
            side.run([(Doubler.double, (1,)), (Doubler.divide, (0,)), (Doubler.double, (2,))])
        assert side.run([(Doubler.double, (4,))])[0][0] == 8  # still usable after a call's own error
    finally:
        side.close()
    assert side.n_workers == 0 and side.run([(Doubler.double, (3,))])[0] == (6, os.getpid())


@pytest.mark.slow
def test_a_worker_takes_the_next_call_while_this_process_is_inside_one():
    from tests.ocp.parallel._parallel_helper import nap

    side = SideBySide(Doubler(os.getpid()), Doubler, (os.getpid(),), 2)
    try:
        side.wait_ready()
        # the worker ends call 0 while this process is inside call 2 (taken from the back): the
        # worker is sent call 1 then, instead of waiting for this process to be free
        pids = side.run([(nap, (0.2,)), (nap, (1.0,)), (nap, (0.6,))])
        assert pids[0] != os.getpid() and pids[1] == pids[0] and pids[2] == os.getpid()
    finally:
        side.close()


@pytest.mark.slow
def test_a_dead_worker_loses_time_not_results():
    side = SideBySide(Doubler(os.getpid()), Doubler, (os.getpid(),), 2)
    try:
        with pytest.warns(RuntimeWarning, match="worker processes lost"):
            out = side.run([(Doubler.die_in_worker, (i,)) for i in range(4)])
        assert [v for v, _ in out] == [0, 2, 4, 6]
        assert {pid for _, pid in out} == {os.getpid()}
        assert side.n_workers == 0 and "died" in side.broken
    finally:
        side.close()


@pytest.mark.slow
def test_workers_that_cannot_start_leave_the_calls_here():
    with pytest.warns(RuntimeWarning, match="failed to start"):
        side = SideBySide(Doubler(os.getpid()), failing_factory, (), 2)
        side.wait_ready()
    assert side.n_workers == 0 and "failed to start" in side.broken
    assert side.run([(Doubler.double, (5,))]) == [(10, os.getpid())]


def test_held_workers_start_with_a_single_threaded_blas(monkeypatch):
    """spawn_holding_pool sets the BLAS thread variables itself while its workers start (the
    sweep's pool relies on it) and leaves this process's as they were."""
    from ocp.parallel.workers import spawn_holding_pool
    from ocp.threads import BLAS_THREAD_VARIABLES
    for v in BLAS_THREAD_VARIABLES:
        monkeypatch.delenv(v, raising=False)
    pool, starting = spawn_holding_pool(1, Doubler, (os.getpid(),))
    try:
        env = pool.submit(call_held, environment, (BLAS_THREAD_VARIABLES,)).result(timeout=300)
    finally:
        pool.shutdown(wait=True)
    assert env == {v: "1" for v in BLAS_THREAD_VARIABLES}
    assert not any(v in os.environ for v in BLAS_THREAD_VARIABLES)


@pytest.mark.parametrize("n_processes", [1, 2])
def test_every_call_runs_with_one_blas_thread_including_casadis_openblas(monkeypatch, n_processes):
    """A call's result must not depend on the process that ran it: a multithreaded BLAS sums in
    another order, and a long Ipopt solve then can end elsewhere. So every call sees one thread
    in every OpenBLAS loaded, CasADi's copy for MUMPS included (threadpoolctl does not know its
    name by itself), wherever it runs and whatever the environment asked for."""
    monkeypatch.setenv("OPENBLAS_NUM_THREADS", "2")  # what a caller's environment may say
    side = SideBySide(Doubler(os.getpid()), Doubler, (os.getpid(),), n_processes)
    try:
        counts = side.run([(blas_threads, (i,)) for i in range(3)])
    finally:
        side.close()
    for c in counts:
        assert any(name.startswith("libcasadi-tp-openblas") for name in c), c
        assert set(c.values()) == {1}, c
