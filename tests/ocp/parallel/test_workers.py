"""ocp.parallel.workers.SideBySide: calls run here and in spawned workers, results in call order."""
import os

import pytest

from ocp.parallel.workers import SideBySide, resolve_workers

from tests.ocp.parallel._parallel_helper import Doubler, failing_factory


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
    out = side.run([("double", (i,)) for i in range(5)])
    assert [v for v, _ in out] == [0, 2, 4, 6, 8]
    assert {pid for _, pid in out} == {os.getpid()}


@pytest.mark.slow
def test_calls_are_shared_with_a_worker_and_come_back_in_order():
    side = SideBySide(Doubler(os.getpid()), Doubler, (os.getpid(),), 2)
    try:
        assert side.n_workers == 1
        out = side.run([("slow_double", (i,)) for i in range(6)])
        assert [v for v, _ in out] == [0, 2, 4, 6, 8, 10]
        pids = {pid for _, pid in out}
        assert os.getpid() in pids and len(pids) == 2  # both processes did some of the work
        with pytest.raises(ZeroDivisionError):
            side.run([("double", (1,)), ("divide", (0,)), ("double", (2,))])
        assert side.run([("double", (4,))])[0][0] == 8  # still usable after a call's own error
    finally:
        side.close()
    assert side.n_workers == 0 and side.run([("double", (3,))])[0] == (6, os.getpid())


@pytest.mark.slow
def test_a_dead_worker_loses_time_not_results():
    side = SideBySide(Doubler(os.getpid()), Doubler, (os.getpid(),), 2)
    try:
        with pytest.warns(RuntimeWarning, match="worker processes lost"):
            out = side.run([("die_in_worker", (i,)) for i in range(4)])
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
    assert side.run([("double", (5,))]) == [(10, os.getpid())]
