"""Short sweeps shared by the tests of the sweep, its store and the region rule."""
import csv

from ocp import ShootingOptions
from ocp.parallel.grid import SweepGrid, axis_values
from ocp.simulate.rk4 import SweepOptions

SHORT = ShootingOptions(n_wingbeats=4, n_average=2, samples_per_wingbeat=100)
FAST = SweepOptions(shooting=SHORT)
GRID = SweepGrid(axis_values(4, 12, 8), axis_values(70, 1410, 670), (33.92,), (21.0,))  # 2 x 3 cases


def read_rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))
