"""A picklable object for the SideBySide tests (importable by spawned workers)."""
import os
import time


class Doubler:
    def __init__(self, parent: int):
        self.parent = parent

    def double(self, x):
        return 2 * x, os.getpid()

    def slow_double(self, x):
        time.sleep(0.2)
        return 2 * x, os.getpid()

    def divide(self, x):
        return 1 / x

    def die_in_worker(self, x):
        if os.getpid() != self.parent:
            os._exit(3)
        return 2 * x, os.getpid()


def failing_factory():
    raise RuntimeError("this worker cannot build its object")
