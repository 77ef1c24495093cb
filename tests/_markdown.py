"""What the documentation tests share: a section of a Markdown file and the cells of its tables."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Table:
    """One Markdown table: its header's cells and every body row's cells (stripped)."""

    header: list[str]
    rows: list[list[str]]


def section(text: str, heading: str, doc) -> str:
    """The text after ``heading`` up to the next ``## `` heading (or the end).

    Parameters
    ----------
    text : str
        The Markdown file's text.
    heading : str
        The heading's start as written (``"## 10. Every `Conventions` field"``, ``"\\n## 2. "``).
    doc : path or str
        The file, named in the failure when ``heading`` is not in ``text``.
    """
    assert heading in text, f"{doc} lost its section {heading.strip()!r}"
    return text.split(heading, 1)[1].split("\n## ", 1)[0]


def cells(line: str) -> list[str]:
    """The stripped cells of one table line ``| a | b |``."""
    return [c.strip() for c in line.strip().strip("|").split("|")]


def tables(text: str) -> list[Table]:
    """Every table of ``text``: each run of lines starting with ``|``, a header line then a rule line.

    Raises
    ------
    AssertionError
        A table's second line is not a rule (``|---|:--:|``).
    """
    runs, run = [], []
    for line in text.splitlines() + [""]:
        if line.strip().startswith("|"):
            run.append(line.strip())
        elif run:
            runs.append(run)
            run = []
    out = []
    for lines in runs:
        assert len(lines) >= 2 and set(lines[1].replace("|", "").strip()) <= set("-: "), \
            f"a table without its rule line under the header: {lines[0]!r}"
        out.append(Table(cells(lines[0]), [cells(ln) for ln in lines[2:]]))
    return out
