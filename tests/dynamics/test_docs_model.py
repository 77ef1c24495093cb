"""docs/model.md's tables of Conventions and Analysis fields cannot drift from the dataclasses unnoticed."""
import math
import re
from dataclasses import MISSING, fields
from pathlib import Path

import pytest

from dynamics import Conventions
from ocp.analysis import Analysis
from tests._markdown import section, tables

DOC = Path(__file__).resolve().parents[2] / "docs" / "model.md"
TABLES = {Conventions: "## 10. Every `Conventions` field", Analysis: "## 11. Every `Analysis` field"}


def table_rows(cls) -> dict:
    """Field name -> (allowed values cell, default cell) of the table of ``cls``."""
    (table,) = tables(section(DOC.read_text(), TABLES[cls], DOC))
    assert table.header[:3] == ["field", "allowed values", "default"]
    rows = {}
    for cells in table.rows:
        name = cells[0].strip("`")
        assert name not in rows, f"field {name!r} listed twice"
        rows[name] = (cells[1], cells[2])
    return rows


def ticked(cell: str) -> list[str]:
    return re.findall(r"`([^`]*)`", cell)


@pytest.mark.parametrize("cls", list(TABLES), ids=lambda c: c.__name__)
def test_every_field_and_no_stale_one(cls):
    rows = table_rows(cls)
    names = set(cls.field_names())
    assert not names - set(rows), f"fields missing from docs/model.md: {sorted(names - set(rows))}"
    assert not set(rows) - names, f"stale names in docs/model.md: {sorted(set(rows) - names)}"


@pytest.mark.parametrize("cls", list(TABLES), ids=lambda c: c.__name__)
def test_allowed_values_of_every_choice(cls):
    rows = table_rows(cls)
    for name, allowed in cls.choices().items():
        assert ticked(rows[name][0]) == [str(v) for v in allowed], name


@pytest.mark.parametrize("cls,field", [(c, f) for c in TABLES for f in fields(c)],
                         ids=lambda v: getattr(v, "name", getattr(v, "__name__", "")))
def test_defaults(cls, field):
    cell = table_rows(cls)[field.name][1]
    (token,) = ticked(cell)
    default = field.default if field.default is not MISSING else field.default_factory()
    if isinstance(default, str):
        assert token == default
    else:
        # numbers and booleans, possibly written with pi
        value = eval(token, {"__builtins__": {}}, {"pi": math.pi, "True": True, "False": False})  # noqa: S307
        assert type(value) is type(default) or isinstance(default, float)
        assert value == pytest.approx(default, rel=1e-12), field.name


def test_no_field_in_both_tables():
    """A choice is physics or analysis, not both (``--set`` routes a name to one of them)."""
    assert not set(Conventions.field_names()) & set(Analysis.field_names())
