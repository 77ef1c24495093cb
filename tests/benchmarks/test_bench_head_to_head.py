"""Smoke runs of benchmarks/bench_head_to_head.py --quick: collocation vs GA (workers spawned, figures
printed) and collocation vs CMA-ES (the uniform verification, time to target, the CMA-ES target, the PNG)."""
import re
import subprocess
import sys
from pathlib import Path

import pytest

from tests.studies._figures import PNG_MAGIC

BENCH = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_head_to_head.py"


@pytest.mark.slow
def test_quick_head_to_head_runs_both_methods_side_by_side(tmp_path):
    proc = subprocess.run([sys.executable, str(BENCH), "--quick", "--repeat", "2", "--workers", "2",
                           "--categories", "A", "--min-lift", "0.08", "--c-in", "21", "--seeds", "0",
                           "--methods", "collocation", "ga-nm", "--out", str(tmp_path / "anytime.png")],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = proc.stdout
    assert "2 worker(s)" in out and "2 process(es)" in out
    line = next(ln for ln in out.splitlines() if ln.startswith("  L >= 0.08"))
    ratios = [float(r) for r in re.findall(r"ratio opt ([0-9.]+)x, all ([0-9.]+)x", line)[0]]
    assert all(r > 0 for r in ratios) and ratios[0] >= ratios[1]  # the checks only add time
    assert "optimizing times of the 2 runs" in out
    assert re.search(r"collocation ok, PL 0\.\d+", line)


@pytest.mark.slow
def test_quick_head_to_head_with_cma_es_verifies_every_point_and_judges_the_target(tmp_path):
    png = tmp_path / "anytime.png"
    proc = subprocess.run([sys.executable, str(BENCH), "--quick", "--repeat", "1", "--workers", "1",
                           "--categories", "A", "--min-lift", "0.08", "--c-in", "21", "--seeds", "0",
                           "--methods", "collocation", "cma-es", "--out", str(png)],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = proc.stdout
    assert "cma-es: sigma0 0.25 from R3" in out and "budget 10x collocation's wall time" in out
    rows = {}
    for ln in out.splitlines():
        m = re.match(r"\s+(collocation|cma-es seed 0)\s+(\S+)\s+(yes|no)\s+(\S+)\s+(\S+)\s+\S+\s+(\d+)\s+"
                     r"([0-9.]+) s\s+([0-9.]+) s\s+(never|[0-9.]+ s)$", ln)
        if m:
            rows[m[1]] = m
    assert set(rows) == {"collocation", "cma-es seed 0"}, out[-3000:]
    coll, cma = rows["collocation"], rows["cma-es seed 0"]
    assert coll[2] == "ok" and coll[3] == "yes" and cma[2] == "ok" and cma[3] == "yes"
    # both find A's optimum at C_in = 21 (the same verified orbit PL to 1e-3)
    assert abs(float(cma[4]) / float(coll[4]) - 1) < 1e-3
    # CMA-ES reaches and verifies no later than its whole run (search + its one verification)
    if cma[9] != "never":
        assert float(cma[9].split()[0]) <= float(cma[7]) + 0.01
    line = next(ln for ln in out.splitlines() if ln.startswith("  L >= 0.08 A3: "))
    assert re.search(r"(met|NOT met): time to the best verified PL 0\.\d+: collocation [0-9.]+ s, CMA-ES median "
                     r"(never|[0-9.]+ s)", line)
    assert re.search(r"CMA-ES / collocation = ([0-9.]+x|n/a), needed >= 2x", line)
    assert "1 of 1 assessed targets met" in out or "0 of 1 assessed targets met" in out
    assert png.read_bytes()[:8] == PNG_MAGIC and png.stat().st_size > 10_000
