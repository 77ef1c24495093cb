"""Outputs written whole or not at all: a crash or Ctrl-C mid-write leaves the previous file.

Every final output of a study goes through :func:`atomic_write_text`, :func:`write_csv` or
:func:`save_figure`: each writes a temporary file beside the target and renames it over the
target (:func:`atomic_path`). :func:`strict_json` is the JSON those files hold (NaN and
infinities as null). This module imports nothing of the project.
"""
from __future__ import annotations

import json
import math
import os
import tempfile
from contextlib import contextmanager, suppress
from pathlib import Path


@contextmanager
def atomic_path(path):
    """A temporary path beside ``path`` to write to; on success it replaces ``path`` at once.

    The temporary file is in the same folder (``os.replace`` is atomic only within one file
    system) and keeps the suffix (``savefig`` infers the format from it). On an exception it
    is removed and ``path`` is left as it was.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=path.suffix)
    os.close(fd)
    try:
        # mkstemp makes the file private; results are read by others like any file
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        yield Path(tmp)
        os.replace(tmp, path)
    except BaseException:
        with suppress(OSError):
            os.unlink(tmp)
        raise


def atomic_write_text(path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically (all of it or, on a crash, the old file)."""
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return Path(path)


def write_csv(frame, path, **to_csv) -> Path:
    """``frame.to_csv(path, **to_csv)``, atomically."""
    with atomic_path(path) as tmp:
        frame.to_csv(tmp, **to_csv)
    return Path(path)


def save_figure(fig, path, **savefig) -> Path:
    """``fig.savefig(path, **savefig)``, atomically.

    ``fig`` is a ``matplotlib.figure.Figure``; one made with ``Figure()`` (object API) renders
    with the Agg canvas on savefig, so no backend is needed, and there is nothing to close.
    The format is ``path``'s suffix (PNG when it has none), given to savefig explicitly: the
    temporary file's name would otherwise decide it.
    """
    savefig.setdefault("format", Path(path).suffix.lstrip(".").lower() or "png")
    with atomic_path(path) as tmp:
        fig.savefig(tmp, **savefig)
    return Path(path)


def _finite_or_none(obj):
    """NaN and infinities as None, recursively (JSON has no NaN)."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {str(k): _finite_or_none(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite_or_none(v) for v in obj]
    if hasattr(obj, "item") and callable(obj.item) and getattr(obj, "ndim", 1) == 0:  # numpy scalars
        return _finite_or_none(obj.item())
    return obj


def strict_json(obj) -> str:
    """``obj`` as strict JSON (NaN and infinities written as null; other objects as strings)."""
    return json.dumps(_finite_or_none(json.loads(json.dumps(obj, default=str))), indent=2, allow_nan=False)
