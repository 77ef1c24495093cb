"""Smoke run of benchmarks/bench_head_to_head.py --quick: both methods, workers spawned, figures printed."""
import re
import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_head_to_head.py"


@pytest.mark.slow
def test_quick_head_to_head_runs_both_methods_side_by_side():
    proc = subprocess.run([sys.executable, str(BENCH), "--quick", "--repeat", "2", "--workers", "2",
                           "--categories", "A", "--min-lift", "0.08"],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = proc.stdout
    assert "2 worker(s)" in out and "2 process(es)" in out
    line = next(ln for ln in out.splitlines() if ln.startswith("  L >= 0.08"))
    ratios = [float(r) for r in re.findall(r"ratio opt ([0-9.]+)x, all ([0-9.]+)x", line)[0]]
    assert all(r > 0 for r in ratios) and ratios[0] >= ratios[1]  # the checks only add time
    assert "optimizing times of the 2 runs" in out
    assert re.search(r"collocation ok, PL 0\.\d+", line)
