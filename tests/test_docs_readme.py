"""README.md's numbers are the outputs that print them, to the precision it quotes them.

Each number about a result that the README quotes is recomputed here (the model-independent audits
of ``studies.audit``, Table II from rest as ``studies.cases`` computes it, the beta plate of
``Morphology.from_planform``), or read from the study output that holds it (``docs/validation.md``,
written by ``studies.validate``), or is a setting read from the code (the optimizer's checks) or
the paper's own (``studies.paper``). Timings and benchmark figures drift with the machine and are
not quoted at all; the full category runs' numbers are pointed to (``summary.json``, whose keys
``studies/data/columns.csv`` lists), not quoted. The set-up commands stay as they are, and the
Studies table names only files the data dictionary describes.
"""
import fnmatch
import re
from pathlib import Path

import pytest
from tests.studies._columns import NOT_DESCRIBED, dictionary, entries

from dynamics import Conventions, Morphology, build_model, insects
from ocp.optimize.options import StiffnessOptions
from ocp.simulate.shooting import Simulator
from studies import audit, cases, category, paper
from studies.cli import default_out

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
VALIDATION = ROOT / "docs" / "validation.md"
VENV = "python3 -m venv .venv && . .venv/bin/activate && "
SET_UP = (VENV + 'pip install -e ".[baseline]" && python -m studies.category_b',
          VENV + 'pip install -e ".[test]" && python -m pytest -q')
"""The README's first two commands (a fresh machine's set-up): never changed by an edit of the prose."""


def prose() -> str:
    """README.md with every run of white space one blank, so that a phrase is found across a line break."""
    return " ".join(README.read_text().split())


def says(*phrases: str) -> None:
    text = prose()
    for p in phrases:
        assert " ".join(p.split()) in text, f"README.md does not say {p!r}"


def sci(x: float, digits: int = 1) -> str:
    """``x`` as the README writes it: 7.8e-6, 1e-6."""
    return re.sub(r"e([+-])0*(\d)", r"e\1\2", f"{x:.{digits}e}").replace("e+", "e")


def span(values, fmt: str) -> str:
    values = list(values)
    return f"{format(min(values), fmt)}-{format(max(values), fmt)}"


def test_sci():
    assert sci(7.8149e-6) == "7.8e-6" and sci(1e-6, 0) == "1e-6" and sci(4.93e-5) == "4.9e-5"


def test_the_set_up_commands_are_unchanged():
    blocks = re.findall(r"^```\n(.*?)\n```$", README.read_text(), flags=re.S | re.M)
    assert tuple(blocks[:2]) == SET_UP


def test_the_power_and_phase_audits():
    rows = {r["case"]: r for r in audit.power_audit()}
    r3 = rows["R3"]
    says(f"for R3 (C_in = {r3['C_in']:g}, Phi = {r3['Phi_deg']:g} deg) that is {sci(r3['P_max_W_literal'])} W per "
         f"wing, while the paper's R3 lift and PL need {sci(r3['P_paper_W'])} W, {r3['ratio_literal']:.1f} times more",
         f"the same ratio is {r3['ratio_paper_implied']:.3f}.")
    iv = [rows[f"{c}{i}"] for c in "AB" for i in range(1, 7)]
    assert all(r["verdict_literal"].startswith("impossible") and r["verdict_paper_implied"] == "possible" for r in iv)
    says(f"(A1-B6: literal {span((r['ratio_literal'] for r in iv), '.1f')} times the bound, impossible; "
         f"paper-implied {span((r['ratio_paper_implied'] for r in iv), '.2f')}, possible)")
    phases = audit.phase_audit()
    assert len(phases) == 12
    says(f"the paper's PL is {span((r['ratio_paper_implied_cos'] for r in phases), '.2f')} times the power the drive "
         f"delivers on Table IV's stroke harmonic if the phases are in the cosine basis, and "
         f"{span((r['ratio_paper_implied_sin'] for r in phases), '.2f')} times if they are in the printed sine basis")


def test_the_optimizers_checks_are_its_defaults():
    o = StiffnessOptions()
    says(f"stable (every Floquet multiplier within {1 - o.verification.stability_margin:.2f})",
         f"(a {o.verification.transient.n_wingbeats}-wingbeat transient gives L and PL within {100 * o.verification.transient_rtol:.0f} %)",
         f"periodic to {sci(o.verification.refine_tol, 0)} after re-integration by CVODES",
         f"has not converged in {o.relaxed_max_iter} iterations hands over",
         f"short of its {category.MIN_SPEEDUP:.0f}x wall-time target",
         f"the CVODES shooting refinement to a {sci(o.verification.refine_tol, 0)} residual")


def test_the_paper_column_of_the_results_table():
    iv = paper.table("table_iv_fourier").set_index("row")
    cols = {c: [k for k in iv.columns if re.fullmatch(f"{c}[1-6]", k)] for c in "AB"}
    assert all(len(v) == 6 for v in cols.values())

    def ranges(row):
        return ", ".join(f"{iv.loc[row, cols[c]].min():.0f} to {iv.loc[row, cols[c]].max():.0f} ({c})" for c in "AB")

    gain = 100 * (paper.MEAN_PL["B"] / paper.MEAN_PL["A"] - 1)
    assert category.PAPER_C_IN_THRESHOLD == paper.C_IN_L1_B
    says(*(f"| category {c}: verified optima | {len(cols[c])}/{len(cols[c])} |" for c in "AB"),
         *(f"| category {c}: mean PL | {paper.MEAN_PL[c]} s/m |" for c in "AB"),
         f"| deviation gain A -> B | {gain:+.0f} % |",
         f"| first stroke harmonic A_phi1 | about {paper.A_PHI1_DEG:.0f} deg |",
         f"| stroke phase gamma_phi (cosine basis) | {ranges('gamma_phi_deg')} |",
         f"| rotation offset delta_psi | {ranges('delta_psi_deg')} |",
         f"| smallest C_in with L >= 1 attainable | {paper.C_IN_L1_B:g} (B) |",
         f"(theta_0 far above the paper's {span(iv.loc['theta_0_deg', cols['B']], '.1f')} deg)")


@pytest.fixture(scope="module")
def table_ii():
    """studies.cases' Table II (40 wingbeats from rest) under each model the README quotes."""
    models = {"default": Conventions(), "literal": Conventions.reading("literal"),
              "added mass": Conventions().with_(added_mass="flat_plate")}
    out = {}
    for name, conv in models.items():
        simulator = Simulator(build_model(conv), cases.shooting_options(False))
        out[name] = cases.table_ii(cases.run_cases(simulator, paper.table_ii()), paper.table_ii()).set_index("case")
    return out


@pytest.mark.slow
def test_table_ii_from_rest(table_ii):
    p3 = table_ii["default"].loc["R3"]
    says(f"R3 flaps at {table_ii['literal'].loc['R3', 'stroke_amp_deg']:.0f} deg",
         f"R3 overshoots to a {p3['stroke_amp_deg']:.0f} deg stroke with L = {p3['L']:.2f} "
         f"(paper {paper.R3_KINEMATICS['stroke_amp_deg']:.0f} deg, L = {p3['L_paper']:.2f};")
    am = table_ii["added mass"]
    r3, k = am.loc["R3"], paper.R3_KINEMATICS
    r1, r2, r4 = am.loc["R1"], am.loc["R2"], am.loc["R4"]
    says(f"R3 then strokes {r3['stroke_amp_deg']:.1f} deg with rotation {r3['rotation_amp_deg']:.1f} deg, maximum "
         f"deviation {r3['deviation_max_deg']:.1f} deg, L = {r3['L']:.2f} and PL = {r3['PL']:.3f} (paper "
         f"{k['stroke_amp_deg']:.1f}, {k['rotation_amp_deg']:.1f}, {k['deviation_max_deg']:.1f} deg, "
         f"{r3['L_paper']:.2f}, {r3['PL_paper']:.3f}), but R2 gives L = {r2['L']:.2f} (paper {r2['L_paper']:.2f}), "
         f"R4 L = {r4['L']:.2f} (paper {r4['L_paper']:.2f}) and R1 L = {r1['L']:.2f} (paper {r1['L_paper']:.2f})")


def _section(text: str, number: int) -> str:
    from tests._markdown import section

    return section(text, f"\n## {number}. ", VALIDATION)


def _rows(text: str) -> list[list[str]]:
    """The cells of every table row of ``text`` (headers and rules left out)."""
    from tests._markdown import tables

    return [row for table in tables(text) for row in table.rows]


def test_the_validation_numbers_are_those_of_docs_validation_md():
    text = VALIDATION.read_text()
    assert text.startswith("# Validation") and "Written by `python -m studies.validate`" in text
    peer = {r[0]: r for r in _rows(_section(text, 1))}
    saved, comment = peer["peak pitch, their saved run"], peer["peak pitch, reported (their comment)"]
    points = [r for name, r in peer.items() if name.startswith("Fig. 6a point")]
    largest = re.search(r"Largest difference ([\d.]+) deg", text).group(1)
    assert max(abs(float(r[4])) for r in points) == pytest.approx(float(largest))
    says(f"reproduces their peak pitch, {saved[2]} deg against {saved[3]} deg of their saved run (their code's comment "
         f"says {comment[3]}, stale), and all {len(points)} points of their Fig. 6a within {largest} deg")

    measured = _section(text, 2)
    delta, lead = map(float, re.search(r"delta_psi (-?[\d.]+) deg, lead (-?[\d.]+) deg on average", measured).groups())
    forms = {(r[0], r[1]): r for r in _rows(measured)}
    default = forms[("leading edge (x0 = 0)", "no added mass, C_rot thin airfoil")]
    assert float(default[3]) < delta and float(default[4]) < lead  # lags, and reverses after the fly
    timed = {form for (axis, form), r in forms.items() if r[-1] == "yes"}
    assert timed == {"added mass without Munk, C_rot thin airfoil",
                     "added mass from the axis point, C_rot thin airfoil"}
    assert all(r[2].startswith("not reached") for (axis, _), r in forms.items() if axis.startswith("as published"))
    says("the paper's form (no added mass, thin-airfoil rotational coefficient) reverses the pitch after the fly does and "
         "its pitch harmonic lags the measured one; with the thin-airfoil coefficient, added mass without its Munk "
         "moment", "and Ke et al.'s form are the only ones within 5 deg of the measured reversal timing",
         "On the axis Ke et al. publish (the root-tip line) no form reaches the measured amplitude with a stable orbit")

    with_deviation = text[text.index("\n## 2b. "):text.index("\n## 3. ")]
    rows_2b = {r[1]: r for r in _rows(with_deviation)}
    assert rows_2b["no added mass, C_rot thin airfoil"][2].startswith("not reached")
    within = {form for form, r in rows_2b.items() if r[-1] == "yes"}
    assert within == {"no added mass, C_rot 0.775", "added mass from the axis point, C_rot thin airfoil"}
    lead_err = {f: float(re.search(re.escape(f) + r" \(([-+][\d.]+) deg\)", with_deviation).group(1)) for f in within}
    says("With the measured deviation the paper's form cannot reach the measured amplitude with a stable wingbeat",
         f"are Ke et al.'s ({lead_err['added mass from the axis point, C_rot thin airfoil']:+.1f} deg) and no added "
         f"mass with Ke et al.'s rotational coefficient 0.775 ({lead_err['no added mass, C_rot 0.775']:+.1f} deg)")

    prescribed = {r[0]: r for r in _rows(_section(text, 3))}
    ours = prescribed["no added mass, C_rot 0.775"]  # the default's row
    assert all(float(r[1].split("-")[-1]) < 1 for r in prescribed.values())  # no form reaches L = 1
    says(f"our loads give L = {ours[1]} where the paper reports 1, and PL {ours[2]} against its category means "
         f"{ours[3]} (no added mass, C_rot 0.775;", "no form reaches L = 1.")
    assert ours[3] == span(paper.MEAN_PL.values(), ".4f")


def test_the_insects_numbers():
    fly = Morphology.fruit_fly()
    t = fly.m_w / (1200.0 * fly.R * fly.c_bar)  # the thickness of Table I's wing mass (test_morphology)
    plate = Morphology.from_planform(fly.R, fly.c_bar, fly.r1_hat, fly.r2_hat, t, 1200.0, fly.m_body, fly.f)
    ratios = [getattr(plate, n) / getattr(fly, n) for n in ("I_xx", "I_yy", "I_zz", "I_yz")]
    says(f"at Table I's planform it gives {span(ratios, '.2f')} of Table I's inertias",
         f"print(insects.names()) # {insects.names()!r}")


TIMING = re.compile(r"\b\d+(\.\d+)?\s?(s|min|minutes?|seconds?|hours?)(?![/\w])|\b\d+(\.\d+)?x (shorter|faster)"
                    r"|\b20\d\d-\d\d-\d\d\b")
"""A measured time, speed-up or date: what drifts with the machine and is not quoted."""


def test_no_measured_timings():
    assert TIMING.search("took 3 min 42 s") and TIMING.search("8.4x shorter") and TIMING.search("about 1 minute")
    assert not TIMING.search("PL 0.3306 s/m, 40 wingbeats, k_s = 33.92, a 50x target")
    found = [m.group(0) for m in TIMING.finditer(prose())]
    assert not found, f"README.md quotes timings, which drift (point to the output that records them): {found}"


def test_the_studies_table_names_files_of_the_data_dictionary():
    text = README.read_text()
    table = text.split("| study | paper | what it writes |", 1)[1].split("\n\n", 1)[0]
    d = dictionary()
    rows = [ln for ln in table.splitlines() if ln.startswith("| `studies.")]
    assert len(rows) >= 8  # category_a and category_b share one
    for row in rows:
        first, _, what = (c.strip() for c in re.split(r"(?<!\\)\|", row.strip().strip("|"))[:3])
        folders = [default_out(s, quick=False).name for s in re.findall(r"`studies\.(\w+)`", first)]
        files = [f for f in re.findall(r"`([\w*.-]+\.(?:csv|json))`", what)
                 if not any(fnmatch.fnmatchcase(f, q) for q in NOT_DESCRIBED)]
        assert files, row
        for folder in folders:
            for f in files:
                path = f"{folder}/{f}"
                known = any(fnmatch.fnmatchcase(e, path) for e in d.file) if "*" in f else len(entries(d, path))
                assert known, f"README's Studies table names {path}, which studies/data/columns.csv does not describe"
