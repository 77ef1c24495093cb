"""Category A with the deviation held at zero by a prescription: the stiff deviation spring's limit.

The paper suppresses deviation with k_d = 5e4; holding theta = 0 (``Prescription.held``, carried
by the ``ModelSpec``) is that spring made infinitely stiff. On the default model, where the spring
is stable, the two must give the same optimum; the held one has no deviation and no deviation mode.
"""
import pytest

from dynamics import ModelSpec
from dynamics.prescribed import Prescription
from ocp.optimize.stiffness import StiffnessOptimizer
from studies import paper
from studies.category import stiffness_options


@pytest.mark.slow
def test_held_deviation_gives_the_stiff_springs_optimum_without_its_mode():
    spring_model = ModelSpec().build()
    held_model = ModelSpec(prescription=Prescription.held("theta")).build()
    out = {}
    for name, model in (("spring", spring_model), ("held", held_model)):
        opt = StiffnessOptimizer("A", model=model, options=stiffness_options(quick=True), **paper.problem_args("A"))
        try:
            out[name] = opt.optimize(opt.problem(21.0))
        finally:
            opt.close()
    spring, held = out["spring"], out["held"]
    assert spring.status == "ok" and held.status == "ok", (spring.message, held.message)
    # the spring at k_d = 5e4 is within ~1/k_d of its limit (tests/ocp/test_prescribed.py)
    assert held.PL == pytest.approx(spring.PL, rel=2e-3) and held.L == pytest.approx(spring.L, rel=1e-3)
    assert held.k_s == pytest.approx(spring.k_s, rel=1e-2) and held.k_r == pytest.approx(spring.k_r, rel=1e-2)
    assert held.deviation_amp_deg < 1e-12 < 1e-3 < spring.deviation_amp_deg
    # the held wing's multipliers are its passive angles' (the held ones decay as exp(-kappa))
    assert held.stable and held.max_floquet_modulus < 1
