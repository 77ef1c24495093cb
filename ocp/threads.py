"""One BLAS/OpenMP thread around the solves whose floating-point result must not depend on the
process that runs them.

A long Ipopt solve whose KKT systems MUMPS factorizes with a multithreaded BLAS sums in another
order with another thread count, and can end at another local optimum (``docs/performance.md``
has a case). The periodic NLPs, identification's NLP, every side-by-side call
(``ocp.parallel.workers``) and every study run inside :func:`one_thread`.
"""
from __future__ import annotations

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
