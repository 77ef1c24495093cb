"""Insects as data: a registry of named morphologies, each from a cited source.

The registry is ``dynamics/data/insects.csv`` (package data), one row per insect, read
afresh on every call (nothing is cached at module level). Its columns:

``name``
    The registry name (``--insect NAME`` on every study).
``mass_properties``
    ``table``: the row gives the wing's mass, inertias and centre of mass as published (the
    fruit fly's Table I). ``planform``: they are computed by
    :meth:`dynamics.Morphology.from_planform` from the planform, a plate density
    (``wing_density_kg_m3``) and the published wing mass ``m_w_kg`` (the thickness is the one
    that gives that mass) or, without one, ``thickness_m``.
``R_m, c_bar_m, r1_hat, r2_hat, m_w_kg, m_body_kg, f_Hz, rho_air_kg_m3, C_rd, x0_hat``
    As the fields of :class:`dynamics.Morphology`, in SI units.
``r0_m``
    The wing root's distance from the stroke axis, ``Morphology.r0`` [m] (0: the root on the
    axis). A ``table`` row's inertias and centre of mass are about the stroke axis as given;
    a ``planform`` row's are computed with the offset.
``planform``
    ``Morphology.planform``: ``beta`` (Ellington's beta chord of ``c_bar_m, r1_hat, r2_hat``)
    or the name of a table ``dynamics/data/planforms/NAME.csv``.
``I_xx_g_mm2, I_yy_g_mm2, I_zz_g_mm2, I_yz_g_mm2, y_com_m, z_com_m``
    ``table`` rows only. Inertias in g mm^2 (Table I's unit), converted with
    :data:`dynamics.morphology.G_MM2` as :meth:`dynamics.Morphology.fruit_fly` does.
``source``
    Authors, year, title, journal of every number of the row.
``note``
    What was computed rather than published, and every number that could not be checked
    against the source itself.

To add an insect, add a row (and, for a ``table`` row, its published inertias); the tests
of ``tests/dynamics/test_insects.py`` run over every row.
"""
from __future__ import annotations

import csv
from importlib import resources

from .morphology import BETA, G_MM2, Morphology, planform_table

DEFAULT = "fruit_fly"
"""The insect of ``Morphology.fruit_fly()`` and of every study's default ``--insect``."""
DATA = "insects.csv"
_FLOATS = ("R_m", "c_bar_m", "r1_hat", "r2_hat", "m_body_kg", "f_Hz", "rho_air_kg_m3", "C_rd", "x0_hat", "r0_m")
_TABLE = ("m_w_kg", "I_xx_g_mm2", "I_yy_g_mm2", "I_zz_g_mm2", "I_yz_g_mm2", "y_com_m", "z_com_m")
COLUMNS = ("name", "mass_properties", *_FLOATS, "planform", *_TABLE, "wing_density_kg_m3", "thickness_m", "source",
           "note")
"""Columns of ``insects.csv``, in order."""


def rows() -> list[dict]:
    """The rows of ``insects.csv`` as dicts of strings (in file order)."""
    text = resources.files(__package__).joinpath("data", DATA).read_text(encoding="utf-8")
    lines = [line for line in text.splitlines() if line.strip() and not line.startswith("#")]
    reader = csv.DictReader(lines)
    if tuple(reader.fieldnames or ()) != COLUMNS:
        raise ValueError(f"dynamics/data/{DATA} has columns {reader.fieldnames}, expected {list(COLUMNS)}")
    return list(reader)


def names() -> tuple[str, ...]:
    """Every registered insect, in file order (the fruit fly first)."""
    return tuple(r["name"] for r in rows())


def _row(name: str) -> dict:
    found = [r for r in rows() if r["name"] == name]
    if not found:
        raise ValueError(f"unknown insect {name!r}; choose one of {', '.join(names())} "
                         f"(or add a row to dynamics/data/{DATA})")
    return found[0]


def _number(row: dict, column: str) -> float:
    text = row[column].strip()
    if not text:
        raise ValueError(f"{DATA}, insect {row['name']!r}: {column} is empty; give its value "
                         f"(mass_properties={row['mass_properties']!r} needs it)")
    try:
        return float(text)
    except ValueError:
        raise ValueError(f"{DATA}, insect {row['name']!r}: {column} must be a number, got {text!r}") from None


def source(name: str) -> str:
    """The citation of insect ``name`` (authors, year, title, journal), with its note."""
    row = _row(name)
    return row["source"] + (f" Note: {row['note']}" if row["note"] else "")


def get(name: str) -> Morphology:
    """The :class:`~dynamics.Morphology` of the registered insect ``name``.

    ``get("fruit_fly")`` is ``Morphology.fruit_fly()`` field for field, bit for bit.

    Raises
    ------
    ValueError
        For an unknown name (the message lists the known ones) or a malformed row.
    """
    row = _row(name)
    v = {c: _number(row, c) for c in _FLOATS}
    planform = row["planform"].strip()
    if not planform:
        raise ValueError(f"{DATA}, insect {name!r}: planform is empty; give 'beta' or a planform table's name")
    common = dict(m_body=v["m_body_kg"], f=v["f_Hz"], rho_air=v["rho_air_kg_m3"], C_rd=v["C_rd"],
                  x0_hat=v["x0_hat"], r0=v["r0_m"], planform=planform, source=source(name))
    kind = row["mass_properties"]
    if kind == "table":
        t = {c: _number(row, c) for c in _TABLE}
        return Morphology(R=v["R_m"], c_bar=v["c_bar_m"], r1_hat=v["r1_hat"], r2_hat=v["r2_hat"],
                          m_w=t["m_w_kg"], I_xx=t["I_xx_g_mm2"] * G_MM2, I_yy=t["I_yy_g_mm2"] * G_MM2,
                          I_zz=t["I_zz_g_mm2"] * G_MM2, I_yz=t["I_yz_g_mm2"] * G_MM2,
                          y_com=t["y_com_m"], z_com=t["z_com_m"], **common)
    if kind == "planform":
        density = _number(row, "wing_density_kg_m3")
        if row["m_w_kg"].strip():
            # m_w = mu S(0, 1): mu R c_bar for the beta chord, times a table's own mean chord_hat
            area_factor = 1.0 if planform == BETA else planform_table(planform).integral(lambda s, ch, le: ch)
            thickness = _number(row, "m_w_kg") / (density * v["R_m"] * v["c_bar_m"] * area_factor)
        else:
            thickness = _number(row, "thickness_m")
        return Morphology.from_planform(v["R_m"], v["c_bar_m"], v["r1_hat"], v["r2_hat"], thickness, density,
                                        common.pop("m_body"), common.pop("f"), **common)
    raise ValueError(f"{DATA}, insect {name!r}: mass_properties must be 'table' or 'planform', got {kind!r}")


def name_of(morphology: Morphology) -> str:
    """The registered name whose morphology equals ``morphology``, or ``"custom"``."""
    return next((n for n in names() if get(n) == morphology), "custom")
