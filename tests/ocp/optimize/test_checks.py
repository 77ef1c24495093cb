"""Tests of ocp.optimize.checks: which amplitude bounds are active at a candidate."""
import math

from ocp.optimize.checks import ACTIVE_RTOL, amplitude_active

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
