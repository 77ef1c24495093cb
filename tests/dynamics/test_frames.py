"""Frames: the Euler-axes matrix against finite differences of the rotation matrix."""
import math

import casadi as ca
import numpy as np
import pytest

from dynamics import frames


def _R(q, seq):
    return np.array(ca.DM(frames.rotation_matrix(ca.DM(q), seq)))


def _J(q, seq):
    return np.array(ca.DM(frames.euler_axes(ca.DM(q), seq)))


def _vee(S):
    return np.array([S[2, 1], S[0, 2], S[1, 0]])


@pytest.mark.parametrize("seq", ["zxy", "zyx"])
def test_rotation_matrix_is_orthonormal(seq):
    rng = np.random.default_rng(0)
    for _ in range(5):
        R = _R(rng.uniform(-2, 2, 3), seq)
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-14)
        assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-14)


@pytest.mark.parametrize("seq", ["zxy", "zyx"])
def test_euler_axes_give_body_angular_velocity(seq):
    """omega = J dq equals vee(R^T dR/dt), dR/dt by central differences along q + s dq."""
    rng = np.random.default_rng(1 if seq == "zxy" else 2)
    h = 1e-6
    for _ in range(10):
        q = rng.uniform(-1.3, 1.3, 3)
        dq = rng.uniform(-5, 5, 3)
        dR = (_R(q + h * dq, seq) - _R(q - h * dq, seq)) / (2 * h)
        S = _R(q, seq).T @ dR
        np.testing.assert_allclose(S, -S.T, atol=1e-8)  # skew-symmetric
        np.testing.assert_allclose(_J(q, seq) @ dq, _vee(S), rtol=0, atol=1e-8 * np.abs(dq).max())


def test_zxy_angular_velocity_formula_lines_of_model_md():
    """w_x = theta' cos psi - phi' cos theta sin psi; w_y = psi' + phi' sin theta;
    w_z = theta' sin psi + phi' cos theta cos psi."""
    rng = np.random.default_rng(3)
    for _ in range(10):
        phi, theta, psi = rng.uniform(-1.5, 1.5, 3)
        dphi, dtheta, dpsi = rng.uniform(-5, 5, 3)
        w = _J([phi, theta, psi], "zxy") @ [dphi, dtheta, dpsi]
        expected = [dtheta * math.cos(psi) - dphi * math.cos(theta) * math.sin(psi),
                    dpsi + dphi * math.sin(theta),
                    dtheta * math.sin(psi) + dphi * math.cos(theta) * math.cos(psi)]
        np.testing.assert_allclose(w, expected, rtol=0, atol=1e-13)


def test_sequences_coincide_when_one_angle_vanishes():
    # with theta = 0 or psi = 0 the order of the last two rotations does not matter
    for q in ([0.3, 0.0, -0.7], [0.3, 0.5, 0.0]):
        np.testing.assert_allclose(_R(q, "zxy"), _R(q, "zyx"), atol=1e-15)
    assert not np.allclose(_R([0.3, 0.5, -0.7], "zxy"), _R([0.3, 0.5, -0.7], "zyx"))


def test_vertical_in_wing_is_R_transpose_e_Z():
    q = [0.4, -0.2, 0.9]
    v = np.array(ca.DM(frames.vertical_in_wing(ca.DM(q)))).ravel()
    np.testing.assert_allclose(v, _R(q, "zxy").T @ [0, 0, 1], atol=1e-15)


@pytest.mark.parametrize("fn", [frames.rotation_matrix, frames.euler_axes, frames.vertical_in_wing])
def test_unknown_sequence_raises(fn):
    with pytest.raises(ValueError, match="zxy"):
        fn(ca.DM([0, 0, 0]), "xyz")
