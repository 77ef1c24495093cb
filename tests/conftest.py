"""Fixtures shared across the test packages."""
import os
import signal
import time

import pytest

from ocp import interrupt


@pytest.fixture
def sigint_handled():
    """Python's own SIGINT handler with ocp.interrupt's over it, the previous handler restored after:
    a process started in the background by a non-interactive shell has SIGINT ignored, and Python
    then keeps it ignored."""
    before = signal.getsignal(signal.SIGINT)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    interrupt.install()
    yield
    signal.signal(signal.SIGINT, before)


def _signal_self():
    os.kill(os.getpid(), signal.SIGINT)
    time.sleep(0.05)  # Python runs the handler at the next bytecode: it has had every chance


@pytest.fixture
def signal_self():
    """A function that sends this process SIGINT and returns once its handler has had the chance to run."""
    return _signal_self
