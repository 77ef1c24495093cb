"""ocp.parallel.grid: axis values and the full-factorial grid of cases."""
import math

import pytest

from ocp.parallel.grid import axis_values, SweepGrid
from ocp.simulate.rk4 import SweepOptions


def test_axis_values_inclusive_and_exact():
    assert axis_values(2, 20, 2) == tuple(float(v) for v in range(2, 21, 2))
    kd = axis_values(30, 2010, 20)
    assert len(kd) == 100 and kd[0] == 30.0 and kd[-1] == 2010.0 and 1410.0 in kd
    assert axis_values(0.1, 0.3, 0.1) == (0.1, 0.2, 0.3)  # no 0.30000000000000004
    assert axis_values(5, 5, 1) == (5.0,)
    assert axis_values(0, 1, 0.4) == (0.0, 0.4, 0.8)  # stop off the grid is not added


@pytest.mark.parametrize("args, words", [((1, 2, 0), "STEP must be > 0"), ((1, 2, -1), "STEP must be > 0"),
                                         ((3, 2, 1), "must be >= START"), ((0, math.nan, 1), "finite"),
                                         (("a", 2, 1), "must be numbers"), ((0, 1e9, 1e-3), "too many")])
def test_axis_values_refuses_bad_ranges(args, words):
    with pytest.raises(ValueError, match=words):
        axis_values(*args, name="--k-r")


def test_every_coefficient_is_given():
    # no coefficient has a neutral default; the paper's map is studies.paper.figure4_grid()
    with pytest.raises(TypeError):
        SweepGrid((1,), (10,))


def test_grid_order_and_validation():
    grid = SweepGrid((1, 2), (10, 20, 30), (5,), (7, 8))
    cases = grid.cases()
    assert len(cases) == len(grid) == 12 and len(set(cases)) == 12
    assert cases[:3] == [(1.0, 10.0, 5.0, 7.0), (1.0, 10.0, 5.0, 8.0), (1.0, 20.0, 5.0, 7.0)]
    with pytest.raises(ValueError, match="k_d"):
        SweepGrid((1,), (-1,), (1,), (1,))
    with pytest.raises(ValueError, match="at least one"):
        SweepGrid((), (1,), (1,), (1,))


def test_options_refuse_bad_values():
    with pytest.raises(ValueError, match="scheme"):
        SweepOptions(scheme="euler")
    with pytest.raises(ValueError, match="compile"):
        SweepOptions(compile="yes")
    with pytest.raises(ValueError, match="IDAS"):
        SweepOptions(scheme="idas", linear_multistep_method="adams")
    with pytest.raises(ValueError, match="steps_per_sample"):
        SweepOptions(steps_per_sample=0)
    with pytest.raises(TypeError, match="ShootingOptions"):
        SweepOptions(shooting={"n_wingbeats": 4})
