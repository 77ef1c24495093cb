"""One status vocabulary for results: a kind and a reason, written to CSVs as ``"kind: reason"``.

The results files keep their text (``"ok"``, ``"failed: <why>"``, ``"infeasible: <why>"``, ...);
code decides on the :class:`Status` kind, read once by :meth:`Status.parse`, never on a prefix
of the text.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass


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
