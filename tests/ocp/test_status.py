"""The status vocabulary (ocp.status): one reading of a status text, and "ok" held to finite numbers."""
import math

import numpy as np

from ocp.status import Outcome, Status, finite_outcome


def test_status_text_reads_back_as_its_kind():
    assert Status.parse("ok") is Status.OK
    assert Status.parse("failed: PL is not finite") is Status.FAILED
    assert Status.parse("okay") is None and Status.parse(None) is None
    assert str(Outcome(Status.INFEASIBLE, "max L = 0.5 < 1")) == "infeasible: max L = 0.5 < 1"


def test_finite_outcome_names_every_number_that_is_not_finite():
    assert finite_outcome({"L": 1.0, "PL": 0.2, "x": np.ones(3)}) == Outcome(Status.OK)
    assert str(finite_outcome({"L": 1.0, "PL": math.nan}, "no input power at C_in = 0")) == \
        "failed: PL is not finite (no input power at C_in = 0)"
    assert str(finite_outcome({"L": math.inf, "PL": 0.2, "x": np.r_[1.0, np.nan], "y": None})) == \
        "failed: L, x, y are not finite"
    assert Status.parse(str(finite_outcome({"PL": math.nan}))) is Status.FAILED


def test_an_outcome_reads_back_from_its_text():
    from ocp.status import Outcome, Status
    for o in (Outcome(Status.OK), Outcome(Status.FAILED, "left the model's range: stroke -251 deg"),
              Outcome(Status.INFEASIBLE, "max L = 0.9 < 1")):
        assert Outcome.parse(str(o)) == o
    assert Outcome.parse("Solve_Succeeded") is None and Outcome.parse(None) is None
