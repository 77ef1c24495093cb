"""ocp.threads.one_thread: one thread in every OpenBLAS while it is open, CasADi's included."""
import glob
import os

import casadi as ca
from threadpoolctl import threadpool_info

from ocp.threads import one_thread


def _openblas_threads() -> dict:
    return {os.path.basename(d["filepath"]): d["num_threads"] for d in threadpool_info()
            if d["internal_api"] == "openblas"}


def _solve():
    x = ca.MX.sym("x")
    ca.nlpsol("s", "ipopt", {"x": x, "f": x ** 2}, {"print_time": False, "ipopt.print_level": 0})(x0=1.0)


def test_one_thread_limits_casadis_openblas_and_gives_the_counts_back():
    _solve()  # Ipopt's plugin (and the OpenBLAS CasADi ships for MUMPS) loaded before
    before = _openblas_threads()
    with one_thread():
        _solve()
        inside = _openblas_threads()
    assert inside and set(inside.values()) == {1}, inside
    if glob.glob(os.path.join(os.path.dirname(ca.__file__), "libcasadi-tp-openblas*")):
        assert any(n.startswith("libcasadi-tp-openblas") for n in inside), inside
    assert _openblas_threads() == before  # the limit holds only while the context is open
