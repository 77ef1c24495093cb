"""Every number the studies write, against CSVs recorded before the architecture refactor.

``check(folder, name)`` compares each CSV of a study's output folder with
``tests/data/regression/<name>/<file>``: the same columns, the same rows, text equal and numbers
equal to ``RTOL`` relative (``ATOL`` absolute near zero). Wall-time columns and the text that
quotes them are left out: they are the only outputs that may change from run to run. Set
``WINGBEAT_RECORD_REGRESSION=1`` to (re)write the records instead (with a warning; nothing is
compared in that run, so a record is never made and checked by the same run).

Re-recorded since, each in its own commit saying why and by how much: ``category_a_both_literal``
(2026-12-21, its A3 row is the exact orbit at the collocation optimum with the lift bound raised,
``ocp.optimize.checks.Checks._lift_raised``: PL -4.7e-6 relative).

``check(folder, name, relabel)`` compares a run whose named readings are labelled otherwise than
when the record was made: ``relabel`` maps a written reading label to the recorded one, or to
``None`` for a reading the record does not hold (its ``sweep_<label>.csv`` and its columns,
``<label>`` or ``... <label>``, are left out). Such a record is never rewritten.
"""
import os
import re
import warnings
from pathlib import Path

import numpy as np
import pandas as pd

RECORDS = Path(__file__).resolve().parents[1] / "data" / "regression"
RTOL, ATOL = 1e-9, 1e-12
TIMING = {"solve_s", "wall_s", "nlp_s", "optimize_s", "check_s", "wall_ratio", "optimize_ratio", "target_met",
          "target_met_optimize", "compared", "message"}
"""Columns that hold (or are decided by, or quote) wall times."""
SECONDS = re.compile(r"(^|_)(solve|wall|nlp|optimize|check|refine|build|fit|profile|total)_s$")
"""Wall-time columns [s] by name (``collocation_solve_s``, ...); ``k_s`` is a stiffness, not seconds."""
SKIP_FILES = {"methods.csv"}
"""Files made only of the timing comparison."""


CHOICE_LISTS = ("broken_by", "not_measured")
"""Columns of survival.csv that list choice labels."""


def _as_set(cell) -> str:
    """A comma-separated list of choices as its sorted items (the order follows the choices')."""
    return "" if not isinstance(cell, str) else ", ".join(sorted(x.strip() for x in cell.split(",")))


def _frame(path: Path) -> pd.DataFrame:
    df = pd.read_csv(path, keep_default_na=False, na_values=[""])
    return df[[c for c in df.columns if c not in TIMING and not c.startswith("wall_") and not SECONDS.search(c)]]


def _reading_of(column: str, labels) -> str | None:
    """The reading label ``column`` is of (``<label>`` or ``... <label>``), or None."""
    return next((lab for lab in labels if column == lab or column.endswith(" " + lab)), None)


def _relabelled(df: pd.DataFrame, relabel: dict) -> pd.DataFrame:
    """``df`` with each reading's columns renamed to the recorded label, or dropped (``None``)."""
    names = {}
    for c in df.columns:
        lab = _reading_of(c, relabel)
        if lab is None:
            names[c] = c
        elif relabel[lab] is not None:
            names[c] = c[:len(c) - len(lab)] + relabel[lab]
    return df[list(names)].rename(columns=names)


def check(folder, name: str, relabel: dict | None = None) -> None:
    folder = Path(folder)
    relabel = relabel or {}
    new = {f"sweep_{lab}.csv" for lab, to in relabel.items() if to is None}
    written = sorted(p for p in folder.glob("*.csv") if p.name not in SKIP_FILES | new)
    assert written, f"{folder} holds no CSV"
    target = RECORDS / name
    if os.environ.get("WINGBEAT_RECORD_REGRESSION") == "1":
        # a relabelled record's labels are not the run's: rewriting it under the run's would break the relabelling
        assert not relabel, f"{name}: compared under relabelled readings {relabel}; not re-recorded"
        target.mkdir(parents=True, exist_ok=True)
        for p in written:
            _frame(p).to_csv(target / p.name, index=False)
        warnings.warn(f"recorded {len(written)} files in {target}", stacklevel=2)
        return
    recorded = sorted(p.name for p in target.glob("*.csv"))
    assert [p.name for p in written] == recorded, f"{name}: files differ from the record"
    for p in written:
        ours, ref = _relabelled(_frame(p), relabel), _frame(target / p.name)
        assert list(ours.columns) == list(ref.columns), f"{name}/{p.name}: columns differ"
        if p.name.startswith("sweep"):  # rows land in the order parallel workers finish them
            ours, ref = (f.sort_values(list(f.columns[:4]), ignore_index=True) for f in (ours, ref))
        elif p.name == "sensitivity.csv":  # one row per choice: keyed by it (physics flips come before analysis
            # flips since Conventions and Analysis were split)
            ours, ref = (f.sort_values("choice", ignore_index=True) for f in (ours, ref))
        elif p.name == "survival.csv":  # lists of choices, in the order of the choices: compared as sets
            ours, ref = (f.assign(**{c: f[c].map(_as_set) for c in CHOICE_LISTS if c in f}) for f in (ours, ref))
        assert ours.shape == ref.shape, f"{name}/{p.name}: shape {ours.shape} vs {ref.shape}"
        for c in ours.columns:
            a, b = ours[c], ref[c]
            if pd.api.types.is_numeric_dtype(a) and pd.api.types.is_numeric_dtype(b):
                np.testing.assert_allclose(a.to_numpy(float), b.to_numpy(float), rtol=RTOL, atol=ATOL,
                                           equal_nan=True, err_msg=f"{name}/{p.name}: column {c}")
            else:
                assert a.astype(str).tolist() == b.astype(str).tolist(), f"{name}/{p.name}: column {c}"
