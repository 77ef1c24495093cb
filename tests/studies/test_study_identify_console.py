"""The console lines of studies.identify: a dimensionless quantity is printed without a unit,
never with the unit column's "-", which reads as a minus sign (``k_r = 7.99942 - (...)``)."""
import math

import pytest

from dynamics.equations import PARAM_NAMES
from ocp.identify import SHARED_QUANTITIES, quantity_unit
from studies import identify


def _row(quantity, value=7.99942, std=0.0123):
    return dict(quantity=quantity, unit=quantity_unit(quantity), value=value, std_linear=std,
                verdict="identifiable: 95 % [7.97, 8.02]")


def test_a_dimensionless_quantity_has_no_unit():
    assert identify.identified_line(_row("k_r[R3]")) == \
        "k_r[R3] = 7.99942 (linearized std 0.0123): identifiable: 95 % [7.97, 8.02]"


def test_a_quantity_with_a_unit_keeps_it():
    assert identify.identified_line(_row("rho_air", 1.225, 0.01)).startswith("rho_air = 1.225 kg/m^3 (linearized")
    line = identify.identified_line(_row("I_yy", 2.2e-12, math.nan))
    assert line.startswith("I_yy = 2.2e-12 kg m^2 (linearized std nan)")


@pytest.mark.parametrize("name", [*PARAM_NAMES, *SHARED_QUANTITIES])
def test_no_line_has_a_bare_dash_for_a_unit(name):
    line = identify.identified_line(_row(name, 3.0))
    assert f"{name} = 3 " in line or f"{name} = 3 (" in line
    assert " - " not in line and not line.split(" (")[0].endswith("-"), line
    unit = quantity_unit(name)
    assert (unit in line) == (unit not in identify.DIMENSIONLESS), line


def test_with_unit():
    assert identify.with_unit("0.5", "-") == "0.5" and identify.with_unit("0.5", "") == "0.5"
    assert identify.with_unit("0.5", "s/m") == "0.5 s/m"
