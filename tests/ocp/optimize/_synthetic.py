"""What the analytic objectives of the baseline's and CMA-ES's tests share: Table III's box and
the unit coordinate of a stiffness in it."""
import math

from studies import paper

BOUND = math.pi / 2
"""The amplitude bound of the synthetic problems [rad]."""
BOUNDS = paper.table_iii_bounds()


def unit(name, v):
    """``v`` as a fraction of stiffness ``name``'s Table III range [-]."""
    lo, hi = BOUNDS[name]
    return (v - lo) / (hi - lo)
