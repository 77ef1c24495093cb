"""An on-disk cache of built Ipopt solvers, so a second run does not rebuild its NLPs.

Building a collocation NLP solver is almost all ``casadi.nlpsol`` (the exact Hessian's
graph): 5.0 of 5.2 s for a 20 x 4 category-B stiffness NLP. CasADi can serialize the built
solver (``Function.save``) and load it back (``Function.load``), which skips that work.

The key is a SHA-256 of everything that defines the solver: the serialized graph of the
NLP's objective and constraints (so any change of the model's code, conventions,
morphology, bounds or transcription changes it: a cached solver is never silently stale),
the solver options and the CasADi version. Each entry carries its full key and the SHA-256 of
its file in a record beside it (:func:`record_path`), checked on load (:func:`read_entry`): a
damaged entry, or another entry's solver stored under this name, is rebuilt and replaced, never
used. Files are written to a temporary name and renamed (a crash or two processes building the
same NLP leave no half file). The folder is safe to delete at any time.

Location: the ``folder`` given, else ``$WINGBEAT_CACHE``, else ``~/.cache/wingbeat/nlp``.
"""
from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import casadi as ca

ENV_VAR = "WINGBEAT_CACHE"


def default_folder() -> Path:
    """``$WINGBEAT_CACHE`` or ``~/.cache/wingbeat/nlp``."""
    env = os.environ.get(ENV_VAR)
    return Path(env) if env else Path.home() / ".cache" / "wingbeat" / "nlp"


def solver_key(name: str, nlp: dict, options: dict) -> str:
    """SHA-256 (hex) of the NLP's graph, the solver options and the CasADi version."""
    graph = ca.Function("nlp_key", [nlp["x"], nlp["p"]], [nlp["f"], nlp["g"]]).serialize()
    h = hashlib.sha256()
    for part in (name, ca.__version__, json.dumps(options, sort_keys=True, default=str), graph):
        h.update(part.encode())
        h.update(b"\0")
    return h.hexdigest()


class NLPCache:
    """Ipopt solvers built once per (NLP, options), kept in ``folder``.

    Attributes
    ----------
    folder : Path
    hits, misses : int
        Solvers loaded from the folder, and built (then saved).
    """

    def __init__(self, folder: str | os.PathLike | None = None):
        self.folder = Path(folder) if folder else default_folder()
        self.hits = self.misses = 0

    def path(self, name: str, key: str) -> Path:
        return self.folder / f"{name}-{key[:24]}.casadi"

    def nlpsol(self, name: str, nlp: dict, options: dict) -> ca.Function:
        """``casadi.nlpsol(name, "ipopt", nlp, options)``, loaded from the folder when it was built before.

        An entry is used only when its record names this key and the solver file matches the
        record's checksum (:func:`read_entry`); anything else under that name (damaged,
        truncated, another entry's solver copied over it) is rebuilt and replaced where the
        folder is writable, and never used. An unwritable or read-only folder costs the next
        run its build, nothing else.
        """
        key = solver_key(name, nlp, options)
        path = self.path(name, key)
        solver = read_entry(path, key)
        if solver is not None:
            self.hits += 1
            return solver
        solver = ca.nlpsol(name, "ipopt", nlp, options)
        self.misses += 1
        tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            solver.save(str(tmp))
            record = json.dumps({"key": key, "sha256": _sha256(tmp)}) + "\n"
            tmp_record = record_path(tmp)
            tmp_record.write_text(record)
            os.replace(tmp, path)
            os.replace(tmp_record, record_path(path))  # last: until then no record vouches for the file
        except (OSError, RuntimeError):
            # an unwritable cache costs the next run its build, nothing else
            for leftover in (tmp, record_path(tmp)):
                try:
                    os.unlink(leftover)
                except OSError:
                    pass
        return solver


def record_path(path: Path) -> Path:
    """The record beside a solver file: ``<file>.json`` holding its full key and SHA-256."""
    return path.with_name(path.name + ".json")


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 22), b""):
            h.update(block)
    return h.hexdigest()


def read_entry(path: Path, key: str) -> ca.Function | None:
    """The solver stored at ``path`` if its record names ``key`` and its bytes match the record's
    SHA-256 (CasADi's files hold no room for our own header, so the record is beside the file,
    bound to it by the checksum), else None: a missing or unreadable file or record, a record of
    another key (a file pair copied from another entry), a file that changed since it was
    recorded (damaged, truncated, another solver copied over it) or that CasADi cannot load.
    """
    try:
        meta = json.loads(record_path(path).read_text())
        if not isinstance(meta, dict) or meta.get("key") != key or meta.get("sha256") != _sha256(path):
            return None
        return ca.Function.load(str(path))
    except (OSError, ValueError, RuntimeError):
        return None
