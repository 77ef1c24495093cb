"""Ctrl-C inside CasADi stops the run: a KeyboardInterrupt that CasADi turns into a
solver or integrator error is raised again as KeyboardInterrupt (:mod:`ocp.interrupt`), never
reported as a failed solve, check or simulation."""
import os
import signal
import threading
import time

import pytest

from dynamics import Conventions, build_model
from dynamics.equations import PARAM_NAMES
from ocp import interrupt
from ocp.periodic.multiple_shooting import VariationalInterval
from ocp.periodic.problem import refine_by_shooting, shooting_solver
from ocp.simulate.shooting import ShootingOptions, Simulator

R3 = dict(zip(PARAM_NAMES, (33.92, 8.0, 1410.0, 21.0)))


@pytest.fixture(scope="module")
def model():
    return build_model(Conventions.reading("literal"))


def _interrupt(self, arg):
    raise KeyboardInterrupt


def test_reraise_interrupt_raises_only_for_an_interrupt_counted_inside_it():
    interrupt.note_interrupt()  # counted before: not this block's
    with interrupt.reraise_interrupt():
        pass
    with pytest.raises(KeyboardInterrupt) as info:
        with interrupt.reraise_interrupt():
            interrupt.note_interrupt()
            raise RuntimeError("CasADi's report of it")
    assert isinstance(info.value.__cause__, RuntimeError)
    with pytest.raises(KeyboardInterrupt):
        with interrupt.reraise_interrupt():
            interrupt.note_interrupt()  # a solver that returned a failure status instead of raising


def test_the_sigint_handler_is_installed(sigint_handled):
    assert signal.getsignal(signal.SIGINT) is interrupt._on_sigint
    assert interrupt.install()


def test_interrupt_in_the_shooting_callback_leaves_the_solve_as_keyboard_interrupt(model, monkeypatch):
    solver = shooting_solver(model)
    monkeypatch.setattr(VariationalInterval, "evaluate", _interrupt)
    # without the count, Ipopt ends with NonIpopt_Exception_Thrown: a "failed" result, and the run went on
    with pytest.raises(KeyboardInterrupt):
        solver.solve(**R3, guess="harmonic")


def test_interrupt_in_the_shooting_callback_leaves_the_refinement_as_keyboard_interrupt(model, monkeypatch):
    solver = shooting_solver(model)
    cycle = solver.solve(**R3, guess="harmonic", check=False)
    assert cycle.success
    monkeypatch.setattr(VariationalInterval, "evaluate", _interrupt)
    with pytest.raises(KeyboardInterrupt):
        refine_by_shooting(model, cycle, tol=1e-300, solver=solver)  # no cycle is within tol: it re-solves


def test_sigint_during_cvodes_is_a_keyboard_interrupt_not_a_failed_simulation(model, sigint_handled):
    sim = Simulator(model, ShootingOptions(n_wingbeats=4000, n_average=10, rtol=1e-12, atol=1e-12,
                                           max_num_steps=10**8))
    timer = threading.Timer(0.5, os.kill, (os.getpid(), signal.SIGINT))
    tic = time.perf_counter()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt) as info:
            sim.run(*R3.values())
    finally:
        timer.cancel()
    assert time.perf_counter() - tic < 30
    # raised again from CasADi's RuntimeError: the interrupt arrived inside CVODES
    assert isinstance(info.value.__cause__, RuntimeError)


# --- deferred_interrupt: a block of writes runs to its end, then Ctrl-C takes effect --------
def test_a_sigint_outside_deferred_interrupt_raises_at_once(sigint_handled, signal_self):
    steps = []
    with pytest.raises(KeyboardInterrupt):
        signal_self()
        steps.append("after the signal")
    assert steps == []  # the control of the next test: here nothing after the signal ran


def test_deferred_interrupt_completes_the_block_then_raises_keyboard_interrupt(sigint_handled, signal_self):
    before = interrupt.interrupts()
    steps = []
    with pytest.raises(KeyboardInterrupt):
        with interrupt.deferred_interrupt() as held:
            signal_self()
            steps.append("after the first signal")
            signal_self()  # a second Ctrl-C is held too
            steps.append("end of the block")
        steps.append("after the block")  # never: the interrupt comes as the block ends
    assert steps == ["after the first signal", "end of the block"]
    assert held.held == 2
    assert interrupt.interrupts() == before + 1  # counted once, by this module's handler, when delivered
    assert signal.getsignal(signal.SIGINT) is interrupt._on_sigint  # the handler is back


def test_deferred_interrupt_without_a_sigint_changes_nothing(sigint_handled):
    before = interrupt.interrupts()
    with interrupt.deferred_interrupt() as held:
        assert signal.getsignal(signal.SIGINT) is not interrupt._on_sigint  # holding
    assert held.held == 0 and interrupt.interrupts() == before
    assert signal.getsignal(signal.SIGINT) is interrupt._on_sigint


def test_deferred_interrupt_chains_an_error_of_the_block_and_nests(sigint_handled, signal_self):
    with pytest.raises(KeyboardInterrupt) as info:
        with interrupt.deferred_interrupt():
            signal_self()
            raise OSError("disk full")
    assert isinstance(info.value.__cause__, OSError)
    steps = []
    with pytest.raises(KeyboardInterrupt):
        with interrupt.deferred_interrupt() as outer:
            with interrupt.deferred_interrupt() as inner:
                signal_self()
            steps.append("the inner block handed it to the outer one")
    assert steps == ["the inner block handed it to the outer one"] and inner.held == outer.held == 1
    assert signal.getsignal(signal.SIGINT) is interrupt._on_sigint


def test_deferred_interrupt_holds_nothing_where_sigint_is_ignored(signal_self):
    before = signal.getsignal(signal.SIGINT)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # a background job's
    try:
        with interrupt.deferred_interrupt() as held:
            assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
            signal_self()
        assert held.held == 0
    finally:
        signal.signal(signal.SIGINT, before)
