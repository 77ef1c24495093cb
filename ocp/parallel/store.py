"""``sweep.csv``: a resumable store of finished cases, keyed by their parameters, and the model
record beside it (``<stem>.model.json``), so that a file computed with another model is not resumed."""
from __future__ import annotations

import csv
import io
import json
import math
import os
from collections.abc import Iterable, Sequence
from pathlib import Path

from dynamics import Conventions, ModelSpec, Morphology
from ocp.parallel.grid import COLUMNS, KEY_COLUMNS, RESULT_COLUMNS
from ocp.status import Status


def _fmt(v) -> str:
    if isinstance(v, float):
        return "" if math.isnan(v) else repr(v)
    return str(v)


def _line(row: dict) -> str:
    """One CSV line of ``row``, newline included.

    Quoted where needed (a failure message may hold commas), and on one line: the store
    reads a file line by line, so a message's own line breaks become spaces.
    """
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow(
        [" ".join(_fmt(row[c]).splitlines()) for c in COLUMNS])
    return buf.getvalue()


def model_record(conventions: Conventions | ModelSpec | None = None, morphology: Morphology | None = None) -> dict:
    """The model of ``(conventions, morphology)`` as JSON-ready data (what a sweep records).

    ``ModelSpec(conventions, morphology).to_dict()``: the conventions, the morphology's
    fields that take part in its equality (not its ``source`` text) and the insect's name.
    Defaults: ``Conventions()``, the fruit fly. ``conventions`` may also be a whole
    ``ModelSpec`` (then ``morphology`` must be None).
    """
    if isinstance(conventions, ModelSpec):
        if morphology is not None:
            raise ValueError("model_record: give a ModelSpec, or conventions and morphology, not both")
        return conventions.to_dict()
    return ModelSpec(conventions or Conventions(), morphology or Morphology.fruit_fly()).to_dict()


def same_model(a: dict | None, b: dict | None) -> bool:
    """Whether two :func:`model_record` dicts are one model (their conventions, morphology and
    prescribed angles, the latter without their ``source`` text; a record without them prescribes none).

    The ``insect`` label is not compared: records written before it existed have none.
    """
    if not (isinstance(a, dict) and isinstance(b, dict)):
        return False

    def prescribed(record):
        p = record.get("prescription")
        return {k: v for k, v in p.items() if k != "source"} if isinstance(p, dict) else p

    return all(a.get(part) == b.get(part) for part in ("conventions", "morphology")) and prescribed(a) == prescribed(b)


def model_record_path(path: Path | str) -> Path:
    """Where the model record of the sweep CSV ``path`` is kept: ``<stem>.model.json`` beside it."""
    path = Path(path)
    return path.with_name(path.stem + ".model.json")


def recorded_model(path: Path | str) -> dict | None:
    """The :func:`model_record` stored beside the sweep CSV ``path`` (None: none, or unreadable)."""
    try:
        return json.loads(model_record_path(path).read_text())
    except (OSError, ValueError):
        return None


class SweepStore:
    """``sweep.csv``: rows appended and flushed one by one, keyed by ``(k_r, k_d, k_s, C_in)``.

    Opening an existing file reads its finished rows (so those cases are skipped): an
    incomplete last line left by a killed writer is cut off, and any row that is not a
    finished case (see :func:`complete_row`: too few fields, an empty or unknown status,
    "ok" with non-finite numbers) is dropped from the file, so that its case is computed
    again. A file whose header is not :data:`COLUMNS`, that is not UTF-8 text with lines ended by
    ``\\n`` alone, or that holds two rows of one case is refused (ValueError) and left as it is.

    Parameters
    ----------
    path : path of the CSV
    model : dict, optional
        :func:`model_record` of the model the rows are computed with. A file without rows
        gets it as ``<stem>.model.json`` beside it; a file with rows is refused unless that
        record is there and equal (rows of another model must not be resumed). Without
        ``model`` (reading or classifying a map) no record is checked or written.
    """

    def __init__(self, path: Path | str, model: dict | None = None):
        self.path = Path(path)
        self.done: dict[tuple, dict] = {}
        self.n_dropped = 0
        if self.path.exists() and self.path.stat().st_size > 0:
            self._load()
        else:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            with self.path.open("w", newline="") as fh:
                fh.write(",".join(COLUMNS) + "\n")
        if model is not None:
            self._check_model(model)

    def _check_model(self, model: dict):
        if not self.done:
            model_record_path(self.path).write_text(json.dumps(model, indent=2) + "\n")
            return
        stored = recorded_model(self.path)
        if stored is None:
            raise ValueError(f"{self.path} has rows but no readable record of the model they were computed with "
                             f"({model_record_path(self.path).name}); use another --out folder or remove the file")
        if not same_model(stored, model):
            diff = [f"{part}.{k}: {stored.get(part, {}).get(k)!r} there, {v!r} here"
                    for part in ("conventions", "morphology") for k, v in model[part].items()
                    if stored.get(part, {}).get(k) != v]
            raise ValueError(f"{self.path} was computed with another model ({'; '.join(diff) or 'other fields'}); "
                             "use another --out folder or remove the file")

    def _refuse(self, why: str):
        raise ValueError(f"{self.path} is not a {self.path.name} this study wrote ({why}); it is left as it is: "
                         "use another --out folder or remove the file")

    def _load(self):
        raw = self.path.read_bytes()
        # only a file this class wrote is resumed, and only a killed writer's last line is ever
        # cut from it: anything else is refused before a byte of it changes
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError:
            self._refuse("not UTF-8 text")
        if "\r" in text or "\x00" in text:
            self._refuse("it holds carriage returns or NUL bytes; this study writes lines ended by \\n alone")
        header_line = ",".join(COLUMNS)
        if "\n" not in text:
            if not header_line.startswith(text):
                self._refuse("no line of it is the header")
            self.path.write_text(header_line + "\n")  # killed while writing the header
            return
        header = tuple(text.split("\n", 1)[0].split(","))
        if header != COLUMNS:
            raise ValueError(f"{self.path} has columns {','.join(header) or '(none)'}, expected "
                             f"{','.join(COLUMNS)}; use another --out folder or remove the file")
        if not text.endswith("\n"):
            # a writer killed mid-line: keep only whole rows
            text = text[:text.rfind("\n") + 1]
            with self.path.open("r+b") as fh:
                fh.truncate(len(text.encode("utf-8")))
        lines = text.splitlines()
        dropped = 0
        for values in csv.reader(lines[1:]):
            parsed = complete_row(values)
            if parsed is None:
                # a line a kill cut short (it may still end in a newline) or a row that
                # claims success without its numbers: the case is not done, compute it again
                dropped += 1
                continue
            key = key_of(parsed)
            if key in self.done:
                self.done = {}
                self._refuse("two rows for the case " + ", ".join(f"{c} = {v:g}" for c, v in zip(KEY_COLUMNS, key)))
            self.done[key] = parsed
        self.n_dropped = dropped
        if dropped:
            # rewrite without them, so that the recomputed rows are not duplicates of a key
            self._write_all(self.done.values())

    def _write_all(self, rows: Iterable[dict]):
        tmp = self.path.with_name(self.path.name + ".tmp")
        with tmp.open("w", newline="") as fh:
            fh.write(",".join(COLUMNS) + "\n")
            for r in rows:
                fh.write(_line(r))
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, self.path)

    def append(self, row: dict) -> bool:
        """Write one row and flush it to the file; False (nothing written) if its key is stored."""
        key = key_of(row)
        if key in self.done:
            return False
        with self.path.open("a", newline="") as fh:
            # one write of a whole line, flushed at once: a kill loses at most this row
            fh.write(_line(row))
            fh.flush()
        self.done[key] = row
        return True

    def rows(self, keys: Iterable[tuple] | None = None) -> list[dict]:
        """Stored rows (all, or those of ``keys`` that are stored, in that order)."""
        if keys is None:
            return list(self.done.values())
        return [self.done[k] for k in keys if k in self.done]

    def rewrite(self, rows: Iterable[dict]):
        """Replace the file's rows atomically (a kill leaves the old or the new file)."""
        self._write_all(list(rows))
        self.done = {}
        self._load()


def key_of(row: dict) -> tuple:
    return tuple(float(row[c]) for c in KEY_COLUMNS)


def parse_row(row: dict) -> dict:
    out = {c: float(row[c]) for c in KEY_COLUMNS}
    out.update({c: (float(row[c]) if row[c] not in ("", None) else math.nan) for c in RESULT_COLUMNS})
    out["region"] = int(row["region"]) if row.get("region") not in ("", None) else ""
    out["status"] = row["status"]
    return out


def complete_row(values: Sequence[str]) -> dict | None:
    """The parsed row of one CSV line's ``values`` if it is a finished case, else None.

    Finished: every column of :data:`COLUMNS` present, finite keys, a region that is blank
    or a positive integer, and a status that is either "ok" with finite numbers in every result column,
    or "failed: ..." (its numbers blank or numbers). Anything else (a line cut short, an
    empty or unknown status, "ok" with a NaN or a blank) is a case still to compute.
    """
    if len(values) != len(COLUMNS):
        return None
    row = dict(zip(COLUMNS, values))
    kind = Status.parse(row["status"])
    ok = kind is Status.OK
    if kind not in (Status.OK, Status.FAILED):
        return None
    if row["region"] != "" and not (row["region"].isdigit() and int(row["region"]) >= 1):
        return None  # blank, or a region number (studies.regions names 1-4)
    try:
        parsed = parse_row(row)
    except ValueError:
        return None
    if not all(math.isfinite(parsed[c]) for c in KEY_COLUMNS):
        return None
    if ok and not all(math.isfinite(parsed[c]) for c in RESULT_COLUMNS):
        return None
    return parsed
