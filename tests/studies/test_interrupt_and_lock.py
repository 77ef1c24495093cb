"""Issue 24: Ctrl-C stops a study with exit status 130 and one line, keeping what was finished;
one writer per results folder (an OS lock, ``studies._common.lock_out``), a second run into a
running one's folder is refused with exit 2 naming it and changes nothing there."""
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from ocp import interrupt
from studies import _common

ROOT = Path(__file__).resolve().parents[2]


# --- Ctrl-C -----------------------------------------------------------------------------
def test_run_main_maps_keyboard_interrupt_to_130_and_one_line(capsys):
    def main(argv):
        raise KeyboardInterrupt

    assert _common.run_main(main, []) == _common.INTERRUPTED == 130
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].endswith("interrupted; the results folder keeps what was finished")


def test_run_main_takes_an_error_after_a_swallowed_interrupt_for_the_interrupt(capsys):
    def main(argv):
        interrupt.note_interrupt()  # Ctrl-C inside CasADi, which raised its own error for it
        raise RuntimeError("CVode returned CV_RHSFUNC_FAIL")

    assert _common.run_main(main, []) == 130
    assert "interrupted" in capsys.readouterr().err
    assert _common.run_main(lambda argv: 0, []) == 0  # an interrupt handled before does not count


def _default_sigint():
    """In the child: SIGINT at its default, as in a terminal (a shell's background job has it
    ignored, and Python would then keep ignoring it)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _snapshot(folder: Path) -> dict:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


@pytest.mark.slow
def test_sigint_during_the_shooting_refinement_exits_130_and_writes_no_optima(tmp_path):
    out = tmp_path / "b"
    proc = subprocess.Popen([sys.executable, "-u", "-m", "studies.category_b", "--quick", "--c-in", "21",
                             "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT,
                            preexec_fn=_default_sigint)
    tic = time.perf_counter()
    try:
        for line in proc.stdout:
            if line.startswith("refining"):  # the CVODES shooting refinement starts
                time.sleep(0.3)
                proc.send_signal(signal.SIGINT)
                break
        else:
            pytest.fail("the run never reached the refinement")
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 130, err
    assert err.strip().splitlines()[-1] == \
        "python -m studies.category_b: interrupted; the results folder keeps what was finished"
    assert time.perf_counter() - tic < 30
    # nothing half done is a result: no optima, no temporaries left by an interrupted write
    assert sorted(p.name for p in out.iterdir()) == [".lock", "fingerprint.json"]


# --- one writer per folder ----------------------------------------------------------------
HOLDER = textwrap.dedent("""
    import sys, time
    from pathlib import Path
    from studies._common import lock_out
    assert lock_out(Path(sys.argv[1]), "python -m studies.holder --test") is None
    print("locked", flush=True)
    time.sleep(120)
""")


def test_lock_out_is_held_once_per_process_and_a_probe_changes_nothing(tmp_path):
    assert _common.lock_out(tmp_path, "x", probe=True) is None
    assert list(tmp_path.iterdir()) == []  # nothing to hold: no lock file made
    assert _common.lock_out(tmp_path, "first") is None
    assert _common.lock_out(tmp_path, "again") is None  # this process's already
    assert (tmp_path / _common.LOCK).read_text() == f"pid {os.getpid()}: first\n"
    assert _common.LOCK not in _common.RESULT_MARKERS and _common.LOCK.startswith(".")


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
    assert "python -m studies.cases --quick --out" in (out / _common.LOCK).read_text()  # the last writer
