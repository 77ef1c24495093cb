"""Body and wing frames, the Euler angles and the wing's angular velocity.

Body frame OXYZ: Z up (gravity along -Z), X forward, XY the stroke plane. Wing frame oxyz:
x normal to the plate, y along the span, z along the chord. Generalized coordinates are
ordered ``q = (phi, theta, psi)``: stroke, deviation, rotation.
"""
from __future__ import annotations

import casadi as ca


def rot_x(a):
    """Elementary rotation about x by angle ``a`` [rad] (3x3 CasADi expression)."""
    c, s = ca.cos(a), ca.sin(a)
    return ca.vertcat(ca.horzcat(1, 0, 0), ca.horzcat(0, c, -s), ca.horzcat(0, s, c))


def rot_y(a):
    """Elementary rotation about y by angle ``a`` [rad]."""
    c, s = ca.cos(a), ca.sin(a)
    return ca.vertcat(ca.horzcat(c, 0, s), ca.horzcat(0, 1, 0), ca.horzcat(-s, 0, c))


def rot_z(a):
    """Elementary rotation about z by angle ``a`` [rad]."""
    c, s = ca.cos(a), ca.sin(a)
    return ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1))


def rotation_matrix(q, sequence: str = "zxy"):
    """Wing-to-body rotation ``R`` (body = R @ wing) for ``q = (phi, theta, psi)``.

    ``"zxy"``: R = Rz(phi) Rx(theta) Ry(psi) (paper, Section II.A); ``"zyx"``: Rz(phi) Ry(psi) Rx(theta).
    """
    phi, theta, psi = q[0], q[1], q[2]
    if sequence == "zxy":
        return rot_z(phi) @ rot_x(theta) @ rot_y(psi)
    if sequence == "zyx":
        return rot_z(phi) @ rot_y(psi) @ rot_x(theta)
    raise ValueError(f"unknown Euler sequence {sequence!r}; use 'zxy' or 'zyx'")


def euler_axes(q, sequence: str = "zxy"):
    """Matrix ``J`` (3x3) whose columns are the Euler axes of phi, theta, psi in the wing frame.

    The wing angular velocity in the wing frame is ``omega = J @ dq`` (for ``"zxy"``:
    w_x = theta' cos psi - phi' cos theta sin psi, w_y = psi' + phi' sin theta,
    w_z = theta' sin psi + phi' cos theta cos psi). Singular only at cos(theta) = 0.
    """
    theta, psi = q[1], q[2]
    ex, ey, ez = ca.DM([1, 0, 0]), ca.DM([0, 1, 0]), ca.DM([0, 0, 1])
    if sequence == "zxy":
        a_phi = (rot_x(theta) @ rot_y(psi)).T @ ez
        a_theta = rot_y(psi).T @ ex
        a_psi = ey
    elif sequence == "zyx":
        a_phi = (rot_y(psi) @ rot_x(theta)).T @ ez
        a_psi = rot_x(theta).T @ ey
        a_theta = ex
    else:
        raise ValueError(f"unknown Euler sequence {sequence!r}; use 'zxy' or 'zyx'")
    return ca.horzcat(a_phi, a_theta, a_psi)


def vertical_in_wing(q, sequence: str = "zxy"):
    """Body Z (up) expressed in the wing frame, ``R^T e_Z`` (3-vector)."""
    return rotation_matrix(q, sequence).T @ ca.DM([0, 0, 1])
