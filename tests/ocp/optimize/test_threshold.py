"""The lift threshold's bracket (``ocp.optimize.threshold``); the search on a real optimizer is in
``test_stiffness.py``."""
import math

import pytest

from ocp.optimize.threshold import shrink_bracket


@pytest.mark.parametrize("f, root, most", [(lambda x: x - 12.745, 12.745, 2),  # the secant, then one step over
                                            (lambda x: 0.5 - math.exp(-(x - 12.0)), 12.0 + math.log(2.0), 6),
                                            (lambda x: -1.0 if x < 12.9 else 1.0, 12.9, 6)])  # a jump
def test_shrink_bracket_closes_on_the_root_in_fewer_evaluations_than_bisection(f, root, most):
    calls = []

    def evaluate(x, lo_data, hi_data):
        calls.append(x)
        assert lo_data == "lo" or lo_data < x  # each point carries its data to the next evaluations
        return f(x), x

    lo, hi, rtol = 12.0068, 13.8078, 2e-3
    lo2, hi2, lo_d, hi_d = shrink_bracket(evaluate, lo, hi, f(lo), f(hi), rtol, "lo", "hi")
    assert lo2 < root <= hi2 and hi2 - lo2 <= rtol * hi2
    assert f(lo2) < 0 <= f(hi2) and lo_d in ("lo", lo2) and hi_d in ("hi", hi2)
    bisections = math.ceil(math.log2((hi - lo) / (rtol * root)))  # 7
    assert len(calls) <= most < bisections


def test_shrink_bracket_stops_at_a_failed_evaluation_and_refuses_a_bad_bracket():
    lo, hi, lo_d, hi_d = shrink_bracket(lambda x, a, b: (None, None), 1.0, 2.0, -1.0, 1.0, 1e-3, "a", "b")
    assert (lo, hi, lo_d, hi_d) == (1.0, 2.0, "a", "b")
    with pytest.raises(ValueError, match="f\\(lo\\) < 0"):
        shrink_bracket(lambda x, a, b: (x, x), 1.0, 2.0, 1.0, 2.0, 1e-3)
