"""ocp.parallel.store: the resumable CSV of a sweep and its model record."""
import math

import pytest

from dynamics import Conventions, ModelSpec
from ocp.parallel.grid import COLUMNS
from ocp.parallel.store import SweepStore
from ocp.parallel.sweep import run_sweep
from tests.ocp.parallel._cases import FAST, GRID, read_rows


def test_resume_after_stop_computes_only_missing_rows(tmp_path):
    full = tmp_path / "full.csv"
    part = tmp_path / "part.csv"
    r_full = run_sweep(GRID, full, FAST, workers=1, progress=False)
    assert r_full.complete and r_full.n_computed == len(GRID)
    r1 = run_sweep(GRID, part, FAST, workers=1, max_cases=2, progress=False)
    assert (r1.n_computed, r1.complete) == (2, False)
    assert len(read_rows(part)) == 2
    r2 = run_sweep(GRID, part, FAST, workers=1, progress=False)
    assert (r2.n_resumed, r2.n_computed, r2.complete) == (2, len(GRID) - 2, True)
    r3 = run_sweep(GRID, part, FAST, workers=1, progress=False)
    assert (r3.n_resumed, r3.n_computed) == (len(GRID), 0)
    rows = read_rows(part)
    keys = [(r["k_r"], r["k_d"], r["k_s"], r["C_in"]) for r in rows]
    assert len(keys) == len(set(keys)) == len(GRID)
    by_key = {(r["k_r"], r["k_d"]): r for r in read_rows(full)}
    for r in rows:  # same text: the same numbers to the last digit
        assert r == by_key[(r["k_r"], r["k_d"])]


def test_resume_drops_a_half_written_last_line(tmp_path):
    path = tmp_path / "sweep.csv"
    run_sweep(GRID, path, FAST, workers=1, max_cases=3, progress=False)
    text = path.read_text()
    lines = text.splitlines(keepends=True)
    path.write_text("".join(lines[:-1]) + lines[-1][: len(lines[-1]) // 2])  # killed mid-write
    store = SweepStore(path)
    assert len(store.done) == 2
    rep = run_sweep(GRID, path, FAST, workers=1, progress=False)
    assert (rep.n_resumed, rep.n_computed, rep.complete) == (2, len(GRID) - 2, True)
    assert len(read_rows(path)) == len(GRID)


def test_resume_recomputes_every_row_that_is_not_a_finished_case(tmp_path):
    # the rows' statuses below (which cases of GRID finish "ok") are the model's without added mass
    # and with the paper's rotational coefficient
    spec = ModelSpec(conventions=Conventions(added_mass="none", rotational_coefficient="thin_airfoil"))
    path = tmp_path / "sweep.csv"
    run_sweep(GRID, path, FAST, workers=1, progress=False, spec=spec)
    good = path.read_text().splitlines()
    header, rows = good[0], good[1:]
    assert [r.endswith(",ok") for r in rows] == [False, True, True, False, True, True]

    def field(line, i, value):
        values = line.split(",")
        values[i] = value
        return ",".join(values)

    cut = [rows[0].rsplit(",", 3)[0],   # a line cut by a kill, but ending in a newline
           field(rows[3], -1, ""),      # empty status
           field(rows[1], -1, "maybe"),  # unknown status
           field(rows[2], 4, ""),       # "ok" without L
           field(rows[4], 5, "nan")]    # "ok" with PL = NaN
    path.write_text("\n".join([header, *cut, rows[5]]) + "\n")
    store = SweepStore(path)
    assert store.n_dropped == 5 and len(store.done) == 1
    # the file is a valid CSV of its finished rows only
    assert path.read_text().splitlines() == [header, rows[5]]
    rep = run_sweep(GRID, path, FAST, workers=1, progress=False, spec=spec)
    assert (rep.n_resumed, rep.n_computed, rep.complete) == (1, len(GRID) - 1, True)
    again = read_rows(path)
    assert len(again) == len(GRID)
    with open(tmp_path / "ref.csv", "w") as fh:
        fh.write("\n".join(good) + "\n")
    assert sorted(map(tuple, (r.values() for r in again))) == sorted(
        map(tuple, (r.values() for r in read_rows(tmp_path / "ref.csv"))))


def test_a_failed_row_with_commas_in_its_message_is_kept(tmp_path):
    path = tmp_path / "sweep.csv"
    store = SweepStore(path)
    row = {c: math.nan for c in COLUMNS}
    row.update(k_r=1.0, k_d=2.0, k_s=3.0, C_in=4.0, region="", status="failed: RuntimeError: a, b\nc")
    assert store.append(row) and not store.append(row)
    again = SweepStore(path)
    assert again.n_dropped == 0 and again.done[(1.0, 2.0, 3.0, 4.0)]["status"] == "failed: RuntimeError: a, b c"


def test_pool_rows_are_written_before_their_chunk_ends(tmp_path, monkeypatch):
    # one chunk of every case: the rows must reach the file one by one, not with the chunk
    seen = []
    append = SweepStore.append

    def spy(self, row):
        new = append(self, row)
        if new:
            seen.append(len(read_rows(self.path)))
        return new

    monkeypatch.setattr(SweepStore, "append", spy)
    rep = run_sweep(GRID, tmp_path / "s.csv", FAST, workers=2, chunk_size=len(GRID), progress=False)
    assert rep.complete and seen == list(range(1, len(GRID) + 1))


def test_store_recovers_a_half_written_header(tmp_path):
    path = tmp_path / "sweep.csv"
    path.write_text(",".join(COLUMNS)[:10])
    assert SweepStore(path).done == {}
    assert path.read_text() == ",".join(COLUMNS) + "\n"


def test_store_refuses_a_foreign_csv(tmp_path):
    path = tmp_path / "sweep.csv"
    path.write_text("a,b\n1,2\n")
    with pytest.raises(ValueError, match="expected k_r,k_d"):
        SweepStore(path)


def test_a_model_record_without_an_insect_label_is_the_same_model(tmp_path):
    # sweeps recorded before the insect label existed are resumed when their numbers agree
    import json

    from ocp.parallel.store import model_record, model_record_path

    path = tmp_path / "s.csv"
    run_sweep(GRID, path, FAST, workers=1, max_cases=2, progress=False)
    old = model_record()
    del old["insect"]
    model_record_path(path).write_text(json.dumps(old))
    rep = run_sweep(GRID, path, FAST, workers=1, progress=False)
    assert (rep.n_resumed, rep.complete) == (2, True)


def _finished_row(k_r):
    return ",".join([f"{k_r:g}", "70", "33.92", "21"] + ["1.0"] * (len(COLUMNS) - 6) + ["1", "ok"])


@pytest.mark.parametrize("content, why", [
    (b"k_r,k_d\r1,2\r3,4\r", "carriage returns"),                      # CR-only line endings
    (("k_r" + ",".join(COLUMNS)[3:] + "\r\n").encode(), "carriage returns"),  # CRLF
    (bytes(range(256)) * 4, "not UTF-8"),                               # binary
    (b"hello, not a sweep", "no line of it is the header"),            # one line of something else
])
def test_a_file_that_is_not_ours_is_refused_and_left_as_it_is(tmp_path, content, why):
    """Such files were truncated to the header on resume ("0 resumed")."""
    path = tmp_path / "sweep.csv"
    path.write_bytes(content)
    with pytest.raises(ValueError, match=why):
        SweepStore(path)
    assert path.read_bytes() == content


def test_two_rows_of_one_case_are_refused_and_left_as_they_are(tmp_path):
    """The later row used to win silently."""
    assert _finished_row(2).count(",") == len(COLUMNS) - 1
    path = tmp_path / "sweep.csv"
    text = ",".join(COLUMNS) + "\n" + _finished_row(2) + "\n" + _finished_row(14) + "\n" + _finished_row(2) + "\n"
    path.write_text(text)
    with pytest.raises(ValueError, match="two rows for the case k_r = 2, k_d = 70"):
        SweepStore(path)
    assert path.read_text() == text


def test_model_records_differ_by_their_prescribed_angles_not_by_its_label():
    from dynamics import ModelSpec
    from dynamics.prescribed import Prescription
    from ocp.parallel.store import model_record, same_model

    free = model_record(ModelSpec())
    held = model_record(ModelSpec(prescription=Prescription.held("theta")))
    relabelled = model_record(ModelSpec(prescription=Prescription.held("theta", source="other words")))
    assert not same_model(free, held) and same_model(held, relabelled) and same_model(free, model_record())
