"""Ctrl-C stops a study with exit status 130 and one line, keeping what was finished;
one writer per results folder (an OS lock, ``studies.records.lock_out``), a second run into a
running one's folder is refused with exit 2 naming it and changes nothing there."""
import os
import random
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pandas as pd
import pytest

from ocp import interrupt
from studies import cli, records

ROOT = Path(__file__).resolve().parents[2]


# --- Ctrl-C -----------------------------------------------------------------------------
def test_run_main_maps_keyboard_interrupt_to_130_and_one_line(capsys):
    def main(argv):
        raise KeyboardInterrupt

    assert cli.run_main(main, []) == cli.INTERRUPTED == 130
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].endswith("interrupted; the results folder keeps what was finished")


def test_run_main_takes_an_error_after_a_swallowed_interrupt_for_the_interrupt(capsys):
    def main(argv):
        interrupt.note_interrupt()  # Ctrl-C inside CasADi, which raised its own error for it
        raise RuntimeError("CVode returned CV_RHSFUNC_FAIL")

    assert cli.run_main(main, []) == 130
    assert "interrupted" in capsys.readouterr().err
    assert cli.run_main(lambda argv: 0, []) == 0  # an interrupt handled before does not count


def _default_sigint():
    """In the child: SIGINT at its default, as in a terminal (a shell's background job has it
    ignored, and Python would then keep ignoring it)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _snapshot(folder: Path, dot_files: bool = True) -> dict:
    """File name -> bytes of every file in ``folder``; ``dot_files=False``: the result files only
    (.lock holds the last writer's pid by design)."""
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if dot_files or not p.name.startswith(".")}


def _interrupted_at_refinement(cmd) -> tuple[int, str]:
    """Run ``cmd`` (a category study), send SIGINT 0.3 s after it prints that the CVODES shooting
    refinement starts; its exit code and stderr."""
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT,
                            preexec_fn=_default_sigint)
    try:
        for line in proc.stdout:
            if line.startswith("refining"):
                time.sleep(0.3)
                proc.send_signal(signal.SIGINT)
                break
        else:
            pytest.fail("the run never reached the refinement")
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    return proc.returncode, err


@pytest.mark.slow
def test_sigint_during_the_shooting_refinement_exits_130_and_writes_no_optima(tmp_path):
    out = tmp_path / "b"
    tic = time.perf_counter()
    code, err = _interrupted_at_refinement([sys.executable, "-u", "-m", "studies.category_b", "--quick", "--c-in",
                                            "21", "--out", str(out)])
    assert code == 130, err
    assert err.strip().splitlines()[-1] == \
        "python -m studies.category_b: interrupted; the results folder keeps what was finished"
    assert time.perf_counter() - tic < 30
    # nothing half done is a result: no optima, no temporaries left by an interrupted write
    assert sorted(p.name for p in out.iterdir()) == [".lock", "fingerprint.json"]


# --- one writer per folder ----------------------------------------------------------------
HOLDER = textwrap.dedent("""
    import sys, time
    from pathlib import Path
    from studies.records import lock_out
    assert lock_out(Path(sys.argv[1]), "python -m studies.holder --test") is None
    print("locked", flush=True)
    time.sleep(120)
""")


def test_lock_out_is_held_once_per_process_and_a_probe_changes_nothing(tmp_path):
    assert records.lock_out(tmp_path, "x", probe=True) is None
    assert list(tmp_path.iterdir()) == []  # nothing to hold: no lock file made
    assert records.lock_out(tmp_path, "first") is None
    assert records.lock_out(tmp_path, "again") is None  # this process's already
    assert (tmp_path / records.LOCK).read_text() == f"pid {os.getpid()}: first\n"
    assert records.LOCK not in records.RESULT_MARKERS and records.LOCK.startswith(".")


def test_a_run_into_a_locked_folder_is_refused_naming_the_holder_then_goes_through(tmp_path):
    out = tmp_path / "cases"
    out.mkdir()
    holder = subprocess.Popen([sys.executable, "-c", HOLDER, str(out)], stdout=subprocess.PIPE, text=True, cwd=ROOT)
    try:
        assert holder.stdout.readline().strip() == "locked"
        before = _snapshot(out)
        for extra in ([], ["--force"]):  # --force overrides other settings, never a running writer
            proc = subprocess.run([sys.executable, "-m", "studies.cases", "--quick", "--out", str(out), *extra],
                                  capture_output=True, text=True, cwd=ROOT, timeout=120)
            assert proc.returncode == 2, proc.stderr
            lines = proc.stderr.strip().splitlines()
            assert len(lines) == 1 and f"pid {holder.pid}" in lines[0], proc.stderr
            assert "python -m studies.holder --test" in lines[0] and "another run" in lines[0]
            assert proc.stdout == "" and _snapshot(out) == before
    finally:
        holder.kill()
        holder.wait(timeout=30)
    # the OS released the killed holder's lock; its file stays and claims nothing
    proc = subprocess.run([sys.executable, "-m", "studies.cases", "--quick", "--out", str(out)],
                          capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert (out / "table_ii.csv").is_file() and (out / "fingerprint.json").is_file()
    assert "python -m studies.cases --quick --out" in (out / records.LOCK).read_text()  # the last writer


# --- Ctrl-C during the final writes: all of them, then exit 130 -----------------------------
def test_a_sigint_between_two_final_writes_lets_both_happen_then_exits_130(tmp_path, capsys, sigint_handled,
                                                                             signal_self):
    def main(argv):
        with interrupt.deferred_interrupt():
            (tmp_path / "optima.csv").write_text("new\n")
            signal_self()  # the handler has run: without the block KeyboardInterrupt would be raised here
            (tmp_path / "summary.json").write_text("new\n")
        (tmp_path / "after.txt").write_text("never\n")
        return 0

    assert cli.run_main(main, []) == 130
    assert sorted(p.name for p in tmp_path.iterdir()) == ["optima.csv", "summary.json"]
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].endswith("interrupted; the results folder keeps what was finished")


@pytest.mark.slow
def test_sigint_during_a_rerun_keeps_the_previous_results_byte_for_byte(tmp_path):
    """A second, identical run into a finished folder recomputes everything (a category study does
    not resume, and its fingerprint is the same, so nothing is refused); Ctrl-C in its refinement
    leaves the first run's files exactly, none of the new ones and no temporary. Ctrl-C in a third
    run's final writes lets them all happen first (ocp.interrupt.deferred_interrupt)."""
    out = tmp_path / "b"
    cmd = [sys.executable, "-u", "-m", "studies.category_b", "--quick", "--c-in", "21", "--out", str(out)]
    first = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=900, preexec_fn=_default_sigint)
    assert first.returncode == 0, first.stderr
    before = _snapshot(out, dot_files=False)
    assert {"fingerprint.json", "optima.csv", "summary.json", "table_iv.csv", "kinematics.csv", "run.json",
            "fig8_optima.png", "fig9_wing.png"} <= set(before)
    code, err = _interrupted_at_refinement(cmd)
    assert code == 130, err
    assert _snapshot(out, dot_files=False) == before
    assert [p.name for p in out.iterdir() if p.name.startswith(".")] == [".lock"]
    # Ctrl-C as the final writes begin (optima.csv replaced: a new inode, its bytes may be the same):
    # they all happen, then exit 130, so every result file is this run's
    inodes = {name: (out / name).stat().st_ino for name in before if name != "fingerprint.json"}
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT,
                            preexec_fn=_default_sigint)
    try:
        deadline = time.monotonic() + 600
        while (out / "optima.csv").stat().st_ino == inodes["optima.csv"] and proc.poll() is None \
                and time.monotonic() < deadline:
            time.sleep(0.001)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 130, err
    assert err.strip().splitlines()[-1] == \
        "python -m studies.category_b: interrupted; the results folder keeps what was finished"
    assert sorted(_snapshot(out, dot_files=False)) == sorted(before)
    assert [name for name, ino in inodes.items() if (out / name).stat().st_ino == ino] == []


# --- a sweep interrupted at random points, then resumed, is one uninterrupted sweep ---------
def _stored_rows(path: Path) -> int:
    """Whole data lines of a sweep.csv (the store flushes each finished case as one line)."""
    try:
        text = path.read_text()
    except OSError:
        return 0
    return max(0, text.count("\n") - 1)


def _sweep_frame(folder: Path, name: str = "sweep.csv") -> pd.DataFrame:
    from ocp.parallel.grid import KEY_COLUMNS

    df = pd.read_csv(folder / name)
    return df.sort_values(list(KEY_COLUMNS)).reset_index(drop=True) if name == "sweep.csv" else df


@pytest.mark.slow
def test_a_sweep_interrupted_five_times_then_resumed_equals_one_uninterrupted_run(tmp_path):
    """Five runs into B, each sent SIGINT at a seeded random point: as the sweep starts, mid-sweep
    (after this run has stored a random number of new rows, up to half of those missing: rows are
    flushed as their batch of cases finishes, a few ms apart, so the point is found by watching
    the file rather than by the clock), and once every case is stored (during the final writes,
    held to their end, or after); then one run to the end. B's rows equal A's. A 437-case grid:
    the batched RK4 runs the 9 cases of --quick's own grid in one go, too fast to interrupt
    in the middle."""
    from ocp.parallel.grid import COLUMNS, KEY_COLUMNS

    def sweep(folder):
        return subprocess.Popen([sys.executable, "-u", "-m", "studies.sweep", "--quick", "--k-r", "2", "20", "1",
                                 "--k-d", "30", "2010", "90", "--out", str(folder)],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT,
                                preexec_fn=_default_sigint)

    a, b = tmp_path / "A", tmp_path / "B"
    ref = sweep(a)
    _, err = ref.communicate(timeout=600)
    assert ref.returncode == 0, err
    n_cases = _stored_rows(a / "sweep.csv")
    assert n_cases == 19 * 23
    rng = random.Random(24)
    seen = []
    for attempt in range(5):
        proc = sweep(b)
        try:
            # its first line, "sweep: 9 cases ...", comes just before run_sweep starts computing
            assert proc.stderr.readline().startswith(f"sweep: {n_cases} cases"), "the sweep did not start"
            stored = _stored_rows(b / "sweep.csv")
            if attempt == 0:
                pass  # as it starts: its workers are spawning
            elif stored < n_cases:
                target = stored + rng.randint(1, max(1, (n_cases - stored) // 2))
                deadline = time.monotonic() + 120
                while _stored_rows(b / "sweep.csv") < target and proc.poll() is None and time.monotonic() < deadline:
                    time.sleep(0.001)
                time.sleep(rng.uniform(0.0, 0.01))
            else:
                time.sleep(rng.uniform(0.0, 4.0))  # the final writes (region column, figure, run.json) or after
            proc.send_signal(signal.SIGINT)
            _, err = proc.communicate(timeout=120)
        finally:
            proc.kill()
        assert proc.returncode in (130, 0), err  # 0: it finished before the signal
        if proc.returncode == 130:
            assert err.strip().splitlines()[-1] == \
                "python -m studies.sweep: interrupted; the results folder keeps what was finished"
        seen.append((proc.returncode, _stored_rows(b / "sweep.csv")))
    assert seen[0][0] == 130 and seen[0][1] < n_cases, seen
    assert any(rc == 130 and 0 < n < n_cases for rc, n in seen), f"no interrupt landed mid-sweep: {seen}"
    last = sweep(b)
    _, err = last.communicate(timeout=600)
    assert last.returncode == 0, err
    ra, rb = _sweep_frame(a), _sweep_frame(b)
    assert list(rb.columns) == list(COLUMNS) and len(rb) == n_cases
    assert not rb.duplicated(list(KEY_COLUMNS)).any()
    # the RK4 is deterministic: the same numbers to the last bit, the same statuses and regions
    pd.testing.assert_frame_equal(rb, ra, check_exact=True)
    pd.testing.assert_frame_equal(_sweep_frame(b, "regions.csv"), _sweep_frame(a, "regions.csv"), check_exact=True)
