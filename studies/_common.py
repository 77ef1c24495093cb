"""The names studies, tests and benchmarks imported from here before the split, re-exported.

What every study shares now lives in three modules: :mod:`studies.cli` (the command line,
the model from ``--reading`` / ``--set`` / ``--insect``, the option checks, ``run_main``),
:mod:`studies.records` (the output folder's fingerprint, lock and run record, and the model
identity) and :mod:`studies.atomic` (outputs written whole or not at all). New code imports
from those; this module only keeps ``studies._common.X`` working.
"""
from __future__ import annotations

from .atomic import atomic_path, atomic_write_text, save_figure, strict_json, write_csv
from .cli import (C_IN_MAX, DEFAULT_READING, INTERRUPTED, StudyParser, analysis_from_args, check_c_in,
                  check_positive, check_workers, conventions_from_args, default_out, make_parser, out_folder,
                  run_main, spec_from_args)
from .records import (FINGERPRINT, LOCK, RESULT_MARKERS, check_out, fingerprint, fingerprint_differences,
                      legacy_model_fields, lock_out, model_fields, package_version, prepare_out, same_model,
                      write_run_record, written_since)

__all__ = [
    # studies.atomic
    "atomic_path", "atomic_write_text", "save_figure", "strict_json", "write_csv",
    # studies.cli
    "C_IN_MAX", "DEFAULT_READING", "INTERRUPTED", "StudyParser", "analysis_from_args", "check_c_in",
    "check_positive", "check_workers", "conventions_from_args", "default_out", "make_parser", "out_folder",
    "run_main", "spec_from_args",
    # studies.records
    "FINGERPRINT", "LOCK", "RESULT_MARKERS", "check_out", "fingerprint", "fingerprint_differences",
    "legacy_model_fields", "lock_out", "model_fields", "package_version", "prepare_out", "same_model",
    "write_run_record", "written_since",
]
