"""Wing morphology: planform, mass properties and the chord moments of the span integrals.

The wing spans ``r`` in ``[r0, r0 + R]`` from the stroke axis (``Morphology.r0``, the root
offset, 0 for the fruit fly) and its chord at ``r`` is ``c(r_hat)`` with ``r_hat = (r - r0)/R``
measured along the wing from its root. Two planforms (``Morphology.planform``):

- ``"beta"`` (default): Ellington's beta-distributed chord (Ellington 1984),
  ``c(r_hat) = c_bar * Beta(r_hat; p, q)`` with ``p, q`` set by the first and second radii of
  area moment. The pitch axis lies ``x0_hat`` chords behind the leading edge all along the span.
- the name of a table ``dynamics/data/planforms/NAME.csv`` (:func:`planform_table`): the chord
  sampled along the wing and, optionally, the pitch axis's distance from the leading edge,
  which then varies along the span, ``x0(r) = le_hat / chord_hat``.

Every span integral of the quasi-steady model (and of the added mass) reduces to a moment

    S(a, b, k) = int_{r0}^{r0+R} r^a c(r)^b x0(r)^k dr        (Morphology.chord_moment)

(the angle of attack does not depend on span; the loads are polynomials in the axis
position ``x0`` on each strip). With the beta chord and ``r0 = 0`` the moment has the closed form
``x0_hat^k R^(a+1) c_bar^b B(a + b(p-1) + 1, b(q-1) + 1) / B(p, q)^b``; a root offset expands
``r^a = (r0 + s)^a`` by the binomial theorem (integer ``a``); a table is integrated exactly on the
linear interpolant of its samples (8-point Gauss-Legendre on every interval).

Rigid-body properties (mass, inertia, centre of mass) are fields of :class:`Morphology`.
:meth:`Morphology.fruit_fly` takes them from Table I as given; they are not those of the
beta planform (Table I's centre of mass is a rectangle's). :meth:`Morphology.from_planform`
computes them for a flat plate of the planform, uniform thickness and density.
"""
from __future__ import annotations

import csv
import math
import re
from dataclasses import dataclass, field, replace
from importlib import resources

import numpy as np

G_ACCEL = 9.81
"""Gravitational acceleration [m/s^2]."""
G_MM2 = 1e-3 * 1e-6
"""One g mm^2 in kg m^2 (the unit of Table I's inertias)."""
BETA = "beta"
"""The name of Ellington's beta planform (``Morphology.planform``'s default)."""
PLANFORM_DIR = ("data", "planforms")
"""Where the planform tables live, inside the ``dynamics`` package."""
_GAUSS_POINTS = 8
"""Gauss-Legendre points per table interval: exact for polynomials of degree <= 15, hence for every
moment ``S(a, b, k)`` of the linear interpolant with integer ``0 <= k <= b`` and ``a + b <= 15``."""
_TABLE_TOLERANCE = 1e-3
"""How closely a table's mean chord (1 in units of c_bar) and its radii of area moment must match
the Morphology's ``c_bar``, ``r1_hat``, ``r2_hat`` (relative)."""


def _log_beta(a: float, b: float) -> float:
    return math.lgamma(a) + math.lgamma(b) - math.lgamma(a + b)


def _beta_exponents(r1: float, r2: float) -> tuple[float, float]:
    """Ellington's ``(p, q)`` from the radii of the first and second moments of area."""
    s = r1 * (1 - r1) / (r2 ** 2 - r1 ** 2) - 1
    return r1 * s, (1 - r1) * s


def _chord_moment(R: float, c_bar: float, p: float, q: float, a: float, b: int) -> float:
    """``int_0^R r^a c(r)^b dr`` of the beta chord with exponents ``p, q``."""
    x, y = a + b * (p - 1) + 1, b * (q - 1) + 1
    if x <= 0 or y <= 0:
        raise ValueError(f"chord moment (a={a}, b={b}) diverges for p={p:.4f}, q={q:.4f}")
    return R ** (a + 1) * c_bar ** b * math.exp(_log_beta(x, y) - b * _log_beta(p, q))


def _shifted_moment(moment, r0: float, a, b: int) -> float:
    """``int_{r0}^{r0+R} r^a c(r - r0)^b dr`` from ``moment(j, b) = int_0^R s^j c(s)^b ds``.

    ``r^a = sum_j binom(a, j) r0^(a-j) s^j`` for integer ``a >= 0``; ``r0 = 0`` is the moment itself.
    """
    if r0 == 0:
        return moment(a, b)
    if not (float(a).is_integer() and a >= 0):
        raise ValueError(f"chord moment S(a={a}, b={b}) with a root offset r0 = {r0!r} needs an integer a >= 0 "
                         "(the closed form expands r^a = (r0 + s)^a by the binomial theorem)")
    a = int(a)
    return sum(math.comb(a, j) * r0 ** (a - j) * moment(j, b) for j in range(a + 1))


def _check_order(a, b, k):
    if not (isinstance(b, (int, np.integer)) and b >= 0):
        raise ValueError(f"chord moment: b must be an integer >= 0, got {b!r}")
    if not (isinstance(k, (int, np.integer)) and 0 <= k <= b):
        raise ValueError(f"chord moment: k must be an integer with 0 <= k <= b (the loads need x0^k c^b "
                         f"with k <= b; a larger k divides by the chord), got k={k!r}, b={b!r}")


@dataclass(frozen=True)
class PlanformTable:
    """A tabulated planform (``dynamics/data/planforms/NAME.csv``), read by :func:`planform_table`.

    Attributes
    ----------
    name : str
        The table's name (its file name without ``.csv``).
    r_hat : ndarray
        Stations along the wing from its root, ``(r - r0) / R``, increasing from 0 to 1 [-].
    chord_hat : ndarray
        Chord over the mean chord, ``c / c_bar``, at each station [-] (>= 0).
    le_hat : ndarray or None
        Distance from the pitch axis to the leading edge over ``c_bar`` [-] (positive when the
        leading edge lies ahead of the axis), or None: the axis is then ``x0_hat`` chords behind
        the leading edge everywhere.

    Between the stations every column is interpolated linearly (the wing is the polygon of the
    samples), so the pitch axis there is ``x0 = le_hat / chord_hat`` of the interpolated columns.
    """

    name: str
    r_hat: np.ndarray
    chord_hat: np.ndarray
    le_hat: np.ndarray | None

    def interpolate(self, r_hat):
        """``(chord_hat, le_hat)`` at ``r_hat`` (arrays; ``le_hat`` None without the column)."""
        ch = np.interp(r_hat, self.r_hat, self.chord_hat)
        le = None if self.le_hat is None else np.interp(r_hat, self.r_hat, self.le_hat)
        return ch, le

    def integral(self, integrand) -> float:
        """``int_0^1 integrand(s, chord_hat(s), le_hat(s)) ds`` by 8-point Gauss-Legendre per interval."""
        x, w = np.polynomial.legendre.leggauss(_GAUSS_POINTS)
        lo, h = self.r_hat[:-1, None], np.diff(self.r_hat)[:, None]
        s = lo + 0.5 * h * (x[None, :] + 1.0)
        ch, le = self.interpolate(s)
        return float(np.sum(0.5 * h * w[None, :] * integrand(s, ch, le)))


def planform_names() -> tuple[str, ...]:
    """The planforms ``Morphology.planform`` accepts: ``"beta"``, then every shipped table (sorted)."""
    folder = resources.files(__package__).joinpath(*PLANFORM_DIR)
    tables = sorted(p.name[:-4] for p in folder.iterdir() if p.name.endswith(".csv")) if folder.is_dir() else []
    return (BETA, *tables)


def _planform_text(name: str) -> str:
    """The text of the shipped table ``name`` (package data)."""
    path = resources.files(__package__).joinpath(*PLANFORM_DIR, f"{name}.csv")
    if not path.is_file():
        raise ValueError(f"Morphology.planform: unknown planform {name!r}; choose one of "
                         f"{', '.join(planform_names())} (a table is dynamics/data/planforms/NAME.csv)")
    return path.read_text(encoding="utf-8")


def planform_table(name: str) -> PlanformTable:
    """Read and check the planform table ``dynamics/data/planforms/NAME.csv``.

    The file is CSV with a header line ``r_hat,chord_hat`` or ``r_hat,chord_hat,le_hat``;
    lines starting with ``#`` are comments (its source, how it was made). ``r_hat`` must
    increase strictly from exactly 0 to exactly 1, ``chord_hat`` be finite and >= 0 and
    ``le_hat`` be finite: the pitch axis may lie off the chord (a wing hinged ahead of its
    leading edge, or a peer's wing as its code places it), every load is exact there. Raises ValueError
    naming the file and what is wrong.
    """
    if not (isinstance(name, str) and re.fullmatch(r"[A-Za-z0-9_][A-Za-z0-9_.-]*", name)):
        raise ValueError(f"Morphology.planform must be {BETA!r} or a table name (letters, digits, _ . -), got {name!r}")
    where = f"dynamics/data/planforms/{name}.csv"
    lines = [ln for ln in _planform_text(name).splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    rows = list(csv.reader(lines))
    if not rows or [c.strip() for c in rows[0]] not in (["r_hat", "chord_hat"], ["r_hat", "chord_hat", "le_hat"]):
        raise ValueError(f"{where}: the header must be r_hat,chord_hat or r_hat,chord_hat,le_hat, "
                         f"got {rows[0] if rows else 'nothing'}")
    header = [c.strip() for c in rows[0]]
    try:
        data = np.array([[float(v) for v in row] for row in rows[1:]], dtype=float)
    except ValueError as err:
        raise ValueError(f"{where}: every value must be a number ({err})") from None
    if data.ndim != 2 or data.shape[0] < 2 or data.shape[1] != len(header):
        raise ValueError(f"{where}: needs at least two rows of {len(header)} numbers")
    if not np.all(np.isfinite(data)):
        raise ValueError(f"{where}: every value must be finite")
    r_hat, chord_hat = data[:, 0], data[:, 1]
    if r_hat[0] != 0.0 or r_hat[-1] != 1.0 or np.any(np.diff(r_hat) <= 0):
        raise ValueError(f"{where}: r_hat must increase strictly from 0 (the wing root) to 1 (the tip)")
    if np.any(chord_hat < 0):
        raise ValueError(f"{where}: chord_hat must be >= 0, got {chord_hat.min()!r} at r_hat = "
                         f"{r_hat[np.argmin(chord_hat)]!r}")
    le_hat = data[:, 2] if len(header) == 3 else None
    for a in (r_hat, chord_hat, le_hat):
        if a is not None:
            a.setflags(write=False)
    return PlanformTable(name, r_hat, chord_hat, le_hat)


def _check_planform(R, c_bar, r1_hat, r2_hat):
    for name, value in (("R", R), ("c_bar", c_bar)):
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"Morphology.{name} must be a positive finite number, got {value!r}")
    if not 0 < r1_hat < r2_hat < 1:
        raise ValueError(
            f"Morphology needs 0 < r1_hat < r2_hat < 1, got r1_hat={r1_hat}, r2_hat={r2_hat}")
    if r2_hat ** 2 - r1_hat ** 2 >= r1_hat * (1 - r1_hat):
        raise ValueError("Morphology: r2_hat too large for a beta planform (p, q would be <= 0)")


def _check_root_offset(r0):
    if isinstance(r0, bool) or not isinstance(r0, (int, float)) or not (math.isfinite(r0) and r0 >= 0):
        raise ValueError(f"Morphology.r0 (the wing root's distance from the stroke axis) must be a finite "
                         f"number >= 0 [m], got {r0!r}")


def _load_planform(planform, x0_hat, c_bar, r1_hat, r2_hat) -> PlanformTable | None:
    """The table of ``planform`` (None for the beta chord), checked against the other fields."""
    if planform == BETA:
        return None
    table = planform_table(planform)
    if table.le_hat is not None and x0_hat != 0:
        raise ValueError(f"Morphology.x0_hat must be 0 with planform {planform!r}: its le_hat column places the "
                         f"pitch axis (x0 = le_hat / chord_hat along the span), got x0_hat={x0_hat!r}")
    mean = table.integral(lambda s, ch, le: ch)
    r1 = table.integral(lambda s, ch, le: s * ch) / mean
    r2 = math.sqrt(table.integral(lambda s, ch, le: s * s * ch) / mean)
    for what, value, expected in (("mean of chord_hat", mean, 1.0), ("r1_hat", r1, r1_hat), ("r2_hat", r2, r2_hat)):
        if abs(value / expected - 1) > _TABLE_TOLERANCE:
            raise ValueError(
                f"Morphology: planform {planform!r} has mean chord_hat {mean:.6g}, r1_hat {r1:.6g}, r2_hat {r2:.6g}; "
                f"its {what} must match {expected!r} to {_TABLE_TOLERANCE:g} relative (chord_hat is chord / c_bar, "
                "and the fields r1_hat, r2_hat are the table's radii of area moment)")
    return table


def _moment_function(R, c_bar, r1_hat, r2_hat, x0_hat, r0, table):
    """``S(a, b, k) = int_{r0}^{r0+R} r^a c^b x0^k dr`` of one planform (module docstring)."""
    if table is None:
        p, q = _beta_exponents(r1_hat, r2_hat)

        def from_root(j, b):
            return _chord_moment(R, c_bar, p, q, j, b)
    else:
        def from_root(j, b):
            return R ** (j + 1) * c_bar ** b * table.integral(lambda s, ch, le: s ** j * ch ** b)

    def S(a, b, k=0):
        _check_order(a, b, k)
        if table is not None and table.le_hat is not None and k > 0:
            # x0^k c^b = le^k c^(b-k) c_bar^b: a polynomial on every interval of the table
            return R * c_bar ** b * table.integral(lambda s, ch, le: (r0 + R * s) ** a * ch ** (b - k) * le ** k)
        moment = _shifted_moment(from_root, r0, a, b)
        return moment if k == 0 else x0_hat ** k * moment
    return S


@dataclass(frozen=True)
class Morphology:
    """Wing and body parameters (SI units throughout).

    Attributes
    ----------
    R : float
        Wing length from its root to its tip [m].
    c_bar : float
        Mean chord [m].
    r1_hat, r2_hat : float
        Non-dimensional radii of the first and second moments of wing area, measured from the
        wing root over R [-]. They set the beta chord; with a tabulated planform they must be
        the table's (checked to 1e-3).
    m_w : float
        Wing mass [kg].
    I_xx, I_yy, I_zz : float
        Moments of inertia about the wing axes x (normal), y (span), z (chord), through the
        wing frame's origin on the stroke axis [kg m^2].
    I_yz : float
        Magnitude of the product of inertia ``|int y z dm|`` [kg m^2]; its sign follows the
        side of the chord (:attr:`dynamics.conventions.Conventions.chord_side`).
    y_com, z_com : float
        Centre of mass along the span from the stroke axis and along the chord from the pitch
        axis, the wing frame's origin [m] (the leading edge for ``x0_hat = 0``, as Table I's);
        ``z_com`` is a distance, its side also follows ``chord_side``.
    m_body : float
        Insect body mass [kg].
    f : float
        Flapping (driving) frequency [Hz].
    rho_air : float
        Air density [kg/m^3].
    C_rd : float
        Rotational damping coefficient (Whitney & Wood 2010) [-].
    x0_hat : float
        Pitch-axis position as a fraction of the chord behind the leading edge [-]. Every load
        takes its chordwise arm from this axis (docs/model.md, section 6). Must be 0 with a
        planform table that has an ``le_hat`` column (which places the axis itself).
    r0 : float
        Root offset [m]: the wing spans ``r`` in ``[r0, r0 + R]`` from the stroke axis (default
        0: the root on the axis, as Table I's wing). The fields above (inertias, ``y_com``) are
        about the stroke axis, as given; :meth:`from_planform` computes them with the offset.
    planform : str
        ``"beta"`` (default): Ellington's beta chord of ``c_bar, r1_hat, r2_hat``. Otherwise the
        name of a table ``dynamics/data/planforms/NAME.csv`` (:func:`planform_table`,
        :func:`planform_names`): for a wing whose source gives another chord. A plain string,
        so that the morphology stays hashable and JSON data.
    source : str
        Where the numbers come from (not part of equality: a reworded citation is the same
        model).

    See Also
    --------
    Morphology.fruit_fly : Table I's numbers.
    Morphology.from_planform : the mass properties of a flat plate of the planform.
    dynamics.insects : the registry of named, cited morphologies.
    """

    R: float
    c_bar: float
    r1_hat: float
    r2_hat: float
    m_w: float
    I_xx: float
    I_yy: float
    I_zz: float
    I_yz: float
    y_com: float
    z_com: float
    m_body: float
    f: float
    rho_air: float = 1.225
    C_rd: float = 5.0
    x0_hat: float = 0.0
    r0: float = 0.0
    planform: str = BETA
    source: str = field(default="", compare=False)

    def __post_init__(self):
        for name in ("R", "c_bar", "m_w", "I_xx", "I_yy", "I_zz", "m_body", "f", "rho_air"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"Morphology.{name} must be a positive finite number, got {value!r}")
        _check_planform(self.R, self.c_bar, self.r1_hat, self.r2_hat)
        if self.I_yy * self.I_zz - self.I_yz ** 2 <= 0:
            raise ValueError("Morphology: inertia tensor is not positive definite (I_yy I_zz <= I_yz^2)")
        _check_root_offset(self.r0)
        if not isinstance(self.planform, str):
            raise ValueError(f"Morphology.planform must be a string ({BETA!r} or a table name), got {self.planform!r}")
        # an integer 0 would write "0" where a float writes "0.0": equal specs, different digests
        object.__setattr__(self, "r0", float(self.r0))
        # the table's samples, read once per instance (immutable; not a field, so not part of equality)
        object.__setattr__(self, "_table",
                           _load_planform(self.planform, self.x0_hat, self.c_bar, self.r1_hat, self.r2_hat))

    @classmethod
    def fruit_fly(cls) -> "Morphology":
        """Drosophila wing of Table I of the paper (000_ff3e69ed7fd9cf3c), body 2 mg, 240 Hz."""
        g_mm2 = G_MM2  # g mm^2 -> kg m^2
        return cls(
            R=3e-3, c_bar=0.97e-3, r1_hat=0.45, r2_hat=0.5178,
            m_w=1.6e-9,
            I_xx=6.77e-6 * g_mm2, I_yy=9.53e-7 * g_mm2, I_zz=5.82e-6 * g_mm2, I_yz=1.64e-6 * g_mm2,
            y_com=1.5e-3, z_com=0.485e-3,
            m_body=2e-6, f=240.0, rho_air=1.225, C_rd=5.0, x0_hat=0.0,
            source="Table I of 000_ff3e69ed7fd9cf3c (fruit fly)",
        )

    @classmethod
    def from_planform(cls, R: float, c_bar: float, r1_hat: float, r2_hat: float, thickness: float,
                      density: float, m_body: float, f: float, *, rho_air: float = 1.225,
                      C_rd: float = 5.0, x0_hat: float = 0.0, r0: float = 0.0, planform: str = BETA,
                      source: str = "") -> "Morphology":
        """The mass properties of a flat plate of the planform (beta chord by default).

        The wing is a plate of uniform ``thickness`` and ``density`` whose chord at span
        ``r`` (in ``[r0, r0 + R]`` from the stroke axis) is the planform's ``c(r)``, centred on
        the plane x = 0 of the wing frame, its leading edge ``x0 c(r)`` ahead of the pitch axis
        (the span axis y; ``x0 = x0_hat``, or the table's ``le_hat / chord_hat``). With ``zeta``
        the distance from the pitch axis towards the trailing edge (``z = chord_side * zeta``,
        ``zeta`` in ``[-x0 c, (1 - x0) c]``), ``mu = density * thickness`` and
        ``S(a, b, k) = int r^a c^b x0^k dr`` the chord moments over ``[r0, r0 + R]``
        (:meth:`chord_moment`; with a root offset their ``r^a`` is the distance from the stroke
        axis, so the span moments ``S(1, .)`` and ``S(2, .)`` are the shifted ones), in closed form:

        - ``m_w = mu S(0, 1) = mu R c_bar`` (the mean chord's definition)
        - ``y_com = S(1, 1) / S(0, 1) = r0 + r1_hat R`` (the first moment's definition, shifted)
        - ``z_com = (S(0, 2) - 2 S(0, 2, 1)) / (2 S(0, 1))``, i.e. ``(1/2 - x0_hat) S(0, 2) / S(0, 1)``
          for a constant axis (from the pitch axis, the wing frame's origin: this is what the
          equations use; from the leading edge when ``x0_hat = 0``)
        - ``I_zz = int (x^2 + y^2) dm = mu S(2, 1) + m_w t^2 / 12``: the shifted second moment,
          ``S(2, 1) = S_0(2, 1) + 2 r0 S_0(1, 1) + r0^2 S_0(0, 1)`` with ``S_0`` from the root
        - ``I_yy = int (x^2 + z^2) dm = mu K + m_w t^2 / 12``, with
          ``K = (S(0, 3) - 3 S(0, 3, 1) + 3 S(0, 3, 2)) / 3``, i.e. ``k S(0, 3)`` and
          ``k = ((1 - x0_hat)^3 + x0_hat^3) / 3`` for a constant axis (no span moment: no shift)
        - ``I_xx = int (y^2 + z^2) dm = mu (S(2, 1) + K)`` (the shifted second moment again)
        - ``I_yz = int y zeta dm = mu (S(1, 2) - 2 S(1, 2, 1)) / 2``, i.e.
          ``mu (1 - 2 x0_hat) S(1, 2) / 2``: the shifted first moment (the magnitude the
          equations sign with ``chord_side``; negative if the axis lies behind mid-chord)

        so ``I_yy + I_zz - I_xx = m_w t^2 / 6``: a thin plate's perpendicular-axis rule with
        the plate's own thickness kept.

        How Table I differs. At Table I's ``R, c_bar, r1_hat, r2_hat`` and the thickness
        that gives its wing mass (``t = m_w / (1200 kg/m^3 R c_bar) = 0.458 um``; Table I's
        own 0.45 um gives 1.571e-9 kg, 1.8 % less), the beta plate has ``I_xx, I_yy, I_zz,
        I_yz`` equal to 0.66, 0.63, 0.66 and 0.64 times Table I's, and its centre of mass
        lies at 0.90 times Table I's ``y_com`` and 1.07 times its ``z_com``
        (``tests/dynamics/test_morphology.py`` prints and checks these ratios). Table I's
        centre of mass is a rectangle's (R/2, c_bar/2), but its inertias are not a
        rectangle's either (a rectangle of Table I's mass has ``I_zz = m_w R^2 / 3``, 0.82
        times Table I's, and ``I_yy = m_w c_bar^2 / 3``, 0.53 times): Table I's inertias are
        about 1.5 times the beta plate's whatever their origin. The fruit fly keeps Table I's
        numbers (:meth:`fruit_fly`).

        Parameters
        ----------
        R, c_bar : float
            Wing length and mean chord [m].
        r1_hat, r2_hat : float
            Radii of the first and second moments of area over R, from the wing root [-] (a
            table's own, for a tabulated ``planform``).
        thickness : float
            Plate thickness [m].
        density : float
            Plate density [kg/m^3] (insect cuticle is about 1200).
        m_body, f : float
            Body mass [kg] and wingbeat frequency [Hz].
        rho_air, C_rd, x0_hat, r0, planform, source
            As the fields of :class:`Morphology`.

        Returns
        -------
        Morphology
        """
        _check_planform(R, c_bar, r1_hat, r2_hat)
        _check_root_offset(r0)
        for name, value in (("thickness", thickness), ("density", density)):
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"Morphology.from_planform: {name} must be a positive finite number, got {value!r}")
        if not (math.isfinite(x0_hat) and 0 <= x0_hat <= 1):
            raise ValueError(f"Morphology.from_planform: x0_hat must lie in [0, 1] (a pitch axis on the chord), "
                             f"got {x0_hat!r}")
        table = _load_planform(planform, x0_hat, c_bar, r1_hat, r2_hat)
        S = _moment_function(R, c_bar, r1_hat, r2_hat, x0_hat, float(r0), table)
        mu = density * thickness
        own_factor = thickness ** 2 / 12  # int x^2 dm across the thickness, per unit mass
        if table is None or table.le_hat is None:
            # a constant axis: the closed forms of x0_hat (the beta plate's numbers as before)
            if table is None:
                m_w = mu * R * c_bar  # mu S(0, 1): c_bar is the mean chord
                y_com = r0 + r1_hat * R  # S(1, 1) / S(0, 1), by the definition of r1_hat
            else:
                m_w, y_com = mu * S(0, 1), S(1, 1) / S(0, 1)
            k = ((1 - x0_hat) ** 3 + x0_hat ** 3) / 3
            own = m_w * own_factor
            I_xx, I_yy = mu * (S(2, 1) + k * S(0, 3)), mu * k * S(0, 3) + own
            I_yz = mu * (1 - 2 * x0_hat) * S(1, 2) / 2
            z_com = (0.5 - x0_hat) * S(0, 2) / S(0, 1)
        else:
            m_w, y_com = mu * S(0, 1), S(1, 1) / S(0, 1)
            own = m_w * own_factor
            K = (S(0, 3) - 3 * S(0, 3, 1) + 3 * S(0, 3, 2)) / 3
            I_xx, I_yy = mu * (S(2, 1) + K), mu * K + own
            I_yz = mu * (S(1, 2) - 2 * S(1, 2, 1)) / 2
            z_com = (S(0, 2) - 2 * S(0, 2, 1)) / (2 * S(0, 1))
        return cls(
            R=R, c_bar=c_bar, r1_hat=r1_hat, r2_hat=r2_hat, m_w=m_w,
            I_xx=I_xx, I_yy=I_yy, I_zz=mu * S(2, 1) + own, I_yz=I_yz, y_com=y_com, z_com=z_com,
            m_body=m_body, f=f, rho_air=rho_air, C_rd=C_rd, x0_hat=x0_hat, r0=r0, planform=planform,
            source=source)

    def with_(self, **changes) -> "Morphology":
        """A copy with some fields changed."""
        return replace(self, **changes)

    # --- planform -------------------------------------------------------------------
    @property
    def beta_pq(self) -> tuple[float, float]:
        """Ellington's beta-chord exponents ``(p, q)`` from ``r1_hat``, ``r2_hat``."""
        return _beta_exponents(self.r1_hat, self.r2_hat)

    @property
    def table(self) -> PlanformTable | None:
        """The planform table (:class:`PlanformTable`), or None for the beta chord."""
        return self._table

    @property
    def axis_varies(self) -> bool:
        """Whether the pitch axis's chord fraction varies along the span (a table with ``le_hat``)."""
        return self._table is not None and self._table.le_hat is not None

    @property
    def tip_radius(self) -> float:
        """Distance of the wing tip from the stroke axis, ``r0 + R`` [m]."""
        return self.r0 + self.R

    def chord(self, r_hat):
        """Chord length [m] at ``r_hat = (r - r0)/R`` along the wing from its root (array-like in [0, 1])."""
        r_hat = np.asarray(r_hat, dtype=float)
        if self._table is not None:
            return self.c_bar * self._table.interpolate(r_hat)[0]
        p, q = self.beta_pq
        log_b = _log_beta(p, q)
        with np.errstate(divide="ignore"):
            return self.c_bar * np.exp((p - 1) * np.log(r_hat) + (q - 1) * np.log1p(-r_hat) - log_b)

    def pitch_axis(self, r_hat):
        """The pitch axis's distance behind the leading edge in chords, ``x0``, at ``r_hat`` [-].

        ``x0_hat`` everywhere, or the table's ``le_hat / chord_hat`` (0 where the chord vanishes).
        """
        r_hat = np.asarray(r_hat, dtype=float)
        if not self.axis_varies:
            return np.full(r_hat.shape, float(self.x0_hat))
        ch, le = self._table.interpolate(r_hat)
        return np.divide(le, ch, out=np.zeros_like(ch), where=ch > 0)

    def chord_moment(self, a: float, b: int, k: int = 0) -> float:
        """``S(a, b, k) = int_{r0}^{r0+R} r^a c(r)^b x0(r)^k dr`` [m^(a+b+1)] (module docstring).

        ``r`` is the distance from the stroke axis, ``x0`` the pitch axis's chord fraction
        (:meth:`pitch_axis`). Beta chord: the closed form, ``x0_hat^k S(a, b, 0)`` (a number or,
        through ``dynamics.equations.SymbolicMorphology``, a CasADi expression of a symbolic
        ``x0_hat``). Table: the exact integral of the linear interpolant (8-point Gauss-Legendre
        on every interval; exact for integer ``a`` with ``a + b <= 15``).

        Raises
        ------
        ValueError
            For ``b`` not an integer >= 0, ``k`` not an integer in ``[0, b]``, a divergent beta
            moment, or a non-integer ``a`` with a root offset on the beta chord.
        """
        S = _moment_function(self.R, self.c_bar, self.r1_hat, self.r2_hat, self.x0_hat, self.r0, self._table)
        return S(a, b, k)

    # --- scales ---------------------------------------------------------------------
    @property
    def torque_scale(self) -> float:
        """``I_xx f^2`` [N m]: the paper's scale of every dimensionless torque (Eq. 35)."""
        return self.I_xx * self.f ** 2

    @property
    def weight(self) -> float:
        """Insect weight ``m_body g`` [N]."""
        return self.m_body * G_ACCEL

    @property
    def resonant_k_s(self) -> float:
        """Stroke stiffness coefficient of resonance at the drive, ``(2 pi)^2 I_zz / I_xx``."""
        return (2 * math.pi) ** 2 * self.I_zz / self.I_xx
