"""The package's limits on BLAS/OpenMP threads, in two scopes.

- :func:`one_thread`, a context of this process: around the solves whose floating-point result
  must not depend on the process that runs them. A long Ipopt solve whose KKT systems MUMPS
  factorizes with a multithreaded BLAS sums in another order with another thread count, and can
  end at another local optimum (``docs/performance.md`` has a case). The periodic NLPs,
  identification's NLP, every side-by-side call (``ocp.parallel.workers``) and every study run
  inside it.
- :func:`single_threaded_blas_env`, the environment worker processes are spawned with: their
  BLAS starts with one thread, for all they do, inside a call or not (a multithreaded BLAS in
  every worker spins on a loaded machine).
"""
from __future__ import annotations

import contextlib
import glob
import os

import threadpoolctl


class CasadiOpenBLAS(threadpoolctl.OpenBLASController):
    """threadpoolctl's OpenBLAS controller for the copy CasADi ships for Ipopt's MUMPS
    (``libcasadi-tp-openblas``), whose file name threadpoolctl does not know."""

    filename_prefixes = ("libcasadi-tp-openblas",)


# once per process (a module is imported once): threadpoolctl then limits CasADi's OpenBLAS too
threadpoolctl.register(CasadiOpenBLAS)


def one_thread():
    """Context: BLAS (numpy's and CasADi's OpenBLAS) and OpenMP limited to one thread in this
    process while it is open.

    The solves and calls of the module docstring run inside it, so that their floating-point
    results do not depend on the process (or the thread count its environment gave it) that
    ran them. CasADi's OpenBLAS is loaded with its Ipopt plugin; where
    CasADi ships it and it is not loaded yet, the plugin is loaded first, so that a call that
    builds its first Ipopt solver is limited too (threadpoolctl limits only libraries loaded
    when the context opens).
    """
    import casadi

    controller = threadpoolctl.ThreadpoolController()
    if not any(isinstance(c, CasadiOpenBLAS) for c in controller.lib_controllers):
        shipped = glob.glob(os.path.join(os.path.dirname(casadi.__file__), "libcasadi-tp-openblas*"))
        if shipped:
            casadi.load_nlpsol("ipopt")
            controller = threadpoolctl.ThreadpoolController()
    return controller.limit(limits=1)


BLAS_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


@contextlib.contextmanager
def single_threaded_blas_env():
    """Context: the BLAS thread variables (:data:`BLAS_THREAD_VARIABLES`) set to 1, unless set,
    while worker processes are spawned; restored after.

    Spawned workers read them when they import numpy, so each worker's BLAS has one thread for
    its whole life: a multithreaded BLAS in every worker spins on a loaded machine, and a small
    least-squares fit then runs many times slower.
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
