"""A picklable object for the SideBySide tests (importable by spawned workers)."""
import os
import time
import uuid


class Doubler:
    def __init__(self, parent: int):
        self.parent = parent
        self.token = uuid.uuid4().hex  # a new one each time a Doubler is built

    def who(self, x):
        return x, os.getpid(), self.token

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


def slow_who(obj: Doubler, x):
    """A module-level call: ``obj`` is the Doubler of the process that runs it."""
    time.sleep(0.2)
    return obj.who(x)


def environment(obj, names):
    """The values of the environment variables ``names`` in the process that runs it (None: unset)."""
    return {n: os.environ.get(n) for n in names}


def blas_threads(obj, _=None):
    """The thread counts of the OpenBLAS copies loaded in the process that runs it (CasADi's,
    loaded by building an Ipopt solver here, and numpy's), by file name."""
    import casadi as ca
    from threadpoolctl import threadpool_info

    x = ca.MX.sym("x")
    ca.nlpsol("s", "ipopt", {"x": x, "f": x ** 2}, {"print_time": False, "ipopt.print_level": 0})(x0=1.0)
    return {os.path.basename(d["filepath"]): d["num_threads"] for d in threadpool_info()
            if d["internal_api"] == "openblas"}


def nap(obj, seconds):
    """Sleep ``seconds`` in the process that runs it; its pid."""
    time.sleep(seconds)
    return os.getpid()
