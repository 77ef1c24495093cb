"""studies.cli, records and atomic: --reading and --set turned into Conventions and Analysis, the output
folder's fingerprint and run record, the atomic writers; the one-line errors."""
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from dynamics import Conventions
from dynamics.conventions import READINGS
from ocp.analysis import Analysis, reading
from studies import atomic, cases, category_a, category_b, cli, limit_cycles, records, reproduce, sweep


def _conventions(*argv):
    parser = cli.make_parser("x", "test")
    return cli.conventions_from_args(parser, parser.parse_args(list(argv)))


def _both(*argv):
    parser = cli.make_parser("x", "test")
    args = parser.parse_args(list(argv))
    return cli.conventions_from_args(parser, args), cli.analysis_from_args(parser, args)


def test_default_is_the_paper_implied_reading():
    assert _conventions() == Conventions() == Conventions.reading("paper-implied")
    assert _both() == reading("paper-implied") == (Conventions(), Analysis())
    parser = cli.make_parser("x", "test")
    assert set(parser._option_string_actions["--reading"].choices) == set(READINGS)


def test_reading_then_set_in_order_with_each_fields_type():
    assert _both("--reading", "literal") == reading("literal")
    # --set routes each name to its dataclass
    assert _both("--set", "drive_reference=f_squared", "--set", "rotational_coefficient=thin_airfoil",
                 "--set", "fourier_basis=sin") == reading("literal")
    # --set applies after the reading, and the last of a name wins: literal less its drive scale
    # and sine basis is paper-pitch (it keeps the literal's thin-airfoil rotational coefficient)
    assert _both("--reading", "literal", "--set", "drive_reference=f_omega",
                 "--set", "fourier_basis=sin", "--set", "fourier_basis=cos") == reading("paper-pitch")
    assert _both("--reading", "literal", "--set", "drive_reference=f_omega", "--set", "fourier_basis=cos",
                 "--set", "rotational_coefficient=thin_airfoil",
                 "--set", "rotational_coefficient=0.775") == (Conventions(), Analysis())
    conv, an = _both("--set", "chord_side=1", "--set", "lift_wings=1", "--set", "smoothing=0",
                     "--set", "include_gravity=false",
                     "--set", "include_aerodynamics=1", "--set", "n_blade_elements=40",
                     "--set", "n_blade_elements=50", "--set", "euler_sequence=zyx")
    assert conv == Conventions(chord_side=1, smoothing=0.0, include_gravity=False,
                               include_aerodynamics=True, n_blade_elements=50, euler_sequence="zyx")
    assert an == Analysis(lift_wings=1) and type(an.lift_wings) is int
    assert type(conv.chord_side) is int and type(conv.smoothing) is float and conv.include_gravity is False
    assert conv.reading_name() == "custom"
    assert _conventions("--set", "include_gravity=TRUE").include_gravity is True
    # a field that takes a name or a number
    assert _conventions("--set", "rotational_coefficient=0.775").rotational_coefficient == 0.775
    assert _conventions("--set", "rotational_coefficient=2").rotational_coefficient == 2.0
    assert _conventions("--set", "rotational_coefficient=thin_airfoil") == Conventions.reading("paper-pitch")
    assert _conventions("--set", "added_mass=flat_plate_no_munk").added_mass == "flat_plate_no_munk"


@pytest.mark.parametrize("item, words", [
    ("drive_referense=f_squared", "unknown field 'drive_referense'"),
    ("amplitude_bound=1.2", "unknown field 'amplitude_bound'"),  # a problem option: --amplitude-bound
    ("lift_wings=3", "lift_wings must be one of"),
    ("drive_reference=f_cubed", "drive_reference must be one of"),
    ("drive_reference", "expects NAME=VALUE"),
    ("=f_squared", "expects NAME=VALUE"),
    ("include_gravity=yes", "include_gravity must be true or false"),
    ("n_blade_elements=1.5", "n_blade_elements must be an integer"),
    ("smoothing=abc", "smoothing must be a number"),
    ("smoothing=-1", "smoothing must be a finite number in [0, 0.1]"),
    ("chord_side=2", "chord_side must be one of"),
    ("rotational_coefficient=fitted", "rotational_coefficient must be one of ('thin_airfoil',) or a number"),
    ("rotational_coefficient=0", "rotational_coefficient must be 'thin_airfoil' or a nonzero finite number"),
])
def test_bad_set_is_a_one_line_parser_error(capsys, item, words):
    with pytest.raises(SystemExit) as err:
        _conventions("--set", item)
    assert err.value.code == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and words in lines[0] and "--set" in lines[0]


@pytest.mark.parametrize("item, words", [
    ("no_such_field=1", "unknown field 'no_such_field'"),
    ("drive_reference=f_cubed", "drive_reference must be one of ('f_omega', 'f_squared')"),
    ("drive_reference", "expects NAME=VALUE"),
])
def test_cli_bad_set_exits_2_with_one_line_before_computing(tmp_path, item, words):
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "studies.cases", "--out", str(out), "--quick", "--set", item],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and words in lines[0], proc.stderr
    assert "Traceback" not in proc.stderr and proc.stdout == ""
    assert not out.exists()


@pytest.mark.parametrize("main", [cases.main, limit_cycles.main, sweep.main, category_a.main, category_b.main,
                                  reproduce.main], ids=["cases", "limit_cycles", "sweep", "category_a", "category_b",
                                                        "reproduce"])
@pytest.mark.parametrize("args", [["--set", "drive_reference=f_cubed"], ["--reading", "figurative"]])
def test_every_study_takes_the_model_options(tmp_path, capsys, main, args):
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as err:
        main(["--out", str(out), "--quick", *args])
    assert err.value.code == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and ("--set" in lines[0] or "--reading" in lines[0])
    assert not out.exists()  # refused before anything was computed or written


def test_run_record_has_the_conventions_the_analysis_and_their_reading(tmp_path):
    for (conv, an), name in ((reading("paper-implied"), "paper-implied"), (reading("literal"), "literal"),
                             ((Conventions(), Analysis(lift_wings=1)), "custom"),
                             ((Conventions.reading("literal"), Analysis()), "custom")):
        records.write_run_record(tmp_path, "x", conventions=conv, analysis=an, started=0.0)
        record = json.loads((tmp_path / "run.json").read_text())
        assert record["reading"] == name
        assert record["conventions"] == json.loads(json.dumps(conv.as_dict()))
        assert record["analysis"] == an.as_dict()
        assert math.isclose(record["conventions"]["smoothing"], conv.smoothing)


# --- output folders ---------------------------------------------------------------------
def _parsed(*argv, study="x"):
    parser = cli.make_parser(study, "test")
    return parser, parser.parse_args(list(argv))


def test_a_quick_run_defaults_to_its_own_folder():
    assert _parsed()[1].out == Path("results/x")
    assert _parsed("--quick")[1].out == Path("results/x-quick")
    assert _parsed("--quick", "--out", "elsewhere")[1].out == Path("elsewhere")


def test_same_settings_may_write_again_other_settings_need_force(tmp_path, capsys):
    out = tmp_path / "out"
    parser, args = _parsed("--out", str(out))
    assert records.prepare_out(parser, args, "x", Conventions(), {"c_in": [21.0]}) == out
    record = json.loads((out / records.FINGERPRINT).read_text())
    assert record["study"] == "x" and record["quick"] is False and record["options"] == {"c_in": [21.0]}
    assert record["conventions"] == json.loads(json.dumps(Conventions().as_dict()))
    assert record["package_version"] == records.package_version()
    records.prepare_out(parser, args, "x", Conventions(), {"c_in": [21.0]})  # a resume
    assert args.replaced is False
    with pytest.raises(SystemExit) as err:
        records.prepare_out(parser, args, "x", Conventions(), {"c_in": [19.0]})
    assert err.value.code == 2
    line = capsys.readouterr().err.strip()
    assert "\n" not in line and "options.c_in: [21.0] there, [19.0] here" in line and "--force" in line
    parser, forced = _parsed("--out", str(out), "--force")
    records.prepare_out(parser, forced, "x", Conventions(), {"c_in": [19.0]})
    assert forced.replaced is True
    assert json.loads((out / records.FINGERPRINT).read_text())["options"] == {"c_in": [19.0]}



def test_the_run_record_lists_what_the_run_wrote(tmp_path):
    import time
    (tmp_path / "old.csv").write_text("x\n")
    import os
    os.utime(tmp_path / "old.csv", (time.time() - 3600, time.time() - 3600))  # an hour old: not this run's
    started = time.perf_counter()
    atomic.write_csv(__import__("pandas").DataFrame({"a": [1]}), tmp_path / "table.csv", index=False)
    (tmp_path / records.FINGERPRINT).write_text("{}")
    records.write_run_record(tmp_path, "x", conventions=Conventions(), started=started)
    assert json.loads((tmp_path / "run.json").read_text())["files"] == ["table.csv"]


@pytest.mark.parametrize("files", [3, "table.csv", {"table.csv": 1}, None])
def test_a_run_record_whose_files_is_not_a_list_names_none(tmp_path, files):
    """A damaged run.json (``files`` not a list) neither stops the next run at its end nor makes
    --force delete anything it names."""
    import os
    import time
    (tmp_path / "run.json").write_text(json.dumps({"files": files}))
    (tmp_path / "table.csv").write_text("a\n1\n")
    os.utime(tmp_path / "table.csv", (time.time() - 3600, time.time() - 3600))  # an earlier run's
    assert records._remove_recorded_outputs(tmp_path) == ["run.json"]
    assert (tmp_path / "table.csv").is_file()
    (tmp_path / "run.json").write_text(json.dumps({"files": files}))
    started = time.perf_counter()
    atomic.write_csv(__import__("pandas").DataFrame({"a": [1]}), tmp_path / "new.csv", index=False)
    recorded = records.write_run_record(tmp_path, "x", conventions=Conventions(), started=started)
    assert recorded == json.loads((tmp_path / "run.json").read_text())["files"] == ["new.csv"]


def test_force_over_other_settings_removes_the_earlier_runs_outputs_first(tmp_path):
    """An interrupted forced run must not leave the old results under the new fingerprint; a
    file the old record does not name (the user's) stays."""
    out = tmp_path / "out"
    parser, args = _parsed("--out", str(out))
    records.prepare_out(parser, args, "x", Conventions(), {"c_in": [21.0]})
    (out / "optima.csv").write_text("old\n")
    (out / "notes.txt").write_text("mine\n")
    (out / "run.json").write_text(json.dumps({"files": ["optima.csv", "../escape.csv"]}))
    (tmp_path / "escape.csv").write_text("outside\n")
    parser, same = _parsed("--out", str(out))
    records.prepare_out(parser, same, "x", Conventions(), {"c_in": [21.0]})  # same settings: kept
    assert (out / "optima.csv").is_file() and (out / "run.json").is_file()
    parser, forced = _parsed("--out", str(out), "--force")
    records.prepare_out(parser, forced, "x", Conventions(), {"c_in": [19.0]})
    assert not (out / "optima.csv").exists() and not (out / "run.json").exists()
    assert (out / "notes.txt").read_text() == "mine\n" and (tmp_path / "escape.csv").is_file()

def test_out_that_cannot_hold_results_is_refused_and_nothing_is_left(tmp_path, capsys):
    a_file = tmp_path / "f"
    a_file.write_text("x")
    for out, words in ((a_file, "existing file"), (a_file / "a" / "b", "under the file"),
                       (Path("/proc/wingbeat-x/y"), "cannot write")):
        parser, args = _parsed("--out", str(out))
        with pytest.raises(SystemExit):
            records.prepare_out(parser, args, "x", None, {})
        assert words in capsys.readouterr().err
    assert a_file.read_text() == "x" and sorted(p.name for p in tmp_path.iterdir()) == ["f"]


def test_atomic_writes_replace_whole_or_leave_the_old_file(tmp_path):
    import pandas as pd
    from matplotlib.figure import Figure

    path = tmp_path / "a.json"
    atomic.atomic_write_text(path, "old")
    with pytest.raises(RuntimeError), atomic.atomic_path(path) as tmp:
        tmp.write_text("half")
        raise RuntimeError("crash while writing")
    assert path.read_text() == "old" and sorted(p.name for p in tmp_path.iterdir()) == ["a.json"]
    atomic.atomic_write_text(path, "new")
    assert path.read_text() == "new"
    atomic.write_csv(pd.DataFrame({"a": [1]}), tmp_path / "t.csv", index=False)
    assert (tmp_path / "t.csv").read_text() == "a\n1\n"
    atomic.save_figure(Figure(), tmp_path / "f.png")  # no pyplot, no backend chosen
    assert (tmp_path / "f.png").read_bytes()[:4] == b"\x89PNG"
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]
    # the path's suffix decides the format, not the temporary file's name; none: PNG
    atomic.save_figure(Figure(), tmp_path / "plain")
    assert (tmp_path / "plain").read_bytes()[:4] == b"\x89PNG"
    atomic.save_figure(Figure(), tmp_path / "f.svg")
    assert b"<svg" in (tmp_path / "f.svg").read_bytes()[:400]


# --- the insect and the model spec ------------------------------------------------------
def test_insect_defaults_to_the_fruit_fly_and_makes_the_spec():
    from dynamics import ModelSpec, insects

    parser, args = _parsed()
    assert args.insect == "fruit_fly"
    assert cli.spec_from_args(parser, args) == ModelSpec()
    for name in insects.names():
        parser, args = _parsed("--insect", name, "--reading", "literal")
        spec = cli.spec_from_args(parser, args)
        assert spec == ModelSpec(Conventions.reading("literal"), insects.get(name)) and spec.insect == name


def test_unknown_insect_is_one_line_and_exit_2(capsys):
    parser = cli.make_parser("x", "test")
    with pytest.raises(SystemExit) as err:
        parser.parse_args(["--insect", "dragon"])
    assert err.value.code == 2
    line = capsys.readouterr().err.strip()
    assert "\n" not in line and "--insect" in line and "fruit_fly" in line


def test_fingerprint_and_run_record_name_the_insect_and_its_numbers(tmp_path):
    from dataclasses import asdict

    from dynamics import ModelSpec, insects

    spec = ModelSpec.for_insect("hawkmoth")
    record = records.fingerprint("x", True, spec, {})
    assert record["insect"] == "hawkmoth" and record["morphology"] == spec.to_dict()["morphology"]
    assert record["conventions"] == json.loads(json.dumps(Conventions().as_dict()))
    # Conventions alone mean the fruit fly under them
    assert records.fingerprint("x", True, Conventions(), {})["insect"] == "fruit_fly"
    records.write_run_record(tmp_path, "x", spec=spec, started=0.0)
    run = json.loads((tmp_path / "run.json").read_text())
    assert run["insect"] == "hawkmoth" and run["model_digest"] == spec.digest()
    assert run["morphology"] == json.loads(json.dumps(asdict(insects.get("hawkmoth"))))
    assert run["morphology"]["source"].startswith("Manduca sexta")
    assert records.same_model(run, spec) and not records.same_model(run, ModelSpec())
    with pytest.raises(ValueError, match="not two different models"):
        records.write_run_record(tmp_path, "x", spec=spec, conventions=Conventions.reading("literal"), started=0.0)


def test_a_folder_of_another_insect_is_refused_and_an_old_fingerprint_is_the_fruit_fly(tmp_path, capsys):
    from dynamics import ModelSpec

    out = tmp_path / "out"
    parser, args = _parsed("--out", str(out))
    records.prepare_out(parser, args, "x", ModelSpec(), {"c_in": [21.0]})
    with pytest.raises(SystemExit) as err:
        records.prepare_out(parser, args, "x", ModelSpec.for_insect("bumblebee"), {"c_in": [21.0]})
    assert err.value.code == 2
    line = capsys.readouterr().err.strip()
    assert "insect: \"fruit_fly\" there, \"bumblebee\" here" in line
    # a fingerprint written before --insect existed records no morphology: it was the fruit fly's
    old = json.loads((out / records.FINGERPRINT).read_text())
    del old["insect"], old["morphology"]
    (out / records.FINGERPRINT).write_text(json.dumps(old))
    records.prepare_out(parser, args, "x", ModelSpec(), {"c_in": [21.0]})
    assert args.replaced is False
    (out / records.FINGERPRINT).write_text(json.dumps(old))
    with pytest.raises(SystemExit):
        records.prepare_out(parser, args, "x", ModelSpec.for_insect("robobee"), {"c_in": [21.0]})
    assert "robobee" in capsys.readouterr().err


def test_reproduce_refuses_another_insect_in_one_line(tmp_path, capsys):
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as err:
        reproduce.parse(["--out", str(out), "--quick", "--insect", "hawkmoth"])
    assert err.value.code == 2
    line = capsys.readouterr().err.strip()
    assert "\n" not in line and "fruit fly" in line and not out.exists()


@pytest.mark.parametrize("module", [cases, category_a, category_b, limit_cycles, reproduce, sweep])
def test_every_study_takes_insect(module, capsys):
    main = getattr(module, "main")
    with pytest.raises(SystemExit) as err:
        main(["--help"])
    assert err.value.code == 0 and "--insect" in capsys.readouterr().out


def test_a_study_runs_with_single_threaded_blas_and_gives_the_threads_back():
    """numpy's OpenBLAS and CasADi's (Ipopt's MUMPS) run one thread while a study runs, and
    every library's count is back afterwards."""
    import numpy  # noqa: F401  (BLAS loaded, so that threadpoolctl sees it)
    from threadpoolctl import threadpool_info

    from studies.cli import run_main

    def blas_threads():
        return {i["filepath"]: i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"}

    before = blas_threads()
    seen = {}

    def main(argv):
        seen.update(blas_threads())
        return 0

    assert run_main(main, []) == 0
    assert seen and set(seen.values()) == {1}
    import glob, os
    import casadi
    if glob.glob(os.path.join(os.path.dirname(casadi.__file__), "libcasadi-tp-openblas*")):
        assert any("libcasadi-tp-openblas" in path for path in seen)
    after = blas_threads()
    assert {p: after[p] for p in before} == before  # the limit holds only while the study runs
