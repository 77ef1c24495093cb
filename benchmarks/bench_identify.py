"""Benchmark: ``python -m studies.identify`` on a 3-feature target with 2 free coefficients.

    python benchmarks/bench_identify.py [--profile-points 7] [--repeat 1] [--cache-dir DIR]

Writes a 3-feature target (L, stroke and rotation amplitudes of the shipped synthetic R3
target), then runs the study as a subprocess twice with ``WINGBEAT_CACHE`` pointing at an emptied
folder: cold (the NLP is built and saved) and warm (loaded), ``--free k_r k_d``. Prints each wall
time (the interpreter's start and imports included, as a user sees it), the parts run.json
records (NLP build or load, fit, checks), and each as a ratio to a baseline measured in the same
run: one 40-wingbeat CVODES transient at R3. Target: warm <= 10 s on 2 cores.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd

from dynamics import build_model
from ocp.simulate.shooting import ShootingOptions, Simulator
from studies import paper
from studies.identify import read_targets, target_path

TARGET_S = 10.0
FEATURES = ("L", "stroke_amp_deg", "rotation_amp_deg")


def three_feature_target(folder: Path) -> Path:
    """The shipped synthetic R3 target reduced to FEATURES (its coefficient rows kept)."""
    src = target_path("synthetic_r3")
    df = pd.read_csv(src, comment="#")
    df = df[df.feature.isin(FEATURES + ("k_s", "k_r", "k_d", "C_in"))]
    path = folder / "target_3_features.csv"
    df.to_csv(path, index=False)
    targets, _ = read_targets(path)
    assert [f.name for f in targets[0].features] == list(FEATURES)
    return path


def run_study(target: Path, out: Path, cache: Path, points: int) -> tuple[float, dict]:
    env = dict(os.environ, WINGBEAT_CACHE=str(cache))
    cmd = [sys.executable, "-m", "studies.identify", "--target", str(target), "--free", "k_r", "k_d",
           "--out", str(out), "--force", "--profile-points", str(points)]
    tic = time.perf_counter()
    r = subprocess.run(cmd, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - tic
    if r.returncode != 0:
        raise SystemExit(f"studies.identify failed ({r.returncode}): {r.stderr.strip()}")
    return wall, json.loads((out / "run.json").read_text())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--profile-points", type=int, default=7, help="the study's --profile-points (default 7, the study's)")
    ap.add_argument("--repeat", type=int, default=1, help="warm runs (the best is reported)")
    ap.add_argument("--cache-dir", default=None, help="NLP cache folder to empty and use (default: a temporary one)")
    args = ap.parse_args(argv)

    sim = Simulator(build_model(), ShootingOptions(n_wingbeats=40, n_average=10))
    r3 = paper.r3_stiffness()
    sim.run(**r3, C_in=21.0)  # warm-up
    tic = time.perf_counter()
    sim.run(**r3, C_in=21.0)
    unit = time.perf_counter() - tic
    print(f"baseline: one 40-wingbeat CVODES transient at R3: {unit:.3f} s")

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        cache = Path(args.cache_dir) if args.cache_dir else tmp / "cache"
        shutil.rmtree(cache, ignore_errors=True)
        target = three_feature_target(tmp)
        cold, rec = run_study(target, tmp / "out", cache, args.profile_points)
        print(f"cold cache: {cold:.2f} s wall ({cold / unit:.0f} transients); NLP build {rec['build_s']:.2f} s, "
              f"fit {rec['solve_s']:.2f} s, checks {rec['check_s']:.2f} s, run.json wall {rec['wall_time_s']:.2f} s")
        warm = []
        for _ in range(max(1, args.repeat)):
            w, rec = run_study(target, tmp / "out", cache, args.profile_points)
            warm.append(w)
            print(f"warm cache: {w:.2f} s wall ({w / unit:.0f} transients); NLP load {rec['build_s']:.2f} s "
                  f"(hit: {rec['nlp_cache_hit']}), fit {rec['solve_s']:.2f} s, checks {rec['check_s']:.2f} s, "
                  f"run.json wall {rec['wall_time_s']:.2f} s")
            print("  parts [s]: " + ", ".join(f"{k} {v:.2f}" for k, v in rec["timing"].items()))
        best = min(warm)
        print(f"warm / cold: {best / cold:.2f}; target warm <= {TARGET_S:g} s: {'met' if best <= TARGET_S else 'MISSED'} "
              f"({best:.2f} s; load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores)")
        print(f"fitted: {rec['values']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
