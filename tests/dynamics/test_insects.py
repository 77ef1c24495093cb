"""dynamics.insects: the registry of named morphologies and their cited sources."""
import math
import re
from dataclasses import fields

import numpy as np
import pytest

from dynamics import ModelSpec, Morphology, insects

NAMES = insects.names()


def test_the_fruit_fly_is_first_and_is_table_i_bit_for_bit():
    assert NAMES[0] == insects.DEFAULT == "fruit_fly"
    a, b = insects.get("fruit_fly"), Morphology.fruit_fly()
    for f in fields(Morphology):
        assert repr(getattr(a, f.name)) == repr(getattr(b, f.name)), f.name


def test_names_are_unique_identifiers():
    assert len(set(NAMES)) == len(NAMES) >= 4
    assert all(re.fullmatch(r"[a-z][a-z0-9_]*", n) for n in NAMES)


@pytest.mark.parametrize("name", NAMES)
def test_every_insect_is_a_cited_morphology_that_builds(name):
    morph = insects.get(name)
    assert isinstance(morph, Morphology) and insects.name_of(morph) == name
    row = next(r for r in insects.rows() if r["name"] == name)
    # a citation: authors, a year, a title and a journal (or a named source) in the data itself
    assert re.search(r"\b(19|20)\d\d\b", row["source"]) or name == "fruit_fly", row["source"]
    assert morph.source.startswith(row["source"])
    spec = ModelSpec.for_insect(name)
    model = spec.build()
    x, p = np.array([0.3, 0.05, -0.4, 2.0, -1.0, 3.0]), np.array([33.92, 8.0, 1410.0, 21.0])
    assert np.isfinite(np.asarray(model.rhs(x, 0.25, p))).all()
    assert ModelSpec.from_dict(spec.to_dict()) == spec and spec.insect == name


@pytest.mark.parametrize("name", [r["name"] for r in insects.rows() if r["mass_properties"] == "planform"])
def test_planform_insects_are_the_beta_plate_of_their_published_numbers(name):
    row = next(r for r in insects.rows() if r["name"] == name)
    morph = insects.get(name)
    assert "from_planform" in row["note"], "the note must say which numbers were computed"
    assert not any(row[c].strip() for c in ("I_xx_g_mm2", "I_yy_g_mm2", "I_zz_g_mm2", "I_yz_g_mm2",
                                             "y_com_m", "z_com_m")), "computed numbers are not data"
    rho = float(row["wing_density_kg_m3"])
    if row["m_w_kg"].strip():
        assert morph.m_w == pytest.approx(float(row["m_w_kg"]), rel=1e-12)
        t = float(row["m_w_kg"]) / (rho * morph.R * morph.c_bar)
    else:
        t = float(row["thickness_m"])
    assert morph == Morphology.from_planform(morph.R, morph.c_bar, morph.r1_hat, morph.r2_hat, t, rho,
                                             morph.m_body, morph.f, rho_air=morph.rho_air, C_rd=morph.C_rd,
                                             x0_hat=morph.x0_hat, r0=morph.r0, planform=morph.planform)
    assert 0.05e-6 < t < 50e-6, f"implied wing thickness {t * 1e6:.3g} um is not a wing's"


@pytest.mark.parametrize("name", NAMES)
def test_every_insect_is_plausible(name):
    m = insects.get(name)
    assert 1e-3 < m.R < 0.1 and 1.5 < m.R / m.c_bar < 6      # aspect ratio R / c_bar of one wing
    assert 1e-4 < m.m_w / m.m_body < 0.1                     # a wing is a small part of the insect
    assert 10 < m.f < 500 and math.isclose(m.rho_air, 1.225)


def test_unknown_insect_names_the_known_ones():
    with pytest.raises(ValueError, match="unknown insect 'dragon'.*fruit_fly"):
        insects.get("dragon")


def test_custom_morphology_has_no_name():
    assert insects.name_of(Morphology.fruit_fly().with_(f=1.0)) == "custom"


def test_every_row_carries_its_root_offset_and_planform():
    """``r0_m`` and ``planform`` are columns of every row (0 and beta for the published rows)."""
    assert insects.COLUMNS.index("r0_m") == insects.COLUMNS.index("x0_hat") + 1
    for row in insects.rows():
        morph = insects.get(row["name"])
        assert morph.r0 == float(row["r0_m"]) and morph.planform == row["planform"]
    assert [(r["r0_m"], r["planform"]) for r in insects.rows()][:4] == [("0.0", "beta")] * 4
