"""docs/model.md section 7b defines every row of Table IV as the code computes it.

Every row of the paper's Table IV (studies/data/table_iv_fourier.csv) and of the table_iv.csv the
category studies write is in the section's table, which names no other row; and a wingbeat of
known harmonics gives, through ``ocp.fourier.fourier_table``, what the section's formulas say
in both bases and both deviation phases.
"""
import math
from pathlib import Path

import numpy as np
import pytest

from ocp.analysis import Analysis
from ocp.fourier import EXTRA_FOURIER_ROWS, TABLE_IV_ROWS, fourier_table, wrap_deg
from studies import category, paper
from tests._markdown import tables

DOC = Path(__file__).resolve().parents[1] / "docs" / "model.md"
BEGIN, END = "<!-- table-iv-rows: begin -->", "<!-- table-iv-rows: end -->"


def documented_rows() -> dict:
    """Row name -> (as implemented, unit, changed by) of section 7b's table."""
    text = DOC.read_text()
    assert "## 7b. Table IV's rows" in text and BEGIN in text and END in text, f"{DOC} lost section 7b's table"
    (table,) = tables(text.split(BEGIN, 1)[1].split(END, 1)[0])
    assert table.header == ["row", "as implemented", "unit", "changed by"]
    rows = {}
    for name, *cells in table.rows:
        name = name.strip("`")
        assert name not in rows, f"row {name} listed twice"
        assert cells[0] and cells[1], f"row {name} has no definition or unit"
        rows[name] = tuple(cells)
    return rows


def written_rows() -> list[str]:
    """The rows of the table_iv.csv the category studies write (its index, with no case computed)."""
    table, _ = category.fourier_columns([], None, Analysis(), 5)
    return list(table.index)


def test_every_row_is_defined_and_no_other():
    rows = documented_rows()
    paper_rows = list(paper.table("table_iv_fourier")["row"])
    assert paper_rows == list(TABLE_IV_ROWS)
    missing = [r for r in paper_rows + written_rows() if r not in rows]
    assert not missing, f"Table IV rows not defined in docs/model.md section 7b: {missing}"
    stale = sorted(set(rows) - set(written_rows()))
    assert not stale, f"docs/model.md section 7b defines rows no table_iv.csv has: {stale}"
    for name, (_, unit, _) in rows.items():  # the unit said in the name, as columns.csv says
        assert (unit == "deg") == name.endswith("_deg"), name
    assert list(rows)[:len(TABLE_IV_ROWS) + len(EXTRA_FOURIER_ROWS)] == [*TABLE_IV_ROWS, *EXTRA_FOURIER_ROWS]


# one wingbeat [deg]: stroke 5 + 60 cos(x - 130) + 3 cos(2x + 10), rotation -2 + 50 cos(x + 150),
# deviation 1.5 + cos(x) + 4 cos(2x + 40) (base harmonic 2), x = 2 pi t_hat, in the cosine basis
T = np.arange(200) / 200
X = 2 * np.pi * T
PHI = 5 + 60 * np.cos(X - math.radians(130)) + 3 * np.cos(2 * X + math.radians(10))
PSI = -2 + 50 * np.cos(X + math.radians(150))
THETA = 1.5 + np.cos(X) + 4 * np.cos(2 * X + math.radians(40))
COS = dict(phi=-130.0, psi=150.0, theta=40.0)  # the first-harmonic phases (theta: its base harmonic's)


@pytest.mark.parametrize("basis", ["cos", "sin"])
@pytest.mark.parametrize("deviation_phase", ["raw", "per_harmonic"])
def test_the_formulas_of_section_7b(basis, deviation_phase):
    # state rows phi, theta, psi [rad]
    f = fourier_table(T, np.radians(np.vstack([PHI, THETA, PSI])), basis, deviation_phase)
    shift = 90.0 if basis == "sin" else 0.0  # "90 deg larger in the sine basis"
    g = {k: wrap_deg(v + shift) for k, v in COS.items()}
    n = 2
    expected = dict(phi_0_deg=5, psi_0_deg=-2, theta_0_deg=1.5, A_phi1_deg=60, A_psi1_deg=50, A_theta_deg=4,
                    gamma_phi_deg=g["phi"], delta_psi_deg=wrap_deg(g["psi"] - g["phi"]),
                    delta_theta_deg=wrap_deg(g["theta"] - (g["phi"] if deviation_phase == "raw" else n * g["phi"])),
                    phi_base_harmonic=1, psi_base_harmonic=1, theta_base_harmonic=n, gamma_psi_deg=g["psi"],
                    gamma_theta_deg=g["theta"], fit_rms_deg=0)
    for row, value in expected.items():
        assert f[row] == pytest.approx(value, abs=1e-9), row
    # the "changed by" column: what the basis leaves alone, and (1 - n) 90 deg under per_harmonic
    cos = fourier_table(T, np.radians(np.vstack([PHI, THETA, PSI])), "cos", deviation_phase)
    assert f["delta_psi_deg"] == pytest.approx(cos["delta_psi_deg"], abs=1e-9)
    d = (1 - n) * shift if deviation_phase == "per_harmonic" else 0.0
    assert f["delta_theta_deg"] == pytest.approx(wrap_deg(cos["delta_theta_deg"] + d), abs=1e-9)
