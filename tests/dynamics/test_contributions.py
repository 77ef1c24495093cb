"""The contribution interface: the refactor changed no number, a term plugs in by itself.

The reference values (``tests/data/contributions_reference.csv``) were printed, with :func:`_row` at the states
of :func:`_states`, by the model as it was before aerodynamic terms became contributions
(commit 0a1bee2's ``dynamics``). The refactored model reproduces them bit for bit on the
machine that recorded them (its serialized Functions were identical too); the test asks for
1e-15 relative, so that another libm may differ in the last bit.
"""

from pathlib import Path

import casadi as ca
import numpy as np
import pandas as pd
import pytest

from dynamics import Conventions, Morphology, aerodynamics, build_model, contributions, frames
from dynamics.added_mass import FlatPlateAddedMass, NoMunkAddedMass, AxisAccelerationAddedMass
from dynamics.equations import Dynamics


NO_ADDED_MASS = Conventions(added_mass="none")
REFERENCE_CSV = Path(__file__).resolve().parents[1] / "data" / "contributions_reference.csv"
"""Rows of q'' (3) [rad per wingbeat^2], lift [N], aero_power [W], energy [I_xx f^2], F_body (3) [N]
and M_aero (3) [N m] at the 20 states of :func:`_states`, per (reading, span integration), as the
model printed them before the refactor (commit 0a1bee2, before dynamics.contributions existed),
with ``repr`` of every float."""


def reference(reading: str, span: str) -> np.ndarray:
    """The recorded rows (20 x 12) of one reading and span integration, in state order."""
    d = pd.read_csv(REFERENCE_CSV)
    d = d[(d.reading == reading) & (d.span == span)].sort_values("state")
    return d.drop(columns=["reading", "span", "state"]).to_numpy(float)


def _states():
    """The 20 random states, times and parameters of the reference (same generator, same seed)."""
    rng = np.random.default_rng(20261216)
    X = rng.uniform(-1, 1, (20, 6)) * np.array([1.2, 0.5, 1.5, 20.0, 8.0, 30.0])
    T = rng.uniform(0, 1, 20)
    P = np.column_stack([rng.uniform(20, 60, 20), rng.uniform(2, 20, 20), rng.uniform(30, 3000, 20),
                         rng.uniform(15, 27, 20)])
    return X, T, P


def _row(model, x, t, p):
    """q'' (3), lift, aero_power, energy, F_body (3), M_aero (3): what the reference holds."""
    xdot = np.array(model.rhs(x, t, p)).ravel()
    o = model.outputs(x, t, p)
    return np.r_[xdot[3:], float(o[0]), float(o[3]), float(o[4]), np.array(o[5]).ravel(), np.array(o[6]).ravel()]


@pytest.mark.parametrize("reading", ["paper-implied", "literal"])
@pytest.mark.parametrize("span", ["exact", "blade_element"])
def test_every_number_is_the_one_recorded_before_the_refactor(reading, span):
    # recorded from the model without added mass and with the paper's rotational coefficient (the
    # readings' defaults when they were printed): reference numbers of the paper's rotational coefficient
    model = build_model(Conventions.reading(reading).with_(span_integration=span, added_mass="none",
                                                           rotational_coefficient="thin_airfoil"))
    X, T, P = _states()
    got = np.array([_row(model, X[i], T[i], P[i]) for i in range(20)])
    ref = reference(reading, span)
    assert got.shape == ref.shape == (20, 12)
    np.testing.assert_allclose(got, ref, rtol=1e-15, atol=0)


def test_the_default_terms_and_their_order():
    found = contributions.registered()
    names = [c.name for c in found]
    # alphabetical modules: added_mass, then aerodynamics in its own order (a later term's
    # module may add more names, but not change these)
    quasi_steady = ["translational", "rotational", "rotational_damping"]
    assert [n for n in names if n in quasi_steady + ["added_mass", "added_mass_no_munk"]] == \
        ["added_mass", "added_mass_no_munk"] + quasi_steady
    assert len(set(names)) == len(names)
    morph = Morphology.fruit_fly()
    assert [t.name for t in contributions.active(morph, NO_ADDED_MASS)] == quasi_steady
    assert contributions.active(morph, NO_ADDED_MASS.with_(include_aerodynamics=False)) == []
    both = contributions.active(morph, Conventions(added_mass="flat_plate"))
    assert [t.name for t in both] == ["added_mass"] + quasi_steady
    no_munk = contributions.active(morph, Conventions(added_mass="flat_plate_no_munk"))
    assert [t.name for t in no_munk] == ["added_mass_no_munk"] + quasi_steady
    axis = contributions.active(morph, Conventions(added_mass="flat_plate_axis_acceleration"))
    assert [t.name for t in axis] == ["added_mass_axis_acceleration"] + quasi_steady
    # the air's inertia is not switched off with the circulatory loads
    assert [t.name for t in contributions.active(morph, Conventions(added_mass="flat_plate",
                                                                    include_aerodynamics=False))] == ["added_mass"]


def test_the_model_without_added_mass_has_no_acceleration_term():
    d = Dynamics(Morphology.fruit_fly(), NO_ADDED_MASS)
    assert not d.depends_on_acceleration
    assert Dynamics(Morphology.fruit_fly(), Conventions(added_mass="flat_plate")).depends_on_acceleration
    assert Dynamics(Morphology.fruit_fly(), Conventions(added_mass="flat_plate_no_munk")).depends_on_acceleration
    assert Dynamics(Morphology.fruit_fly(),
                    Conventions(added_mass="flat_plate_axis_acceleration")).depends_on_acceleration


@pytest.mark.parametrize("span", ["exact", "blade_element"])
def test_loads_is_the_sum_of_its_terms(span):
    """``aerodynamics.loads`` is the three quasi-steady terms' sum, in either span integration."""
    morph, conv = Morphology.fruit_fly(), Conventions(span_integration=span, n_blade_elements=16)
    w = ca.SX.sym("w", 3)
    F, M = aerodynamics.loads(w, morph, conv)
    parts = []
    for cls in aerodynamics.CONTRIBUTIONS:
        total = contributions.assemble([cls(morph, conv)], contributions.WingMotion(w, morph, conv))
        parts.append(ca.vertcat(total.F, total.M))
    fn = ca.Function("f", [w], [ca.vertcat(F, M), sum(parts[1:], parts[0])])
    for omega in ([300.0, -200.0, 700.0], [-50.0, 900.0, 10.0]):
        a, b = (np.array(v).ravel() for v in fn(omega))
        np.testing.assert_allclose(a, b, rtol=1e-13, atol=1e-22)
        assert a[1] == 0 and np.all(np.abs(np.delete(a, 1)) > 0)  # no spanwise force


class _Inertia(contributions.Contribution):
    """A toy acceleration term: a constant extra inertia ``diag(a)`` about the root [kg m^2]
    plus a velocity-only moment ``-b omega`` [N m s], no force."""

    name = "toy"
    A = np.diag([0.0, 2e-13, 5e-13])
    b = 3e-12

    @classmethod
    def selected(cls, conv):
        return True

    def integrated(self, motion):
        w, wd = motion.omega, motion.omega_dot
        A = ca.DM(self.A)
        M = -(A @ wd + ca.cross(w, A @ w)) - self.b * w
        return contributions.Load(ca.DM.zeros(3), M, 0.5 * ca.dot(w, A @ w))


def _functions(d):
    return ca.Function("f", [d.x, d.t, d.p], [d.mass_matrix, d.forcing, d.energy, d.M_aero,
                                              d.accelerations()])


def test_a_plugged_in_term_adds_to_the_mass_matrix_forcing_energy_and_loads(monkeypatch):
    """A term written only against the interface: its q''-part lands in the mass matrix, the
    rest in the forcing, its energy in the energy, and M_aero is its load at the solved q''."""
    morph = Morphology.fruit_fly()
    # no added mass: the registry the toy replaces must hold no acceleration term of the base
    conv = NO_ADDED_MASS.with_(include_aerodynamics=False, include_gravity=False)
    base = _functions(Dynamics(morph, conv))
    monkeypatch.setattr(contributions, "registered", lambda: (_Inertia,))
    d = Dynamics(morph, conv)
    assert d.depends_on_acceleration
    with_term = _functions(d)
    x, t, p = np.array([0.2, -0.1, 0.4, 3.0, -1.0, 5.0]), 0.1, [33.92, 8.0, 1410.0, 21.0]
    M0, f0, E0, _, _ = (np.array(v) for v in base(x, t, p))
    M1, f1, E1, Ma, ddq = (np.array(v) for v in with_term(x, t, p))
    q, dq = x[:3], x[3:]
    J = np.array(ca.DM(frames.euler_axes(ca.DM(q))))
    A_hat = _Inertia.A / morph.I_xx
    np.testing.assert_allclose(M1, M0 + J.T @ A_hat @ J, rtol=1e-13, atol=1e-15)
    w_hat = J @ dq
    Jdot = np.array(ca.Function("jd", [d.x], [ca.jtimes(ca.mtimes(frames.euler_axes(d.x[:3]), d.x[3:]),
                                                        d.x[:3], d.x[3:])])(x)).ravel()
    extra = J.T @ (-(A_hat @ Jdot + np.cross(w_hat, A_hat @ w_hat)) - _Inertia.b * morph.f * w_hat / morph.torque_scale)
    np.testing.assert_allclose(f1.ravel(), f0.ravel() + extra, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(E1.item(), E0.item() + 0.5 * w_hat @ A_hat @ w_hat, rtol=1e-14)
    w, wd = morph.f * w_hat, morph.f ** 2 * (J @ ddq.ravel() + Jdot)
    expected = -(_Inertia.A @ wd + np.cross(w, _Inertia.A @ w)) - _Inertia.b * w
    np.testing.assert_allclose(Ma.ravel(), expected, rtol=1e-12)


def test_a_load_not_affine_in_the_acceleration_is_refused():
    morph, conv = Morphology.fruit_fly(), Conventions()
    motion = contributions.WingMotion(ca.SX.sym("w", 3), morph, conv)
    q, dq = ca.SX.sym("q", 3), ca.SX.sym("dq", 3)
    J = frames.euler_axes(q)
    bad = contributions.Load(ca.DM.zeros(3), motion.omega_dot ** 2)
    with pytest.raises(ValueError, match="affine"):
        contributions.split_acceleration(bad, motion, J, J @ dq, morph.f)
    good = contributions.Load(ca.DM.zeros(3), 2 * motion.omega_dot)
    split = contributions.split_acceleration(good, motion, J, J @ dq, morph.f)
    assert split.depends_on_acceleration and split.M_ddq.shape == (3, 3)


def test_a_module_listing_a_non_contribution_is_refused(monkeypatch):
    import types

    fake = types.ModuleType("dynamics.fake_term")
    fake.CONTRIBUTIONS = (object,)
    monkeypatch.setattr(contributions, "_modules", lambda: ["fake_term"])
    monkeypatch.setitem(__import__("sys").modules, "dynamics.fake_term", fake)
    with pytest.raises(TypeError, match="fake_term"):
        contributions.registered()


def test_added_mass_is_the_only_registered_acceleration_term():
    """Each term says itself whether it depends on q'': only the added mass does (either form)."""
    morph = Morphology.fruit_fly()
    for cls in contributions.registered():
        conv = Conventions(added_mass="flat_plate")
        d_terms = [cls(morph, conv)]
        w = ca.SX.sym("w", 3)
        motion = contributions.WingMotion(w, morph, conv)
        load = contributions.assemble(d_terms, motion)
        assert ca.depends_on(ca.vertcat(load.F, load.M), motion.omega_dot) == \
            (cls in (FlatPlateAddedMass, NoMunkAddedMass, AxisAccelerationAddedMass))
