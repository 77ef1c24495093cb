"""One status vocabulary for results: a kind and a reason, written to CSVs as ``"kind: reason"``.

The results files keep their text (``"ok"``, ``"failed: <why>"``, ``"infeasible: <why>"``, ...);
code decides on the :class:`Status` kind, read once by :meth:`Status.parse`, never on a prefix
of the text.
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np


class Status(enum.Enum):
    """What a result is: usable (``OK``) or why not."""

    OK = "ok"
    INFEASIBLE = "infeasible"
    FAILED = "failed"
    REJECTED = "rejected"
    NOT_REACHED = "not reached"

    @classmethod
    def parse(cls, text) -> "Status | None":
        """The kind of a status text ``"kind"`` or ``"kind: reason"``; None for any other text."""
        if not isinstance(text, str):
            return None
        try:
            return cls(text.split(":", 1)[0].strip())
        except ValueError:
            return None


@dataclass(frozen=True)
class Outcome:
    """A status and its reason; ``str()`` is the text the results files hold."""

    status: Status
    reason: str = ""

    @property
    def ok(self) -> bool:
        return self.status is Status.OK

    def __str__(self) -> str:
        return self.status.value + (f": {self.reason}" if self.reason else "")

    @classmethod
    def parse(cls, text) -> "Outcome | None":
        """The outcome a status text ``"kind"`` or ``"kind: reason"`` says; None for any other text."""
        kind = Status.parse(text)
        if kind is None:
            return None
        return cls(kind, text.split(":", 1)[1].strip() if ":" in text else "")


def _finite(value) -> bool:
    if isinstance(value, (np.ndarray, list, tuple)):
        return bool(np.all(np.isfinite(np.asarray(value, dtype=float))))
    try:
        return math.isfinite(float(value))
    except (TypeError, ValueError):  # None, or not a number at all
        return False


def finite_outcome(numbers, why: str = "") -> Outcome:
    """``OK`` when every number a result reports is finite, else ``FAILED`` naming those that are not.

    A result is usable only when all its numbers are: "ok" beside a NaN (PL = lift / 0 of an
    undriven wing) would be read as a value.

    Parameters
    ----------
    numbers : mapping of str to float or array
        What the result reports, by the name its reason should use (an array counts as finite
        when every entry is).
    why : str
        What made them undefined, when known ("no input power at C_in = 0"): added to the
        reason in parentheses.

    Returns
    -------
    Outcome
        e.g. ``failed: PL is not finite (no input power at C_in = 0)``.
    """
    bad = [name for name, v in numbers.items() if not _finite(v)]
    if not bad:
        return Outcome(Status.OK)
    what = f"{bad[0]} is not finite" if len(bad) == 1 else f"{', '.join(bad)} are not finite"
    return Outcome(Status.FAILED, what + (f" ({why})" if why else ""))
