"""Tests of ocp.optimize.checks: which amplitude bounds are active at a candidate, and when the
refinement's trust-region re-solve is needed (the checks on real orbits are in
tests/ocp/optimize/test_stiffness_verification.py)."""
import math

import pytest

from ocp.optimize.checks import ACTIVE_RTOL, LIFT_SLACK, amplitude_active, refine_gain, resolve_needed

BOUNDS = {"phi": math.pi / 2, "psi": math.pi / 2, "theta": math.pi / 2}


def test_a_bound_is_active_at_its_value_within_the_tolerance():
    b = math.pi / 2
    at = {"phi": (-b, b), "psi": (-0.5, 0.7), "theta": (0.0, 0.1)}
    assert amplitude_active(at, BOUNDS) == ["phi"]
    near = {"phi": (-b * (1 - 0.5 * ACTIVE_RTOL), b * (1 - 0.5 * ACTIVE_RTOL))}
    assert amplitude_active(near, BOUNDS) == ["phi"]
    below = {"phi": (-b * (1 - 2 * ACTIVE_RTOL), b * (1 - 2 * ACTIVE_RTOL))}
    assert amplitude_active(below, BOUNDS) == []


def test_an_offset_motion_counts_by_its_half_peak_to_peak():
    # |angle| beyond the bound with a small peak-to-peak is not at the (half peak-to-peak) bound
    assert amplitude_active({"theta": (1.2, 2.0)}, BOUNDS) == []
    assert amplitude_active({"theta": (1.0, 1.0 + math.pi)}, BOUNDS) == ["theta"]


def test_angles_follow_the_bounds_and_unbounded_ones_are_ignored():
    ext = {"theta": (-2.0, 2.0), "phi": (-2.0, 2.0), "psi": (-0.1, 0.1)}
    assert amplitude_active(ext, BOUNDS) == ["phi", "theta"]
    assert amplitude_active(ext, {"psi": 0.05}) == ["psi"]
    assert amplitude_active({}, BOUNDS) == []


# --- when the trust-region re-solve of the refinement runs (resolve_needed) ------------------
# the numbers of paper-implied category A at C_in = 21 (20 x 4 Radau): the collocation NLP's
# multiplier of L >= 1, and the exact orbit at its stiffnesses; a trust-region re-solve then
# gains 3.9e-6 of PL
A21 = dict(multiplier=-0.03323, L=1.0000345, PL=0.2941907, min_lift=1.0)


def test_the_gain_is_the_lift_slack_priced_at_the_multiplier():
    assert refine_gain(-0.03323, 1.0000345, 1.0) == pytest.approx(0.03323 * 3.45e-5, rel=1e-12)
    assert refine_gain(0.5, 1.25, 1.0) == pytest.approx(0.125)  # the sign convention does not matter
    assert refine_gain(-0.5, 0.99, 1.0) == 0.0  # below the bound: nothing to trade for PL
    assert math.isnan(refine_gain(math.nan, 1.1, 1.0))


def test_re_solve_skipped_when_the_first_order_gain_is_below_the_tolerance():
    gain = refine_gain(A21["multiplier"], A21["L"], A21["min_lift"]) / A21["PL"]
    assert gain == pytest.approx(3.9e-6, rel=0.01)
    assert resolve_needed(objective="max_PL", lift_active=True, rtol=1e-5, **A21) == ""
    # the same orbit with a tolerance below its gain: the re-solve runs and says why, with the number
    why = resolve_needed(objective="max_PL", lift_active=True, rtol=1e-6, **A21)
    assert why == "first-order PL gain 3.9e-06 of PL >= refine_gain_rtol 1e-06"


def test_re_solve_runs_where_the_lift_left_above_the_bound_is_worth_more():
    # the studies' quick mesh, literal category B at C_in = 21, min_lift 0.05: the exact orbit has
    # L 0.05025, the multiplier 0.9164; the re-solve gains 7.5e-4 of PL there (5.6e-4 estimated)
    why = resolve_needed(objective="max_PL", lift_active=True, L=0.0502515, PL=0.4148579, min_lift=0.05,
                         multiplier=-0.9164, rtol=1e-5)
    assert why.startswith("first-order PL gain 0.00056 of PL")


@pytest.mark.parametrize("changes, why", [
    (dict(L=1.0 - 2 * LIFT_SLACK), "the exact orbit's L = 0.999998 < 1"),  # infeasible at the exact orbit
    (dict(lift_active=False), "the lift constraint is not active"),  # the change would be second order
    (dict(objective="max_L"), "a max_L optimum"),  # an infeasible row's max-L point
    (dict(multiplier=math.nan), "no estimate of the PL gain"),
    (dict(rtol=0.0), "refine_gain_rtol = 0"),  # the behaviour before the option
])
def test_re_solve_runs_whenever_the_estimate_does_not_apply(changes, why):
    args = dict(objective="max_PL", lift_active=True, rtol=1e-5, **A21)
    assert resolve_needed(**args) == ""
    assert resolve_needed(**{**args, **changes}).startswith(why)


def test_an_exact_orbit_just_below_the_bound_within_the_slack_counts_as_on_it():
    args = dict(objective="max_PL", lift_active=True, rtol=1e-5, PL=0.29, min_lift=1.0, multiplier=-0.03)
    assert resolve_needed(L=1.0 - 0.5 * LIFT_SLACK, **args) == ""  # its gain estimate is 0


def test_orbit_fault_checks_residual_then_lift_then_amplitudes():
    from types import SimpleNamespace

    from ocp.optimize.checks import Checks

    checks = SimpleNamespace(options=SimpleNamespace(verification=SimpleNamespace(refine_tol=1e-6)),
                             template=SimpleNamespace(min_lift=1.0),
                             solvers=SimpleNamespace(amplitude_bounds={"phi": 1.5, "psi": 1.0}))

    def fault(residual=1e-8, L=1.0, phi=1.0, lift=True, slack=0.0):
        r = SimpleNamespace(periodicity_residual=residual, L=L, amplitudes={"phi": phi, "psi": 0.5})
        return Checks.orbit_fault(checks, r, lift=lift, amplitude_slack=slack)

    assert fault() == ("", "")
    assert fault(residual=2e-6, L=0.5, phi=2.0)[1] == "residual"  # the first failed check is named
    assert fault(residual=math.nan)[1] == "residual"
    assert fault(L=1.0 - 2 * LIFT_SLACK, phi=2.0)[1] == "short"
    assert fault(L=1.0 - 0.5 * LIFT_SLACK) == ("", "")  # within the slack of the bound
    assert fault(L=0.5, lift=False) == ("", "")
    why, kind = fault(phi=1.6)
    assert kind == "amplitude" and "phi" in why and "psi" not in why
    assert fault(phi=1.6, slack=0.1) == ("", "")
