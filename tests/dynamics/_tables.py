"""Planform tables for tests, served in place of package data (``dynamics.morphology._planform_text``).

``install(monkeypatch, name, text)`` makes ``Morphology(planform=name)`` read ``text``; the
tables here are the shipped ``beta_check`` chord (the fruit fly's beta chord) with other columns.
"""
from dynamics import morphology

AXIS = "test_axis"
"""The beta_check chord with a span-varying pitch axis, ``x0 = 0.1 + 0.4 r_hat`` (``le_hat = x0 chord_hat``)."""


def beta_check_rows(every: int = 1) -> list[tuple[str, str]]:
    """``(r_hat, chord_hat)`` text of the shipped beta_check table, every ``every``-th row (ends kept)."""
    text = morphology._planform_text("beta_check")
    rows = [tuple(ln.split(",")) for ln in text.splitlines() if ln.strip() and not ln.startswith("#")][1:]
    picked = rows[::every]
    return picked if picked[-1] == rows[-1] else picked + [rows[-1]]


def axis_text(x0=lambda r_hat: 0.1 + 0.4 * r_hat, every: int = 1) -> str:
    lines = ["# a test table: the beta_check chord, le_hat = x0(r_hat) chord_hat", "r_hat,chord_hat,le_hat"]
    lines += [f"{r},{c},{x0(float(r)) * float(c)!r}" for r, c in beta_check_rows(every)]
    return "\n".join(lines) + "\n"


def install(monkeypatch, name: str, text: str) -> None:
    """Serve ``text`` as the planform table ``name`` (every other name as shipped)."""
    original = morphology._planform_text
    monkeypatch.setattr(morphology, "_planform_text", lambda n: text if n == name else original(n))
