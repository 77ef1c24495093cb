"""The data dictionary studies/data/columns.csv and a check of a study's output folder against it.

An entry's ``file`` is the path the user sees under the results root: ``<folder>/<name>``, the
folder being the study's default output folder without ``results/`` (``studies.cli.default_out``:
``category_b/optima.csv``; a ``--quick`` run's ``category_b-quick/`` holds the same files). A file
written by several studies is one fnmatch pattern (``category_[ab]/optima.csv``: category_a and
category_b). For a JSON file, ``column`` is a key path joined by dots (``categories.B.mean_PL``);
a list is one entry, and an object's keys are entries of their own.
"""
import fnmatch
import json
from importlib import resources
from pathlib import Path

import pandas as pd

MODULE_FOLDERS = {"category": ("category_a", "category_b")}
"""Modules whose study writes more than one folder (``studies.category`` serves ``studies.category_a``
and ``category_b``): the dictionary names a file by the folder, which a written folder's run.json
(its ``study``) tells."""
NOT_DESCRIBED = ("run.json", "fingerprint.json", "*.model.json")
"""JSON files whose keys the dictionary does not list: the records of what made a folder or a
sweep CSV's rows (``ocp.parallel.store.model_record_path``), not results (README: Studies)."""


def dictionary() -> pd.DataFrame:
    with resources.files("studies").joinpath("data/columns.csv").open() as fh:
        return pd.read_csv(fh, keep_default_na=False)


def _pattern(name: str) -> bool:
    return any(ch in name for ch in "*?[")


def entries(d: pd.DataFrame, name: str) -> pd.DataFrame:
    """The dictionary rows of file ``name`` (its own, or those of a file pattern such as sweep_*.csv)."""
    own = d[d.file == name]
    return own if len(own) else d[[_pattern(f) and fnmatch.fnmatchcase(name, f) for f in d.file]]


def json_keys(obj, prefix: str = "") -> list[str]:
    """Key paths of the leaves of a JSON object, joined by dots (a list is a leaf; an empty object has none)."""
    if isinstance(obj, dict):
        return [k for key, value in obj.items() for k in json_keys(value, f"{prefix}{key}.")]
    return [prefix[:-1]]


def undescribed(e: pd.DataFrame, names) -> list[tuple[str, int]]:
    """``(name, n)`` of every name that matches ``n != 1`` entries of ``e`` (plain or fnmatch pattern)."""
    plain = set(e.column[[not _pattern(c) for c in e.column]])
    patterns = [c for c in e.column if _pattern(c)]
    counts = ((c, (c in plain) + sum(fnmatch.fnmatchcase(c, q) for q in patterns)) for c in names)
    return [(c, n) for c, n in counts if n != 1]


def unused(e: pd.DataFrame, names, plain_only: bool = True) -> list[str]:
    """Entries of ``e`` that match none of ``names`` (only the plain ones with ``plain_only``)."""
    names = list(names)
    return sorted(c for c in e.column if (not plain_only or not _pattern(c))
                  and not any(c == n or (_pattern(c) and fnmatch.fnmatchcase(n, c)) for n in names))


def study_folder(study: str, folder) -> str:
    """The folder name under the results root the dictionary files ``folder``'s outputs under:
    ``study``, or for a module of :data:`MODULE_FOLDERS` the study its run.json records."""
    if study not in MODULE_FOLDERS:
        return study
    recorded = json.loads((Path(folder) / "run.json").read_text())["study"]
    assert recorded in MODULE_FOLDERS[study], f"{folder}: run.json's study {recorded!r} is not one of {study}'s"
    return recorded


def check_folder(tmp, study: str, folder=None):
    """Every column of every CSV in ``folder`` (default tmp/study) has exactly one entry, and no
    plain (non-pattern) entry of a written file names a column that is gone; every key of every
    JSON file but :data:`NOT_DESCRIBED` has exactly one entry (a run may leave some out)."""
    d = dictionary()
    folder = Path(folder or tmp / study)
    written = sorted(folder.glob("*.csv"))
    assert written, f"{study} wrote no CSV"
    prefix = study_folder(study, folder)
    for path in written:
        name = f"{prefix}/{path.name}"
        e = entries(d, name)
        assert len(e), f"{name}: no entry in columns.csv"
        cols = list(pd.read_csv(path, nrows=0).columns)
        bad = undescribed(e, cols)
        assert not bad, f"{name}: columns without exactly one entry in columns.csv (column, entries): {bad}"
        gone = unused(e, cols)
        assert not gone, f"{name}: columns.csv names columns no longer written: {gone}"
    described = (p for p in folder.glob("*.json") if not any(fnmatch.fnmatchcase(p.name, q) for q in NOT_DESCRIBED))
    for path in sorted(described):
        name = f"{prefix}/{path.name}"
        e = entries(d, name)
        assert len(e), f"{name}: no entry in columns.csv"
        bad = undescribed(e, json_keys(json.loads(path.read_text())))
        assert not bad, f"{name}: keys without exactly one entry in columns.csv (key, entries): {bad}"
