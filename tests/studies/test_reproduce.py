"""studies.reproduce: smoke run into a tmp dir (files, the paper beside ours, both readings side by side),
CLI errors, map input."""
import json
import subprocess
import sys

import pandas as pd
import pytest

from dynamics import Conventions, build_model
from ocp.simulate.shooting import Simulator
from ocp.parallel.store import model_record, model_record_path, recorded_model
from studies import claims, paper
from studies.reproduce import figure4_map, make_plan, main, parse


def test_figure4_map_reads_an_explicit_csv_only_at_the_paper_point(tmp_path):
    path = tmp_path / "sweep.csv"
    pd.DataFrame([dict(k_r=2.0, k_d=30.0, k_s=33.92, C_in=21.0, L=0.1, PL=0.3, status="ok"),
                  dict(k_r=2.0, k_d=30.0, k_s=40.0, C_in=21.0, L=0.2, PL=0.3, status="ok")]).to_csv(path, index=False)
    rows, source = figure4_map(make_plan("smoke", 0.08), tmp_path, path, 1)
    assert len(rows) == 1 and rows[0]["L"] == 0.1 and "not recomputed" in source


def test_cli_errors_are_one_line(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "studies.reproduce", "--out", str(tmp_path),
                           "--sweep-csv", str(tmp_path / "missing.csv")], capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and "--sweep-csv" in proc.stderr


def test_a_sweep_csv_of_another_model_is_refused(tmp_path, capsys):
    path = tmp_path / "sweep.csv"
    from ocp.parallel.grid import KEY_COLUMNS, RESULT_COLUMNS
    row = {**{c: 0.1 for c in RESULT_COLUMNS}, **dict(k_r=2.0, k_d=30.0, k_s=33.92, C_in=21.0), "status": "ok"}
    assert set(KEY_COLUMNS) <= set(row)
    pd.DataFrame([row]).to_csv(path, index=False)
    model_record_path(path).write_text(json.dumps(model_record(Conventions.reading("literal"))))
    with pytest.raises(SystemExit) as err:
        parse(["--out", str(tmp_path / "out"), "--sweep-csv", str(path)])
    assert err.value.code == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "--sweep-csv" in lines[0] and "another model" in lines[0]
    assert parse(["--out", str(tmp_path / "out"), "--sweep-csv", str(path), "--reading", "literal"]).conventions \
        == Conventions.reading("literal")


@pytest.mark.slow
def test_smoke_run_of_the_literal_reading_uses_it_throughout(tmp_path):
    literal = Conventions.reading("literal")
    assert main(["--smoke", "--out", str(tmp_path), "--reading", "literal"]) == 0
    record = json.loads((tmp_path / "run.json").read_text())
    assert record["reading"] == "literal"
    assert record["conventions"] == json.loads(json.dumps(literal.as_dict()))
    shooting = make_plan("smoke", 0.08).shooting
    r3 = paper.table_ii().loc["R3"]
    ours = Simulator(build_model(literal), shooting).run(r3.k_s, r3.k_r, r3.k_d, r3.C_in)
    default = Simulator(options=shooting).run(r3.k_s, r3.k_r, r3.k_d, r3.C_in)
    t2 = pd.read_csv(tmp_path / "table_ii.csv").set_index("case")
    assert t2.loc["R3", "L"] == pytest.approx(ours.L, rel=1e-12)
    assert abs(default.L - ours.L) > 0.1 * abs(ours.L)
    # the map and the sensitivity's base are the same model
    assert recorded_model(tmp_path / "sweep.csv") == model_record(literal)
    from studies.reproduction import one_at_a_time
    sens = pd.read_csv(tmp_path / "sensitivity.csv").set_index("choice")
    from ocp.analysis import Analysis
    assert list(sens.index) == [c.label for c in one_at_a_time(literal, analysis=Analysis.reading("literal"))]
    assert "fourier_basis=cos" in sens.index  # the literal reading's own basis is sin
    assert "drive_reference=f_omega" in sens.index
    assert sens.loc["default", "L_R3"] == pytest.approx(t2.loc["R3", "L"], rel=1e-9)
    # the scale fit starts from this model: its unscaled misfit is the literal Table II's
    fit = pd.read_csv(tmp_path / "scale_fit.csv")
    ref = paper.table_ii()
    from studies.reproduction import rms_log_error
    unscaled = rms_log_error([(t2.loc[c, "L"], t2.loc[c, "PL"]) for c in ref.index],
                             [(ref.loc[c, "L"], ref.loc[c, "PL"]) for c in ref.index])
    assert fit["rms_log_error_unscaled"].iloc[0] == pytest.approx(unscaled, rel=1e-9)
    # the primary is literal; the default reading is measured beside it
    side = pd.read_csv(tmp_path / "readings_table_ii.csv").set_index(["case", "quantity"])
    assert side.loc[("R3", "L"), "literal"] == pytest.approx(ours.L, rel=1e-12)
    assert side.loc[("R3", "L"), "paper-implied"] == pytest.approx(default.L, rel=1e-12)
    assert (tmp_path / "sweep_paper-implied.csv").is_file()
    assert recorded_model(tmp_path / "sweep_paper-implied.csv") == model_record(Conventions())
    md = (tmp_path / "reproduction.md").read_text()
    assert "| case | quantity | unit | relation | paper | literal | paper-implied |" in md


@pytest.fixture(scope="module")
def smoke(tmp_path_factory):
    """One smoke run of the default reading (the literal one beside it)."""
    out = tmp_path_factory.mktemp("reproduce_smoke")
    assert main(["--smoke", "--out", str(out)]) == 0
    return out


@pytest.mark.slow
def test_smoke_run_writes_the_report_with_the_paper_beside_ours(smoke):
    tmp_path = smoke
    for name in ("reproduction.md", "beside.csv", "table_ii.csv", "kinematics.csv", "figure4_regions.csv",
                 "claims.csv", "sensitivity.csv", "survival.csv", "scale_fit.csv", "scale_table_ii.csv", "run.json",
                 "sweep.csv", "readings_table_ii.csv", "readings_claims.csv", "sweep_literal.csv"):
        assert (tmp_path / name).is_file(), name
    md = (tmp_path / "reproduction.md").read_text()
    assert "SMOKE RUN" in md and "DIAGNOSIS" in md
    t2 = pd.read_csv(tmp_path / "table_ii.csv").set_index("case")
    ref = paper.table_ii()
    for case in ref.index:
        assert t2.loc[case, "L_paper"] == ref.loc[case, "L"]
        ours = t2.loc[case, "L"]  # blank where the case left the model's range (R1 at 3 wingbeats)
        assert f"| {case} | {ref.loc[case, 'L']:.4g} | {'' if pd.isna(ours) else f'{ours:.4g}'} |" in md
    bes = pd.read_csv(tmp_path / "beside.csv")
    assert (bes["difference"] - (bes["ours"] - bes["paper"])).abs().max() < 1e-12
    assert {"L R3", "PL R3"} <= set(bes["quantity"])
    kin = pd.read_csv(tmp_path / "kinematics.csv")
    assert 72.2 in set(kin["paper"]) and 64.0 in set(kin["paper"]) and 7.9 in set(kin["paper"])
    sens = pd.read_csv(tmp_path / "sensitivity.csv")
    from studies.reproduction import one_at_a_time
    assert list(sens["choice"]) == [c.label for c in one_at_a_time()]
    default = sens.set_index("choice").loc["default"]
    assert default["L_R3"] == pytest.approx(t2.loc["R3", "L"], rel=1e-9)  # same model, same options
    wings = sens.set_index("choice").loc["lift_wings=1"]
    assert wings["L_R3"] == pytest.approx(default["L_R3"] / 2, rel=1e-9)  # one wing carries half
    cl = pd.read_csv(tmp_path / "claims.csv")
    assert len(cl) == len(claims.CLAIMS) and set(cl["verdict"]) <= set(claims.VERDICTS)
    fit = pd.read_csv(tmp_path / "scale_fit.csv")
    assert list(fit["variant"]) == ["C_in", "inertia", "aero"]


def test_power_audit_section_states_both_readings():
    """The report's power audit (studies.audit, no model run): R3 impossible literally, every case listed."""
    from studies.audit import power_audit
    from studies.reproduce import power_audit_section
    lines = power_audit_section()
    text = "\n".join(lines)
    assert lines[0].startswith("## Power audit")
    r3 = next(r for r in power_audit() if r["case"] == "R3")
    assert f"impossible: needs {r3['ratio_literal']:.1f} times the bound" in text
    for case in ("R1", "R2", "R3", "R4", "A1", "A6", "B1", "B6"):
        assert f"| {case} |" in text


@pytest.mark.slow
def test_table_ii_side_by_side_is_each_readings_own_model(smoke):
    """The literal column of R3's L is the literal model's transient, the paper-pitch one the paper-pitch
    model's, the paper-implied one the default's."""
    shooting = make_plan("smoke", 0.08).shooting
    r3 = paper.table_ii().loc["R3"]
    literal = Simulator(build_model(Conventions.reading("literal")), shooting).run(r3.k_s, r3.k_r, r3.k_d, r3.C_in)
    pitch = Simulator(build_model(Conventions.reading("paper-pitch")), shooting).run(r3.k_s, r3.k_r, r3.k_d, r3.C_in)
    default = Simulator(options=shooting).run(r3.k_s, r3.k_r, r3.k_d, r3.C_in)
    assert abs(default.L - literal.L) > 0.1 * abs(literal.L)  # the columns differ: a real test
    assert abs(default.L - pitch.L) > 1e-3 * abs(pitch.L)
    side = pd.read_csv(smoke / "readings_table_ii.csv")
    assert list(side.columns[:5]) == ["case", "quantity", "unit", "relation", "paper"]
    assert list(side.columns[5:]) == ["paper-implied", "paper-pitch", "literal"]
    side = side.set_index(["case", "quantity"])
    assert side.loc[("R3", "L"), "literal"] == pytest.approx(literal.L, rel=1e-12)
    assert side.loc[("R3", "L"), "paper-pitch"] == pytest.approx(pitch.L, rel=1e-12)
    assert side.loc[("R3", "L"), "paper-implied"] == pytest.approx(default.L, rel=1e-12)
    assert side.loc[("R3", "PL"), "literal"] == pytest.approx(literal.PL, rel=1e-12)
    assert side.loc[("R3", "L"), "paper"] == 1.56 and side.loc[("R3", "stroke_amp_deg"), "paper"] == 72.2
    import math
    assert side.loc[("R3", "stroke_amp_deg"), "literal"] == pytest.approx(math.degrees(literal.stroke_amp), rel=1e-12)
    assert side.loc[("R1", "rotation_amp_deg"), "relation"] == ">"
    t2 = pd.read_csv(smoke / "table_ii.csv").set_index("case")
    assert t2.loc["R3", "L"] == pytest.approx(default.L, rel=1e-12)  # the primary's own sections: the default
    md = (smoke / "reproduction.md").read_text()
    assert "## The readings side by side" in md
    assert "| case | quantity | unit | relation | paper | paper-implied | paper-pitch | literal |" in md
    assert f"| R3 | L | - | = | 1.56 | {default.L:.4g} | {pitch.L:.4g} | {literal.L:.4g} |" in md


@pytest.mark.slow
def test_claims_side_by_side_have_both_readings(smoke):
    side = pd.read_csv(smoke / "readings_claims.csv")
    assert list(side["id"]) == [c.id for c in claims.CLAIMS]
    for lab in ("paper-implied", "paper-pitch", "literal"):
        assert set(side[f"verdict {lab}"]) <= set(claims.VERDICTS)
        assert side[f"evidence {lab}"].notna().all()
    # the primary's claims section is the paper-implied column
    own = pd.read_csv(smoke / "claims.csv")
    assert list(own["verdict"]) == list(side["verdict paper-implied"])
    # R3's Table II claim quotes each model's own L
    ev = side.set_index("id").loc["III.R3"]
    t2 = pd.read_csv(smoke / "readings_table_ii.csv").set_index(["case", "quantity"])
    assert f"L {t2.loc[('R3', 'L'), 'literal']:.4g} vs 1.56" in ev["evidence literal"]
    assert f"L {t2.loc[('R3', 'L'), 'paper-implied']:.4g} vs 1.56" in ev["evidence paper-implied"]
    md = (smoke / "reproduction.md").read_text()
    assert "| id | claim | paper-implied | paper-pitch | literal |" in md
    record = json.loads((smoke / "run.json").read_text())
    assert set(record["claims_by_reading"]) == {"paper-implied", "paper-pitch", "literal"}
    assert record["verdict_counts"]["literal"] == claims.verdict_counts(side.to_dict("records"), "literal")
    assert sum(record["verdict_counts"]["paper-implied"].values()) == len(claims.CLAIMS)
    assert record["reading"] == "paper-implied"


@pytest.mark.slow
def test_the_report_says_the_default_is_the_paper_implied_reading(smoke):
    md = (smoke / "reproduction.md").read_text()
    head = md.split("## The readings side by side")[0]
    assert "the **paper-implied** reading (primary; the default `dynamics.Conventions()` is the paper-implied" in head
    assert "## Which reading is the default, and why" in head and "Power audit" in head
    assert "default are the literal" not in md and "defaults stay the literal" not in md


def test_the_module_and_the_default_paragraph_name_the_paper_implied_default():
    import studies.reproduce as reproduce
    from studies.audit import power_audit
    from studies.reproduce import default_reading_section
    doc = " ".join(reproduce.__doc__.split())
    assert "by default the paper-implied reading ``dynamics.Conventions()``" in doc
    assert "The defaults are the literal reading" not in doc
    text = "\n".join(default_reading_section("literal"))
    r3 = next(r for r in power_audit() if r["case"] == "R3")
    assert "is the **paper-implied** reading" in text and f"{r3['ratio_literal']:.2f} x that bound" in text
    assert "primary model is **literal**" in text


@pytest.mark.slow
def test_every_written_column_is_in_the_data_dictionary(smoke):
    from tests.studies._columns import check_folder
    check_folder(None, "reproduce", smoke)


@pytest.fixture(scope="module")
def smoke_paper_pitch(tmp_path_factory):
    """One smoke run of the paper-pitch reading: the record reproduce_smoke holds the numbers of the
    paper's rotational coefficient (the default before 2026-12-21)."""
    out = tmp_path_factory.mktemp("reproduce_smoke_paper_pitch")
    assert main(["--smoke", "--out", str(out), "--reading", "paper-pitch"]) == 0
    return out


@pytest.mark.slow
def test_numbers_are_those_recorded_before_the_refactor(smoke_paper_pitch):
    from tests.studies._regression import check
    # the record's primary was labelled paper-implied, the name its model (the paper-implied drive
    # with the paper's thin-airfoil rotational coefficient) had then; the 0.775 reading that now
    # holds that name is new beside it and not in the record
    check(smoke_paper_pitch, "reproduce_smoke", relabel={"paper-pitch": "paper-implied", "paper-implied": None})
