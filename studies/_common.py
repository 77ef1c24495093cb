"""What every study shares: its command line, its run record, headless plotting."""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from importlib import metadata
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # headless: studies only write files


class StudyParser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line on stderr and exit status 2."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message}\n")


def make_parser(study: str, description: str) -> StudyParser:
    """Parser with the options every study has: ``--out DIR`` and ``--quick``."""
    parser = StudyParser(prog=f"python -m studies.{study}", description=description)
    parser.add_argument("--out", type=Path, default=Path("results") / study,
                        help=f"output folder (default results/{study})")
    parser.add_argument("--quick", action="store_true", help="a small, fast version of the study")
    return parser


def package_version() -> str:
    try:
        return metadata.version("wingbeat")
    except metadata.PackageNotFoundError:
        return "unknown (not installed)"


def write_run_record(out: Path, study: str, *, conventions=None, solver_options=None,
                     started: float, extra: dict | None = None) -> Path:
    """Write ``out/run.json``: version, conventions, solver options, command line, wall time."""
    record = {
        "study": study,
        "package_version": package_version(),
        "command": " ".join([f"python -m studies.{study}"] + sys.argv[1:]),
        "argv": sys.argv[1:],
        "wall_time_s": round(time.perf_counter() - started, 3),
        "conventions": conventions.as_dict() if conventions is not None else None,
        "solver_options": solver_options,
        "finished": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }
    if extra:
        record.update(extra)
    path = out / "run.json"
    path.write_text(json.dumps(record, indent=2, default=str) + "\n")
    return path


def run_main(main, argv=None) -> int:
    """Run a study's ``main(argv)``; a ValueError from bad input is one line and exit 2."""
    try:
        return main(argv) or 0
    except ValueError as err:
        prog = os.path.basename(sys.argv[0]) if sys.argv and sys.argv[0] else "study"
        print(f"{prog}: error: {err}", file=sys.stderr)
        return 2
