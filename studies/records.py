"""What an output folder records of the run that writes it: fingerprint, lock, run record, model.

A study calls :func:`prepare_out` before it computes anything: a ``--out`` that cannot hold
results (:func:`check_out`), or a folder made with other settings (its ``fingerprint.json``,
:func:`fingerprint`), or one that another running study holds (its lock, :func:`lock_out`), is
refused there with one line and exit status 2. When it is done it writes ``run.json``
(:func:`write_run_record`). Which model a record was made with is :func:`model_fields`;
:func:`same_model` compares it with a ``dynamics.ModelSpec``.
"""
from __future__ import annotations

import argparse
import errno
import fcntl
import json
import os
import shlex
import sys
import tempfile
import time
from contextlib import suppress
from dataclasses import asdict
from importlib import metadata
from pathlib import Path

from dynamics import Conventions, ModelSpec, Morphology
from ocp.analysis import Analysis, reading_name

from .atomic import atomic_write_text, strict_json

FINGERPRINT = "fingerprint.json"
"""The file in every output folder that records what made it (:func:`fingerprint`)."""
LOCK = ".lock"
"""The file in an output folder on which the run writing it holds an OS lock (:func:`lock_out`);
its content names that run. Not a result: a dot-file, like the temporaries of :func:`studies.atomic.atomic_path`."""
RESULT_MARKERS = ("run.json", "sweep.csv")
"""Files that mark a folder as holding a study's results: such a folder without a
fingerprint (made before fingerprints existed) is not written into without ``--force``."""


def _as_spec(model) -> ModelSpec | None:
    """A ModelSpec, or Conventions (the fruit fly's model under them), or None, as a ModelSpec or None."""
    if model is None or isinstance(model, ModelSpec):
        return model
    if isinstance(model, Conventions):
        return ModelSpec(model)
    raise TypeError(f"expected a dynamics.ModelSpec (or Conventions, or None), got {type(model).__name__}")


def model_fields(model) -> dict:
    """What a fingerprint or run record says of the model: its conventions, insect and morphology.

    ``model`` is a ``dynamics.ModelSpec``, or ``Conventions`` (with the fruit fly), or None
    (every entry None). The morphology is its fields that take part in equality (the
    ``source`` text is left out, so that a reworded citation is not another model). A spec that
    prescribes angles adds ``prescription`` (without its ``source`` text); one that does not
    records what it did before prescriptions could be given.
    """
    spec = _as_spec(model)
    if spec is None:
        return {"conventions": None, "insect": None, "morphology": None}
    d = spec.to_dict()
    out = {"conventions": d["conventions"], "insect": d["insect"], "morphology": d["morphology"]}
    if "prescription" in d:
        out["prescription"] = {k: v for k, v in d["prescription"].items() if k != "source"}
    return out


def legacy_model_fields(record: dict) -> dict:
    """``record`` with the fruit fly filled in where it records conventions but no morphology.

    Fingerprints and run records written before ``--insect`` existed record only the
    conventions; every study then ran the fruit fly, so that is what they mean.
    """
    if isinstance(record, dict) and record.get("conventions") is not None and "morphology" not in record:
        fly = model_fields(ModelSpec(Conventions(), Morphology.fruit_fly()))
        record = {**record, "insect": fly["insect"], "morphology": fly["morphology"]}
    return record


def same_model(record: dict, spec: ModelSpec) -> bool:
    """Whether a ``run.json`` or fingerprint ``record`` was made with the model ``spec``.

    Compares the conventions, the morphology's numbers (not its ``source`` text; a record
    without a morphology is the fruit fly's, :func:`legacy_model_fields`) and the prescribed
    angles (a record without them prescribes none).
    """
    record = legacy_model_fields(record) if isinstance(record, dict) else {}
    mine = model_fields(spec)
    morph = record.get("morphology")
    if isinstance(morph, dict):  # a run.json records the source text too; it is not part of the model
        morph = {k: v for k, v in morph.items() if k != "source"}
    presc = record.get("prescription")
    if isinstance(presc, dict):
        presc = {k: v for k, v in presc.items() if k != "source"}
    return (record.get("conventions") == mine["conventions"] and morph == mine["morphology"]
            and presc == mine.get("prescription"))


def package_version() -> str:
    """The installed version of the ``wingbeat`` package, or ``"unknown (not installed)"``."""
    try:
        return metadata.version("wingbeat")
    except metadata.PackageNotFoundError:
        return "unknown (not installed)"


def fingerprint(study: str, quick: bool, model, options: dict, analysis: Analysis | None = None) -> dict:
    """What makes a study's numbers, as JSON data: the content of ``fingerprint.json``.

    Parameters
    ----------
    study : str
    quick : bool
    model : dynamics.ModelSpec, dynamics.Conventions or None
        The model (Conventions alone: under them, the fruit fly). Stored as
        :func:`model_fields`: the conventions' full dict, the insect's name and the
        morphology's numbers.
    options : dict
        The study's options that change its numbers (C_in, lift bound, meshes, shooting
        options, ...), not those that only change how fast (workers, executor).
    analysis : ocp.analysis.Analysis, optional
        How the study measures (recorded as its dict; None when not given).
    """
    record = {"study": study, "quick": bool(quick), **model_fields(model),
              "analysis": analysis.as_dict() if analysis is not None else None,
              "options": options, "package_version": package_version()}
    return json.loads(strict_json(record))


def _flat(d, prefix=""):
    """Nested dicts as ``{"a.b": value}`` (other values, lists included, as leaves)."""
    if not isinstance(d, dict):
        return {prefix: d}
    out = {}
    for k, v in d.items():
        out.update(_flat(v, f"{prefix}.{k}" if prefix else str(k)))
    return out


def _shown(value, width: int = 40) -> str:
    text = json.dumps(value)
    return text if len(text) <= width else text[:width - 3] + "..."


def fingerprint_differences(stored: dict, current: dict) -> list[str]:
    """``"name: <stored> there, <current> here"`` for every field that differs.

    Most telling first: study and quick, then the options, the conventions, the version; a
    section one side lacks is one difference, not one per field.
    """
    order = ["study", "quick", "options", "insect", "morphology", "conventions", "analysis", "package_version"]
    keys = order + sorted((set(stored) | set(current)) - set(order))
    out = []
    for key in keys:
        a, b = stored.get(key), current.get(key)
        if isinstance(a, dict) and isinstance(b, dict):
            fa, fb = _flat(a, key), _flat(b, key)
            out += [f"{k}: {_shown(fa.get(k))} there, {_shown(fb.get(k))} here"
                    for k in sorted(set(fa) | set(fb)) if fa.get(k) != fb.get(k)]
        elif a != b:
            out.append(f"{key}: {_shown(a)} there, {_shown(b)} here")
    return out


_held_locks: dict = {}
"""Resolved folder -> the open lock file this process holds on it (kept open: the lock lasts as long)."""


def lock_out(out: Path, command: str = "", probe: bool = False) -> str | None:
    """Take this process's exclusive OS lock on the folder ``out``, for the rest of the process.

    The lock is ``fcntl.flock`` on ``out/.lock`` (:data:`LOCK`), kept open until the process
    ends: the OS releases it when the process exits or dies, so a crash or kill -9 leaves no
    stale claim (the file stays, its lock does not). Two runs writing one folder at once
    corrupt each other's results; the second one asks here first and is refused.

    Parameters
    ----------
    out : Path
        An existing folder.
    command : str
        What is running, written into the lock file after ``pid <pid>`` for a refused run's
        message.
    probe : bool
        Only ask: a missing lock file is not created (nobody can hold a lock on it), and a
        free lock is let go again at once, so the folder is left exactly as it was.

    Returns
    -------
    str or None
        None when this process holds the lock now (also when it already did: a process may
        prepare one folder several times), or, with ``probe``, when nobody does. Otherwise
        what holds it, from the lock file ("pid 123: python -m studies.sweep ...", one line),
        or "another process" when it has not written itself in yet.

    Raises
    ------
    OSError
        When the lock file cannot be opened (an unwritable folder).
    """
    key = Path(out).resolve()
    if key in _held_locks:
        return None
    path = Path(out) / LOCK
    if probe and not path.is_file():
        return None
    # append mode: opening must not erase the holder's line before the lock is ours
    f = open(path, "r" if probe else "a+", encoding="utf-8")
    try:
        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError as err:
        if err.errno not in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
            f.close()
            raise
        f.seek(0)
        holder = " ".join(f.read().split())  # one line, whatever it holds
        f.close()
        return holder or "another process"
    if probe:
        f.close()  # releases the lock
        return None
    f.seek(0)
    f.truncate()
    f.write(f"pid {os.getpid()}: {command}".rstrip() + "\n")
    f.flush()
    _held_locks[key] = f
    return None


def _missing_parents(out: Path) -> tuple[list[Path], Path]:
    """The folders ``out.mkdir(parents=True)`` would create, deepest last, and the nearest existing one."""
    missing, here = [], out
    while not here.exists() and here != here.parent:
        missing.append(here)
        here = here.parent
    return missing[::-1], here


def check_out(parser: argparse.ArgumentParser, out: Path) -> None:
    """Refuse an ``--out`` that cannot hold results (before any computing).

    An existing file, a path under a file, a folder that cannot be created or one that
    cannot be written (tried with a probe file, since ``os.access`` says yes to root even
    on /proc) is reported by ``parser.error``; folders created by the attempt are removed
    again. On return ``out`` exists and is writable.
    """
    if out.exists() and not out.is_dir():
        parser.error(f"--out {out} is an existing file; give a folder")
    missing, existing = _missing_parents(out)
    if not existing.is_dir():
        parser.error(f"--out {out} lies under the file {existing}; give a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(dir=out, prefix=".write-test-")
        os.close(fd)
        os.unlink(probe)
    except OSError as err:
        for folder in reversed(missing):
            with suppress(OSError):
                folder.rmdir()
        parser.error(f"cannot write results in --out {out} ({err.strerror or err}); give a folder you can write")


def _refuse_if_locked(parser: argparse.ArgumentParser, out: Path, probe: bool = False) -> None:
    """``parser.error`` (one line, exit 2) naming the run that holds ``out``'s lock, unless it is
    this process; else (not ``probe``) this process holds it on return (:func:`lock_out`)."""
    command = " ".join([parser.prog, shlex.join(sys.argv[1:])])
    try:
        holder = lock_out(out, command, probe=probe)
    except OSError as err:
        parser.error(f"cannot lock --out {out} ({err.strerror or err}); give a folder you can write")
    if holder:
        parser.error(f"--out {out} is being written by another run ({holder}); wait for it to end, "
                     "or give another --out")


def prepare_out(parser: argparse.ArgumentParser, args: argparse.Namespace, study: str,
                model, options: dict, analysis: Analysis | None = None) -> Path:
    """Check ``args.out`` and claim it for this run, before any computing.

    Refused through ``parser.error`` (one line, exit 2): an ``--out`` :func:`check_out`
    refuses; a folder whose ``fingerprint.json`` records other settings (the message names
    them); a folder holding results (:data:`RESULT_MARKERS`) but no fingerprint. ``--force``
    lets the last two through. A folder that another running process holds (its lock,
    :func:`lock_out`) is refused first, naming that run's pid and command, even with
    ``--force``. Then this process takes the folder's lock, for as long as it lives, and
    writes this run's :func:`fingerprint` into it; a refused run changes nothing there.
    ``model`` is the run's ``dynamics.ModelSpec`` (or its Conventions, meaning the fruit fly;
    a fingerprint written before ``--insect`` existed is read as the fruit fly's); ``analysis``
    its ``ocp.analysis.Analysis``.

    Sets ``args.replaced``: True when ``--force`` let a run with other (or unknown)
    settings through, so that a study which resumes (the sweep) starts afresh instead.

    Returns
    -------
    Path
        ``args.out``, existing and writable.
    """
    out = args.out
    current = fingerprint(study, args.quick, model, options, analysis)
    path = out / FINGERPRINT
    args.replaced = False
    if out.is_dir():
        _refuse_if_locked(parser, out, probe=True)  # busy first, whatever its settings
        why = None
        if path.is_file():
            try:
                stored = json.loads(path.read_text())
            except (OSError, ValueError):
                stored = None
            diff = (fingerprint_differences(legacy_model_fields(stored), current) if isinstance(stored, dict)
                    else [f"{FINGERPRINT} unreadable"])
            if diff:
                shown = "; ".join(diff[:3]) + (f"; and {len(diff) - 3} more" if len(diff) > 3 else "")
                why = f"was made with other settings ({shown})"
        elif any((out / name).exists() for name in RESULT_MARKERS):
            marker = next(name for name in RESULT_MARKERS if (out / name).exists())
            why = f"holds results ({marker}) but no {FINGERPRINT} saying what made them"
        if why and not getattr(args, "force", False):
            parser.error(f"--out {out} {why}; give another --out, or --force to overwrite it")
        args.replaced = bool(why)
    check_out(parser, out)
    _refuse_if_locked(parser, out)  # before the fingerprint: the folder is this run's from here
    if args.replaced:
        # the new fingerprint must not stand over the old run's results while this one computes
        # (an interrupted run would leave them under settings that did not make them)
        _remove_recorded_outputs(out)
    atomic_write_text(path, json.dumps(current, indent=2) + "\n")
    return out


def _recorded_files(out: Path) -> list[str]:
    """The files the folder's ``run.json`` records as its run's outputs (``files``) that exist:
    plain names inside ``out`` only (a record must not point elsewhere). A missing or unreadable
    record, or one whose ``files`` is not a list, records none."""
    try:
        names = json.loads((out / "run.json").read_text()).get("files", [])
    except (OSError, ValueError, AttributeError):
        names = []
    if not isinstance(names, list):
        return []
    return list(dict.fromkeys(str(n) for n in names if Path(str(n)).name == str(n) and (out / str(n)).is_file()))


def _remove_recorded_outputs(out: Path) -> list[str]:
    """Delete the files the folder's ``run.json`` records as its run's outputs (``files``),
    then ``run.json`` itself; returns the names removed. Nothing else is touched: a file the
    record does not name (a user's, or of a record without ``files``) stays."""
    record = out / "run.json"
    removed = []
    for name in _recorded_files(out):
        if name not in (LOCK, FINGERPRINT):
            (out / name).unlink()
            removed.append(name)
    if record.is_file():
        record.unlink()
        removed.append(record.name)
    return removed


def write_run_record(out: Path, study: str, *, spec: ModelSpec | None = None, conventions=None,
                     analysis: Analysis | None = None, solver_options=None, started: float,
                     extra: dict | None = None) -> list[str]:
    """Write ``out/run.json``: version, model, solver options, command line, wall time, files.

    The model is ``spec`` (a ``dynamics.ModelSpec``; or ``conventions`` alone, meaning the
    fruit fly under them): its conventions as their full dict, the insect's name (``"custom"``
    for an unregistered morphology), the morphology with its source, and the spec's
    ``digest()``; ``analysis`` (default ``Analysis()``) as its dict; and the reading's name
    (``ocp.analysis.reading_name``: "paper-implied", "literal" or "custom").

    ``files``, what ``--force`` deletes before another run writes the folder, is ``extra``'s
    when it has them, else what this run wrote (:func:`written_since` ``started``; the record,
    the fingerprint and the lock left out) and the files the folder's earlier ``run.json``
    named that still exist (a resumed run keeps them; ``--force`` has removed them).

    Returns
    -------
    list of str
        The ``files`` recorded, for the study's "wrote ..." line.
    """
    if spec is not None and conventions is not None and spec.conventions != conventions:
        raise ValueError("write_run_record: give the spec or its conventions, not two different models")
    spec = spec if spec is not None else _as_spec(conventions)
    conventions = spec.conventions if spec is not None else None
    record = {
        "study": study,
        "package_version": package_version(),
        "command": " ".join([f"python -m studies.{study}"] + sys.argv[1:]),
        "argv": sys.argv[1:],
        "wall_time_s": round(time.perf_counter() - started, 3),
        "conventions": conventions.as_dict() if conventions is not None else None,
        "analysis": (analysis or Analysis()).as_dict(),
        "reading": reading_name(conventions, analysis or Analysis()) if conventions is not None else None,
        "insect": spec.insect if spec is not None else None,
        "morphology": asdict(spec.morphology) if spec is not None else None,
        "model_digest": spec.digest() if spec is not None else None,
        **({"prescription": spec.prescription.to_dict()} if spec is not None and spec.prescription is not None
           else {}),
        "solver_options": solver_options,
        "finished": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }
    if extra:
        record.update(extra)
    if "files" not in record:
        # a resumed run keeps the earlier run's files (same settings: prepare_out let it resume)
        record["files"] = sorted(set(_recorded_files(out)) | set(written_since(out, started)))
    atomic_write_text(out / "run.json", strict_json(record) + "\n")
    return list(record["files"])


def written_since(out: Path, started: float) -> list[str]:
    """Names of the files in ``out`` modified since ``started`` (a ``time.perf_counter()``
    reading of this process), the run's records and lock left out: what a run wrote."""
    since = time.time() - (time.perf_counter() - started) - 1.0  # 1 s: file-system time resolution
    skip = {LOCK, FINGERPRINT, "run.json"}
    return sorted(p.name for p in out.iterdir()
                  if p.is_file() and p.name not in skip and not p.name.startswith(".") and p.stat().st_mtime >= since)
