"""Tests of the pure control math: tasks (11)-(16), IK (17)-(19), PD (20)-(23),
and the limit-force law (V-C)."""

from __future__ import annotations

import numpy as np
import pytest

from drake_tactile.control.height_wall import height_wall_force, height_wall_torque
from drake_tactile.control.ik import solve_ik
from drake_tactile.control.joint_limit_wall import joint_limit_wall_torque
from drake_tactile.control.joint_pd import (
    cartesian_compliant_stiffness,
    compliance_projector,
    compliant_stiffness,
    contact_compliance_direction,
    pd_torque,
)
from drake_tactile.control.limit_force import (
    LimitForceConfig,
    limit_force_pull,
    limit_force_torque,
    limit_force_update,
)
from drake_tactile.control.tasks import (
    BASIS_SINGULAR_DIRECTION,
    Task,
    blend_normal,
    contact_velocity_task,
    force_gate,
    height_limit_task,
    height_limited_direction,
    height_limited_normal,
    joint_limit_task,
    measured_contact_normal,
    pointing_task,
    posture_task,
    projected_reference,
    tangent_basis,
    tangent_position_task,
    tangent_projector,
    tangent_stiffness,
)


def random_units(rng, m):
    v = rng.normal(size=(m, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


# ---------------------------------------------------------------------------
# A planar 3R arm in the world xy-plane (tip position, Jacobian)

LINKS = np.array([0.5, 0.4, 0.3])


def arm_position(q):
    angles = np.cumsum(q)
    return np.array([LINKS @ np.cos(angles), LINKS @ np.sin(angles), 0.0])


def arm_jacobian(q):
    angles = np.cumsum(q)
    J = np.zeros((3, 3))
    for j in range(3):
        J[0, j] = -(LINKS[j:] @ np.sin(angles[j:]))
        J[1, j] = LINKS[j:] @ np.cos(angles[j:])
    return J


def numeric_jacobian(f, q, h=1e-6):
    cols = [(f(q + h * e) - f(q - h * e)) / (2 * h) for e in np.eye(q.size)]
    return np.column_stack(cols)


def test_arm_jacobian_matches_finite_differences():
    q = np.array([0.3, -0.7, 1.1])
    np.testing.assert_allclose(
        arm_jacobian(q), numeric_jacobian(arm_position, q), atol=1e-8
    )


# ---------------------------------------------------------------------------
# Tangent basis, projector, stiffness, reference


def test_tangent_basis_orthonormal_right_handed():
    rng = np.random.default_rng(0)
    normals = np.vstack(
        [
            random_units(rng, 500),
            np.eye(3),
            -np.eye(3),
            BASIS_SINGULAR_DIRECTION,
            BASIS_SINGULAR_DIRECTION + 1e-7,
            -BASIS_SINGULAR_DIRECTION,
        ]
    )
    for n in normals:
        V = tangent_basis(3.7 * n)  # scale must not matter
        np.testing.assert_allclose(V.T @ V, np.eye(3), atol=1e-12)
        assert np.linalg.det(V) == pytest.approx(1.0, abs=1e-12)
        np.testing.assert_allclose(V[:, 0], n / np.linalg.norm(n), atol=1e-12)
        np.testing.assert_allclose(np.cross(V[:, 0], V[:, 1]), V[:, 2], atol=1e-12)


def test_tangent_basis_is_deterministic_and_continuous_away_from_singularity():
    rng = np.random.default_rng(1)
    for n in random_units(rng, 200):
        if n @ BASIS_SINGULAR_DIRECTION > 0.99:
            continue
        V = tangent_basis(n)
        # A function of the direction alone: the normal's length is ignored.
        np.testing.assert_allclose(tangent_basis(3.7 * n), V, rtol=0, atol=1e-14)
        np.testing.assert_allclose(tangent_basis(0.01 * n), V, rtol=0, atol=1e-14)
        dn = 1e-6 * rng.normal(size=3)
        assert np.abs(tangent_basis(n + dn) - V).max() < 1e-4
    # Including the axis directions (box faces), the continuous region.
    for n in np.vstack([np.eye(3), -np.eye(3)]):
        assert np.abs(tangent_basis(n + 1e-7) - tangent_basis(n)).max() < 1e-5


def test_tangent_basis_rejects_zero_normal():
    with pytest.raises(ValueError):
        tangent_basis(np.zeros(3))


def test_tangent_projector_idempotent_symmetric_and_kills_n():
    rng = np.random.default_rng(2)
    for n in random_units(rng, 50):
        P = tangent_projector(2.0 * n)
        np.testing.assert_allclose(P @ P, P, atol=1e-12)
        np.testing.assert_allclose(P, P.T, atol=0)
        np.testing.assert_allclose(P @ n, 0.0, atol=1e-12)
        assert np.trace(P) == pytest.approx(2.0)


def test_tangent_stiffness_eigen_structure_matches_eq_12_to_14():
    rng = np.random.default_rng(3)
    k = 250.0
    for n in random_units(rng, 50):
        K = tangent_stiffness(n, k)
        w, U = np.linalg.eigh(K)
        np.testing.assert_allclose(w, [0.0, k, k], atol=1e-9)
        assert abs(U[:, 0] @ n) == pytest.approx(1.0, abs=1e-9)
        V = tangent_basis(n)
        np.testing.assert_allclose(K, V @ np.diag([0.0, k, k]) @ V.T, atol=1e-9)


def test_projected_reference_on_tangent_plane_and_clipped():
    rng = np.random.default_rng(4)
    x = rng.normal(size=3)
    for n in random_units(rng, 50):
        d = rng.normal(size=3)
        x_ref = projected_reference(x, n, d)
        assert (x_ref - x) @ n == pytest.approx(0.0, abs=1e-12)
        np.testing.assert_allclose(x_ref - x, d - (d @ n) * n, atol=1e-12)
        x_ref = projected_reference(x, n, 10.0 * d, max_step=0.01)
        step = x_ref - x
        assert np.linalg.norm(step) == pytest.approx(0.01)
        assert step @ n == pytest.approx(0.0, abs=1e-12)
        # Direction of the projected step kept.
        proj = d - (d @ n) * n
        assert step @ proj / (np.linalg.norm(proj) * 0.01) == pytest.approx(1.0)
    # A short step is not lengthened.
    n = np.array([0.0, 0.0, 1.0])
    x_ref = projected_reference(x, n, [0.001, 0.0, 0.5], max_step=0.01)
    np.testing.assert_allclose(x_ref - x, [0.001, 0.0, 0.0], atol=1e-15)


def test_force_gate():
    assert force_gate(-1.0, 1.5) == 0.0
    assert force_gate(0.75, 1.5) == pytest.approx(0.5)
    assert force_gate(9.0, 1.5) == 1.0


# ---------------------------------------------------------------------------
# Task Jacobians against finite differences


def test_contact_task_jacobian_matches_finite_differences():
    n = np.array([0.6, 0.8, 0.0])  # held fixed over the step
    q = np.array([0.2, 0.9, -0.4])
    task = contact_velocity_task(
        arm_position(q), arm_jacobian(q), n, push_speed=0.02, weight=3.0
    )
    fd = numeric_jacobian(lambda qq: np.array([-(n @ arm_position(qq))]), q)
    np.testing.assert_allclose(task.jacobian, fd, atol=1e-8)
    assert task.value[0] == pytest.approx(-(n @ arm_position(q)))
    assert task.position_ref is None
    np.testing.assert_allclose(task.velocity_ref, [0.02])
    np.testing.assert_allclose(task.damping, [[3.0]])


def rot_x(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rot_z(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def zyx_rotation(q):
    return rot_z(q[0]) @ rot_y(q[1]) @ rot_x(q[2])


def zyx_angular_jacobian(q):
    """World angular velocity of R = Rz(q0) Ry(q1) Rx(q2) per joint rate."""
    ez, ey, ex = np.eye(3)[2], np.eye(3)[1], np.eye(3)[0]
    return np.column_stack([ez, rot_z(q[0]) @ ey, rot_z(q[0]) @ rot_y(q[1]) @ ex])


def test_pointing_task_jacobian_matches_finite_differences():
    tool_axis = np.array([1.0, 0.0, 0.0])  # PR2 palm x axis
    q = np.array([0.4, 1.2, -0.3])
    task = pointing_task(
        zyx_rotation(q), zyx_angular_jacobian(q), tool_axis, [0, 0, -1], 5.0, 0.5
    )
    fd = numeric_jacobian(lambda qq: zyx_rotation(qq) @ tool_axis, q)
    np.testing.assert_allclose(task.jacobian, fd, atol=1e-8)
    np.testing.assert_allclose(task.value, zyx_rotation(q) @ tool_axis)
    np.testing.assert_allclose(task.position_ref, [0, 0, -1])


def test_pointing_task_ik_step_reduces_tilt():
    tool_axis = np.array([1.0, 0.0, 0.0])
    target = np.array([0.0, 0.0, -1.0])
    q = np.array([0.4, 1.2, -0.3])  # pitch 1.2 rad: x axis tilted from down
    for _ in range(20):
        task = pointing_task(
            zyx_rotation(q), zyx_angular_jacobian(q), tool_axis, target, 1.0, 1.0
        )
        q, _ = solve_ik([task, posture_task(q, q, 1e-3, 1e-3)], q)
    assert zyx_rotation(q) @ tool_axis @ target == pytest.approx(1.0, abs=1e-6)


def test_joint_limit_task_inert_inside_and_pushing_near_limits():
    lower = np.array([-1.0, -2.0, -np.inf, 0.0])
    upper = np.array([1.0, 2.0, np.inf, 0.31])
    margin = np.array([0.1, 0.1, 0.1, 0.02])
    inside = np.array([0.0, 1.5, 7.0, 0.1])
    task = joint_limit_task(inside, lower, upper, margin, weight=10.0)
    assert task.dim == 3  # continuous joint 2 ignored
    np.testing.assert_array_equal(task.jacobian[:, 2], 0.0)
    np.testing.assert_array_equal(task.stiffness, 0.0)
    np.testing.assert_allclose(task.position_ref - task.value, 0.0)

    near = np.array([0.95, -1.95, 7.0, 0.30])  # in the margin bands
    task = joint_limit_task(near, lower, upper, margin, weight=10.0)
    residual = task.position_ref - task.value
    assert residual[0] < 0 and residual[1] > 0 and residual[2] < 0
    np.testing.assert_allclose(np.diag(task.stiffness), 10.0 * 0.25, rtol=1e-12)
    # Beyond the hard limit the weight keeps growing.
    beyond = joint_limit_task(np.array([1.05, 0, 0, 0.1]), lower, upper, margin, 10.0)
    assert beyond.stiffness[0, 0] > 10.0

    # In the IK, q* moves back inside relative to q0 (posture alone: stays).
    q0 = near
    posture = posture_task(q0, q0, 1e-2, 1e-2)
    q_star, _ = solve_ik([posture, task], q0)
    assert q_star[0] < q0[0] and q_star[1] > q0[1] and q_star[3] < q0[3]
    assert q_star[2] == pytest.approx(q0[2])


def test_joint_limit_task_continuous_at_band_edge():
    lower, upper, margin = np.array([-1.0]), np.array([1.0]), 0.1
    edge = 0.9
    a = joint_limit_task([edge - 1e-9], lower, upper, margin, 10.0)
    b = joint_limit_task([edge + 1e-9], lower, upper, margin, 10.0)
    assert abs(a.stiffness[0, 0] - b.stiffness[0, 0]) < 1e-12
    assert abs((a.position_ref - a.value)[0] - (b.position_ref - b.value)[0]) < 1e-8


# ---------------------------------------------------------------------------
# IK (17)-(19)


def psd_sqrt(K):
    w, U = np.linalg.eigh(K)
    return U @ np.diag(np.sqrt(np.clip(w, 0.0, None))) @ U.T


def random_task(rng, nq, d, with_position=True, with_velocity=True):
    J = rng.normal(size=(d, nq))
    L = rng.normal(size=(d, d))
    M = rng.normal(size=(d, d))
    return Task(
        jacobian=J,
        value=rng.normal(size=d),
        position_ref=rng.normal(size=d) if with_position else None,
        velocity_ref=rng.normal(size=d) if with_velocity else None,
        stiffness=L @ L.T,
        damping=M @ M.T,
    )


def lstsq_reference(tasks, q0):
    """Independent solution of (17): stack sqrt(K)-weighted rows."""
    rows_p, rhs_p, rows_d, rhs_d = [], [], [], []
    for t in tasks:
        if t.position_ref is not None:
            S = psd_sqrt(t.stiffness)
            # phi(q) ~ value + J (q - q0): residual J q - (y_ref - value + J q0)
            rows_p.append(S @ t.jacobian)
            rhs_p.append(S @ (t.position_ref - t.value + t.jacobian @ q0))
        S = psd_sqrt(t.damping)
        ydot = t.velocity_ref if t.velocity_ref is not None else np.zeros(t.dim)
        rows_d.append(S @ t.jacobian)
        rhs_d.append(S @ ydot)
    q = np.linalg.lstsq(np.vstack(rows_p), np.concatenate(rhs_p), rcond=None)[0]
    qd = np.linalg.lstsq(np.vstack(rows_d), np.concatenate(rhs_d), rcond=None)[0]
    return q, qd


def test_solve_ik_matches_weighted_least_squares():
    rng = np.random.default_rng(5)
    for trial in range(30):
        nq = int(rng.integers(2, 9))
        q0 = rng.normal(size=nq)
        tasks = [
            random_task(
                rng,
                nq,
                int(rng.integers(1, 4)),
                with_position=bool(k % 2),
                with_velocity=bool(k % 3),
            )
            for k in range(int(rng.integers(1, 5)))
        ]
        tasks.append(
            posture_task(
                q0,
                rng.normal(size=nq),
                rng.uniform(0.1, 1, nq),
                rng.uniform(0.1, 1, nq),
            )
        )
        q_star, qdot_star = solve_ik(tasks, q0)
        q_ref, qd_ref = lstsq_reference(tasks, q0)
        np.testing.assert_allclose(q_star, q_ref, rtol=1e-7, atol=1e-9, err_msg=trial)
        np.testing.assert_allclose(qdot_star, qd_ref, rtol=1e-7, atol=1e-9)


def test_solve_ik_realises_task_velocity_with_tiny_posture():
    q0 = np.array([0.2, 0.9, -0.4])
    J = arm_jacobian(q0)
    # Full-rank 3-D velocity task (the planar arm is rank 2 in xyz; use x, y
    # and the last joint angle sum as the third coordinate).
    J3 = np.vstack([J[:2], np.ones(3)])
    ydot = np.array([0.05, -0.02, 0.3])
    task = Task(J3, np.zeros(3), None, ydot, np.zeros((3, 3)), np.eye(3))
    posture = posture_task(q0, q0, 1e-3, 1e-9)
    _, qdot_star = solve_ik([task, posture], q0)
    np.testing.assert_allclose(J3 @ qdot_star, ydot, atol=1e-7)


def test_exploration_tasks_move_tangentially_and_push_along_normal():
    q0 = np.array([0.2, 0.9, -0.4])
    x, J = arm_position(q0), arm_jacobian(q0)
    Jp = J[:2]  # planar arm: work in the xy-plane, 2-D tasks and a 2-D normal
    n = np.array([0.6, 0.8, 0.0])
    d = np.array([0.3, 0.1, 0.0])
    x_ref = projected_reference(x, n, d, max_step=0.01)
    tangent = tangent_position_task(x, J, n, x_ref, k_p=300.0, k_d=100.0)
    contact = contact_velocity_task(x, J, n, push_speed=0.02, weight=1.0)
    posture = posture_task(q0, q0, 1e-6, 1e-6)
    q_star, qdot_star = solve_ik([tangent, contact, posture], q0)
    t = np.array([-0.8, 0.6, 0.0])
    # Linearised tangential displacement reaches the reference.
    assert t[:2] @ (Jp @ (q_star - q0)) == pytest.approx(t @ (x_ref - x), rel=1e-4)
    # Velocity: push toward the object along -n, no tangential velocity.
    assert -(n[:2] @ (Jp @ qdot_star)) == pytest.approx(0.02, rel=1e-4)
    assert t[:2] @ (Jp @ qdot_star) == pytest.approx(0.0, abs=1e-6)


def test_normal_hold_keeps_the_tip_on_its_normal_coordinate_in_the_position_solve():
    # A planar 3-joint arm: tangent position, orientation (the joint-angle
    # sum, like the PR2's pointing task) and the normal make three rows.
    # Left free, the normal takes whatever the orientation pull and the weak
    # posture leave; held, the position system is square and q* solves it.
    q0 = np.array([0.2, 0.9, -0.4])
    x, J = arm_position(q0), arm_jacobian(q0)
    n = np.array([0.6, 0.8, 0.0])
    t = np.array([-0.8, 0.6, 0.0])
    turn = 0.2  # the orientation task's pull [rad]
    orientation = Task(np.ones((1, 3)), [0.0], [turn], None, [[0.05]], [[0.0]])
    tangent = tangent_position_task(x, J, n, x, k_p=1.0, k_d=1.0)
    posture = posture_task(q0, q0, 1e-6, 1e-6)

    def normal_offset(hold_weight):
        contact = contact_velocity_task(x, J, n, 0.02, 1.0, hold_weight=hold_weight)
        q_star, _ = solve_ik([tangent, contact, orientation, posture], q0)
        return q_star - q0, contact

    free, contact = normal_offset(0.0)
    assert contact.position_ref is None
    assert abs(n @ (J @ free)) > 0.01  # the pull leaks into the normal
    held, contact = normal_offset(1.0)
    np.testing.assert_allclose(contact.position_ref, contact.value)
    np.testing.assert_allclose(contact.stiffness, [[1.0]])
    rows = np.vstack([t @ J, n @ J, np.ones(3)])
    np.testing.assert_allclose(held, np.linalg.solve(rows, [0, 0, turn]), rtol=1e-3)
    with pytest.raises(ValueError, match="hold_weight"):
        contact_velocity_task(x, J, n, 0.02, 1.0, hold_weight=-1.0)


def test_solve_ik_raises_without_posture_task():
    q0 = np.zeros(3)
    J = arm_jacobian(np.array([0.2, 0.9, -0.4]))
    n = np.array([0.6, 0.8, 0.0])
    tasks = [tangent_position_task(np.zeros(3), J, n, np.ones(3), 300.0, 100.0)]
    with pytest.raises(ValueError, match="posture"):
        solve_ik(tasks, q0)
    with pytest.raises(ValueError, match="columns"):
        solve_ik([posture_task(np.zeros(2), np.zeros(2), 1.0, 1.0)], q0)


# ---------------------------------------------------------------------------
# Joint PD (20)-(23)


def test_compliance_projector_properties():
    rng = np.random.default_rng(6)
    p = rng.normal(size=6)
    P1 = compliance_projector(p, 1.0)
    np.testing.assert_allclose(P1 @ P1, P1, atol=1e-12)
    np.testing.assert_allclose(P1, P1.T, atol=0)
    for gamma in (0.0, 0.3, 1.0):
        P = compliance_projector(p, gamma)
        np.testing.assert_allclose(P @ p, (1.0 - gamma) * p, atol=1e-12)
        w = rng.normal(size=6)
        w -= (w @ p) / (p @ p) * p
        np.testing.assert_allclose(P @ w, w, atol=1e-12)
    np.testing.assert_array_equal(compliance_projector(np.zeros(4), 1.0), np.eye(4))
    with pytest.raises(ValueError):
        compliance_projector(p, 1.5)


def test_compliant_stiffness_vector_and_matrix_agree():
    rng = np.random.default_rng(7)
    p = rng.normal(size=5)
    k = rng.uniform(10, 100, size=5)
    K_vec = compliant_stiffness(k, p, 0.7)
    K_mat = compliant_stiffness(np.diag(k), p, 0.7)
    np.testing.assert_allclose(K_vec, K_mat, atol=1e-12)
    P = compliance_projector(p, 0.7)
    np.testing.assert_allclose(K_vec, P @ np.diag(k) @ P, atol=1e-12)
    # gamma = 1: no stiffness along p.
    np.testing.assert_allclose(compliant_stiffness(k, p, 1.0) @ p, 0.0, atol=1e-10)


def _pr2_like(seed):
    rng = np.random.default_rng(seed)
    kp = np.array([150.0, 150.0, 60.0, 60.0, 20.0, 20.0, 6.0])
    J = rng.normal(size=(3, 7))
    n = rng.normal(size=3)
    return kp, J, n / np.linalg.norm(n)


@pytest.mark.parametrize("gamma", [0.3, 0.8])
def test_cartesian_compliance_gives_the_blended_tip_stiffness(gamma):
    """Closed form: the tip stiffness (J Kp_hat^-1 J^T)^-1 of the result is
    (1 - gamma) K_x + gamma P_t K_x P_t, for a redundant arm."""
    kp, J, n = _pr2_like(1)
    K_hat = cartesian_compliant_stiffness(kp, J, n, gamma)
    np.testing.assert_allclose(K_hat, K_hat.T, atol=1e-10)
    assert np.linalg.eigvalsh(K_hat).min() > 0.0
    K_x = np.linalg.inv(J @ np.diag(1.0 / kp) @ J.T)
    P_t = np.eye(3) - np.outer(n, n)
    expected = (1.0 - gamma) * K_x + gamma * P_t @ K_x @ P_t
    tip = np.linalg.inv(J @ np.linalg.inv(K_hat) @ J.T)
    np.testing.assert_allclose(tip, expected, rtol=1e-9, atol=1e-9)
    # The same from a matrix Kp.
    np.testing.assert_allclose(
        cartesian_compliant_stiffness(np.diag(kp), J, n, gamma), K_hat, atol=1e-10
    )
    # A scalar Kp is k I.
    np.testing.assert_allclose(
        cartesian_compliant_stiffness(40.0, J, n, gamma),
        cartesian_compliant_stiffness(np.full(7, 40.0), J, n, gamma),
        atol=1e-10,
    )


def test_cartesian_compliance_at_gamma_one():
    kp, J, n = _pr2_like(2)
    K_hat = cartesian_compliant_stiffness(kp, J, n, 1.0)
    assert np.linalg.eigvalsh(K_hat).min() > -1e-9  # positive semi-definite
    # A normal tip displacement made the cheapest way for Kp (the
    # Kp-weighted pseudo-inverse) costs no torque at all ...
    Kp_inv = np.diag(1.0 / kp)
    J_sharp = Kp_inv @ J.T @ np.linalg.inv(J @ Kp_inv @ J.T)
    np.testing.assert_allclose(K_hat @ (J_sharp @ n), 0.0, atol=1e-9)
    # ... while the paper's P Kp P leaves a tangential force for it when
    # K_x is anisotropic (here, as on the PR2).
    paper = compliant_stiffness(kp, contact_compliance_direction(J, n), 1.0)
    force = np.linalg.pinv(J.T) @ (paper @ (J_sharp @ n))
    assert np.linalg.norm(force - (force @ n) * n) > 1.0
    # Null-space motion keeps the full joint stiffness.
    null = np.linalg.svd(J)[2][3:].T
    np.testing.assert_allclose(K_hat @ null, np.diag(kp) @ null, atol=1e-9)


def test_cartesian_compliance_degenerate_inputs():
    kp, J, n = _pr2_like(3)
    np.testing.assert_array_equal(
        cartesian_compliant_stiffness(kp, J, n, 0.0), np.diag(kp)
    )
    np.testing.assert_array_equal(
        cartesian_compliant_stiffness(kp, J, np.zeros(3), 1.0), np.diag(kp)
    )
    with pytest.raises(ValueError, match="gamma"):
        cartesian_compliant_stiffness(kp, J, n, 1.2)


def test_contact_compliance_direction():
    J = np.arange(12.0).reshape(3, 4)
    n = np.array([0.0, 1.0, 0.0])
    np.testing.assert_allclose(contact_compliance_direction(J, n), J[1])


def test_pd_torque_by_hand():
    # p = (1, 0), gamma = 0.5 -> P = diag(0.5, 1); Kp_base = diag(100, 200)
    # -> Kp_hat = diag(25, 200).
    kp_hat = compliant_stiffness([100.0, 200.0], np.array([2.0, 0.0]), 0.5)
    np.testing.assert_allclose(kp_hat, np.diag([25.0, 200.0]))
    u = pd_torque(
        q_star=[1.0, 2.0],
        q=[0.5, 2.1],
        qdot_star=[0.1, 0.0],
        qdot=[0.0, 0.2],
        kp_hat=kp_hat,
        kd=[10.0, 5.0],
        u_f=[0.3, -0.4],
    )
    # 25*0.5 + 10*0.1 + 0.3 = 13.8 ; 200*(-0.1) + 5*(-0.2) - 0.4 = -21.4
    np.testing.assert_allclose(u, [13.8, -21.4])
    u = pd_torque(
        [1.0, 2.0], [0.5, 2.1], [0.1, 0.0], [0.0, 0.2], kp_hat, np.diag([10.0, 5.0])
    )
    np.testing.assert_allclose(u, [13.5, -21.0])


def test_pd_compliance_removes_stiffness_toward_object():
    # With gamma = 1, the stiffness torque has no component along p = J^T n
    # (the joint-space direction of the normal force).
    q = np.array([0.2, 0.9, -0.4])
    J = arm_jacobian(q)
    n = np.array([0.6, 0.8, 0.0])
    p = contact_compliance_direction(J, n)
    kp_hat = compliant_stiffness([300.0, 300.0, 300.0], p, 1.0)
    u = pd_torque(q + 0.1, q, np.zeros(3), np.zeros(3), kp_hat, np.zeros(3))
    assert u @ p == pytest.approx(0.0, abs=1e-10)
    assert np.linalg.norm(u) > 1.0


# ---------------------------------------------------------------------------
# Limit-force law


CFG = LimitForceConfig()


def run_law(forces, dt=1e-3, e=0.0, cfg=CFG):
    out = []
    for f in forces:
        e = limit_force_update(e, f, dt, cfg)
        out.append(e)
    return np.array(out)


@pytest.mark.parametrize("smooth", [True, False])
def test_limit_force_state_zero_below_grows_above_decays_after(smooth):
    cfg = LimitForceConfig(smooth_release=smooth)
    below = run_law(np.linspace(0.0, 3.0, 500), cfg=cfg)
    np.testing.assert_array_equal(below, 0.0)
    above = run_law(np.full(100, 4.0), cfg=cfg)  # 1 N over for 0.1 s
    assert np.all(np.diff(above) > 0)
    assert above[-1] == pytest.approx(0.1)
    after = run_law(np.zeros(1000), e=above[-1], cfg=cfg)  # contact lost, 1 s
    assert np.all(np.diff(after) < 0)
    assert after[-1] < 0.1 * np.exp(-1.0 / cfg.decay_time) * 1.01
    assert after[-1] >= 0.0


def test_limit_force_state_bounded():
    e = run_law(np.full(10_000, 100.0))
    assert e.max() == CFG.max_state


def test_limit_force_exact_discretisation_matches_fine_euler():
    def euler(e, force, dt, cfg, steps=100_000):
        h = dt / steps
        for _ in range(steps):
            excess = force - cfg.force_limit
            if excess > 0:
                rate = excess
            elif cfg.smooth_release:
                rate = -min(-excess, e / cfg.decay_time)
            else:
                rate = -e / cfg.decay_time
            e = min(max(e + h * rate, 0.0), cfg.max_state)
        return e

    for smooth in (True, False):
        cfg = LimitForceConfig(smooth_release=smooth, max_state=1.0)
        for e0, force in [(0.05, 2.9), (0.05, 1.0), (0.3, 2.0), (0.02, 4.0)]:
            exact = limit_force_update(e0, force, 0.05, cfg)
            assert exact == pytest.approx(euler(e0, force, 0.05, cfg), rel=1e-4)


def test_limit_force_continuous_in_force_around_limit():
    J = arm_jacobian(np.array([0.2, 0.9, -0.4]))
    n = np.array([0.6, 0.8, 0.0])
    lim = CFG.force_limit
    for e0 in (0.0, 0.04):
        lo = limit_force_update(e0, lim - 1e-9, 1e-3, CFG)
        hi = limit_force_update(e0, lim + 1e-9, 1e-3, CFG)
        assert abs(hi - lo) < 1e-10
        u_lo = limit_force_torque(lo, J, n, CFG)
        u_hi = limit_force_torque(hi, J, n, CFG)
        assert np.abs(u_hi - u_lo).max() < 1e-8
    # The torque is a continuous (linear) function of e, zero at e = 0.
    np.testing.assert_array_equal(limit_force_torque(0.0, J, n, CFG), 0.0)


def test_limit_force_torque_opposes_the_push():
    q = np.array([0.2, 0.9, -0.4])
    J = arm_jacobian(q)
    n = np.array([0.6, 0.8, 0.0])  # outward contact normal
    u_f = limit_force_torque(0.04, J, n, CFG)
    push = J.T @ (-n)  # joint torque of a push toward the object
    assert u_f @ push < 0
    # It realises a Cartesian pull k_f e along +n at the tip.
    f = np.linalg.lstsq(J[:2].T, u_f, rcond=None)[0]
    np.testing.assert_allclose(f, limit_force_pull(0.04, CFG) * n[:2], atol=1e-12)
    assert limit_force_pull(0.04, CFG) == pytest.approx(2.0)


def test_limit_force_caps_force_in_a_closed_loop_toy():
    # A 0.5 kg tip on a spring-damper surface at x = 0, starting 1 cm above it.
    # The damping term Kd (v_ref - v) of (20) pushes with 5 N at rest; the
    # law must cap the contact force at 3 N (and stay 0 in free space).
    m, k_env, c_env, kd, v_ref, dt = 0.5, 2000.0, 20.0, 250.0, -0.02, 1e-3
    for smooth in (True, False):
        cfg = LimitForceConfig(smooth_release=smooth)
        x, v, e = 0.01, 0.0, 0.0
        forces, states = [], []
        for _ in range(3000):
            pen = max(-x, 0.0)
            force = max(k_env * pen - c_env * v, 0.0) if pen > 0.0 else 0.0
            e = limit_force_update(e, force, dt, cfg)
            v += dt * (kd * (v_ref - v) + force + limit_force_pull(e, cfg)) / m
            x += dt * v
            forces.append(force)
            states.append(e)
        forces = np.array(forces)
        touchdown = int(np.argmax(forces > 0))
        assert touchdown > 100  # free-space approach first ...
        np.testing.assert_array_equal(states[:touchdown], 0.0)  # ... with e = 0
        tail = forces[-1000:]
        assert np.median(tail) == pytest.approx(3.0, abs=0.01)
        assert tail.max() < 3.05 and tail.min() > 2.95
        assert forces.max() < 4.0  # without the law the force settles at 5 N


def test_height_limit_task_is_inert_above_and_pushes_up_below():
    rng = np.random.default_rng(5)
    J = rng.normal(size=(3, 7))
    above = height_limit_task([0.1, 0.2, 0.60], J, z_min=0.56, margin=0.01, weight=10)
    assert above.stiffness[0, 0] == 0.0
    assert above.position_ref[0] == pytest.approx(0.60)
    np.testing.assert_array_equal(above.jacobian, J[2:3])
    below = height_limit_task([0.1, 0.2, 0.565], J, z_min=0.56, margin=0.01, weight=10)
    # Half-way into the band: weight (v/m)^2 with v = 5 mm, m = 10 mm.
    assert below.stiffness[0, 0] == pytest.approx(10 * 0.25)
    assert below.position_ref[0] == pytest.approx(0.57)
    # Continuous at the band's edge: no switching.
    edge = height_limit_task([0, 0, 0.57 - 1e-9], J, z_min=0.56, margin=0.01, weight=10)
    assert edge.stiffness[0, 0] < 1e-12
    with pytest.raises(ValueError, match="margin"):
        height_limit_task([0, 0, 0], J, z_min=0.0, margin=0.0, weight=1)


def test_height_limit_task_upper_side_pulls_down_and_both_sides_compose():
    rng = np.random.default_rng(6)
    J = rng.normal(size=(3, 7))
    kw = dict(margin=0.01, weight=10)
    high = height_limit_task([0, 0, 0.605], J, None, z_max=0.61, **kw)
    # 5 mm past the upper safe edge 0.60: weight (v/m)^2, reference 0.60.
    assert high.stiffness[0, 0] == pytest.approx(10 * 0.25)
    assert high.position_ref[0] == pytest.approx(0.60)
    inside = height_limit_task([0, 0, 0.58], J, 0.56, z_max=0.61, **kw)
    assert inside.stiffness[0, 0] == 0.0
    assert inside.position_ref[0] == pytest.approx(0.58)
    low = height_limit_task([0, 0, 0.565], J, 0.56, z_max=0.61, **kw)
    assert low.position_ref[0] == pytest.approx(0.57)
    assert low.stiffness[0, 0] == pytest.approx(10 * 0.25)
    with pytest.raises(ValueError, match="no band"):
        height_limit_task([0, 0, 0.58], J, 0.58, z_max=0.59, **kw)
    with pytest.raises(ValueError, match="z_min, z_max"):
        height_limit_task([0, 0, 0.58], J, None, **kw)


def test_limit_force_integral_pull_capped_at_the_measured_force():
    cfg = LimitForceConfig(gain=50.0, proportional_gain=10.0, cap_at_force=True)
    plain = LimitForceConfig(gain=50.0, proportional_gain=10.0)
    for e in (0.0, 0.01, 0.04, 0.2):
        for force in (0.0, 0.3, 1.0, 2.5, 3.0, 4.0, 12.0):
            expected = min(50.0 * e, force) + 10.0 * max(force - 3.0, 0.0)
            assert limit_force_pull(e, cfg, force) == pytest.approx(expected)
        # Off the object the stored state pulls nothing; without the cap k_f e.
        assert limit_force_pull(e, cfg, 0.0) == 0.0
        assert limit_force_pull(e, plain, 0.0) == pytest.approx(50.0 * e)
    # In steady contact (k_f e = F_push - F_lim < F) the cap changes nothing.
    assert limit_force_pull(0.04, cfg, 3.0) == limit_force_pull(0.04, plain, 3.0)
    # Continuous in F: no jump at lift-off.
    for f0 in (0.0, 2.0, 3.0):
        lo = limit_force_pull(0.04, cfg, f0 - 1e-9 if f0 else 0.0)
        hi = limit_force_pull(0.04, cfg, f0 + 1e-9)
        assert abs(hi - lo) < 1e-6


def test_limit_force_cap_lets_the_push_return_at_once_after_lift_off():
    """The closed-loop toy of the test above, settled at 3 N, then the
    surface drops 3 mm (the tip slides off an edge): without the cap the
    stored 2 N of pull holds the tip back as it decays (tau 0.2 s); with it
    the push brings the tip back sooner; both settle at 3 N again."""
    m, k_env, c_env, kd, v_ref, dt = 0.5, 2000.0, 20.0, 250.0, -0.02, 1e-3
    back = {}
    for cap in (False, True):
        cfg = LimitForceConfig(cap_at_force=cap)
        x, v, e, surface = 0.01, 0.0, 0.0, 0.0
        forces, pulls = [], []
        for k in range(5000):
            if k == 3000:
                surface = -0.003
            pen = max(surface - x, 0.0)
            force = max(k_env * pen - c_env * v, 0.0) if pen > 0.0 else 0.0
            e = limit_force_update(e, force, dt, cfg)
            pull = limit_force_pull(e, cfg, force)
            v += dt * (kd * (v_ref - v) + force + pull) / m
            x += dt * v
            forces.append(force)
            pulls.append(pull)
        forces, pulls = np.array(forces), np.array(pulls)
        assert np.median(forces[2000:3000]) == pytest.approx(3.0, abs=0.01)
        assert np.median(forces[-500:]) == pytest.approx(3.0, abs=0.01)
        first = 3000 + int(np.argmax(forces[3000:] > 1.0))
        back[cap] = (first - 3000) * dt
        flight = pulls[3000:first][forces[3000:first] == 0.0]
        if cap:
            np.testing.assert_array_equal(flight, 0.0)
        else:
            assert flight.max() > 1.0
    # Measured: 0.138 s without the cap, 0.102 s with it.
    assert back[True] < 0.85 * back[False]


def test_limit_force_proportional_part_acts_only_above_the_limit():
    cfg = LimitForceConfig(force_limit=3.0, gain=50.0, proportional_gain=10.0)
    J = np.eye(3)
    n_c = np.array([0.0, 0.0, 1.0])
    # Below or at the limit with e = 0: no pull at all (free motion unchanged).
    for force in (0.0, 2.0, 3.0):
        np.testing.assert_array_equal(
            limit_force_torque(0.0, J, n_c, cfg, force), np.zeros(3)
        )
    # Above: k_p (F - F_lim) + k_f e along +n_c (out of the object).
    u = limit_force_torque(0.01, J, n_c, cfg, 4.0)
    np.testing.assert_allclose(u, [0.0, 0.0, 50 * 0.01 + 10 * 1.0])
    assert limit_force_pull(0.0, cfg, 3.0 + 1e-9) == pytest.approx(1e-8)
    with pytest.raises(ValueError, match="proportional_gain"):
        LimitForceConfig(proportional_gain=-1.0)


def test_height_wall_force_closed_form_and_continuity():
    kw = dict(z_min=0.575, z_max=0.80, stiffness=2000.0, damping=50.0, margin=0.01)
    # Inside the band: no force whatever the speed.
    assert height_wall_force(0.60, -1.0, **kw) == 0.0
    assert height_wall_force(0.575, -1.0, **kw) == 0.0
    # 2 mm below the floor, at rest: k v, up.
    assert height_wall_force(0.573, 0.0, **kw) == pytest.approx(4.0)
    # Moving down at 0.1 m/s, 2 mm deep: damping ramped in by v / margin.
    assert height_wall_force(0.573, -0.1, **kw) == pytest.approx(4.0 + 50 * 0.2 * 0.1)
    # Deeper than the margin: the full damping.
    assert height_wall_force(0.56, -0.1, **kw) == pytest.approx(30.0 + 5.0)
    # Leaving fast: the wall never pulls the tip into itself.
    assert height_wall_force(0.573, 10.0, **kw) == 0.0
    # The ceiling pushes down, mirrored.
    assert height_wall_force(0.802, 0.1, **kw) == pytest.approx(-(4.0 + 50 * 0.2 * 0.1))
    # Continuous at the wall's face, at any speed.
    for speed in (-1.0, 0.0, 1.0):
        assert abs(height_wall_force(0.575 - 1e-9, speed, **kw)) < 1e-5
    # Either side may be absent.
    assert height_wall_force(0.0, 0.0, **{**kw, "z_min": None}) == 0.0
    with pytest.raises(ValueError, match="margin"):
        height_wall_force(0.5, 0.0, **{**kw, "margin": 0.0})


def test_joint_limit_wall_torque_closed_form_and_continuity():
    lower = np.array([-2.094, -0.5, -np.inf])
    upper = np.array([0.0, 1.4, np.inf])
    kw = dict(band=0.1, stiffness=20.0, damping=2.0)
    # Outside the bands, or on a joint without limits: nothing.
    q = np.array([-1.0, 0.3, 100.0])
    np.testing.assert_array_equal(
        joint_limit_wall_torque(q, [5.0, -5.0, 5.0], lower, upper, **kw), 0.0
    )
    # 9 cm into the upper band at 2.4 rad/s toward the limit: k v + d (v/b) qdot.
    tau = joint_limit_wall_torque([-0.01, 0.3, 0.0], [2.4, 0, 0], lower, upper, **kw)
    np.testing.assert_allclose(tau, [-(20 * 0.09 + 2 * 0.9 * 2.4), 0.0, 0.0])
    # Past the hard limit: the full damping; the lower side mirrored.
    tau = joint_limit_wall_torque(
        [0.02, -0.45, 0.0], [0.0, -1.0, 0], lower, upper, **kw
    )
    np.testing.assert_allclose(tau, [-20 * 0.12, 20 * 0.05 + 2 * 0.5 * 1.0, 0.0])
    # Leaving fast: it never pushes a joint toward its limit.
    tau = joint_limit_wall_torque(
        [-0.01, -0.45, 0.0], [-50.0, 50.0, 0], lower, upper, **kw
    )
    np.testing.assert_array_equal(tau, 0.0)
    # Continuous at the band's edge, at any speed.
    for speed in (-3.0, 0.0, 3.0):
        edge = joint_limit_wall_torque(
            [-0.1 + 1e-9, 0.3, 0.0], [speed, 0, 0], lower, upper, **kw
        )
        assert np.abs(edge).max() < 1e-6
    with pytest.raises(ValueError, match="band"):
        joint_limit_wall_torque(
            q, q, lower, upper, band=0.0, stiffness=1.0, damping=1.0
        )


def test_height_wall_torque_is_the_vertical_force_through_the_jacobian():
    rng = np.random.default_rng(8)
    J = rng.normal(size=(3, 7))
    f = np.array([0.0, 0.0, 3.5])
    np.testing.assert_allclose(height_wall_torque(3.5, J), J.T @ f, rtol=1e-14)


def test_measured_contact_normal_in_contact_and_after_lift_off():
    x = np.array([0.4, -0.2, 0.6])
    kw = dict(threshold=1.0, tip_radius=0.03)
    f = np.array([-3.0, 0.0, 4.0])  # 5 N, outward and up
    m, p_c = measured_contact_normal(x, f, None, **kw)
    np.testing.assert_allclose(m, [-0.6, 0.0, 0.8])
    np.testing.assert_allclose(p_c, x - 0.03 * m)
    # Lift-off with the tip where it was: the same normal (no jump) ...
    m0, kept = measured_contact_normal(x, [0.0, 0.0, 0.5], p_c, **kw)
    np.testing.assert_allclose(m0, m, atol=1e-15)
    assert kept is p_c
    # ... and then from the kept point to the tip: the push -n heads back.
    x_off = x + np.array([0.05, 0.0, -0.02])
    m1, _ = measured_contact_normal(x_off, np.zeros(3), p_c, **kw)
    np.testing.assert_allclose(m1, (x_off - p_c) / np.linalg.norm(x_off - p_c))
    assert (-m1) @ (p_c - x_off) > 0.999 * np.linalg.norm(p_c - x_off)
    # Nothing measured before the first contact.
    assert measured_contact_normal(x, np.zeros(3), None, **kw) == (None, None)


def test_measured_contact_normal_from_the_contact_point_ignores_friction():
    """Sliding with friction mu, the force on the tip leans back against the
    motion, f = N (n - mu t); from the sensor's contact point the normal is
    the sphere's, unit(x - p), which is n: the force's direction is atan(mu)
    off it."""
    x = np.array([0.4, -0.2, 0.6])
    n = np.array([0.0, 0.6, 0.8])
    t = np.array([1.0, 0.0, 0.0])  # sliding along +x
    r, mu = 0.03, 0.3
    p = x - r * n
    f = 3.0 * (n - mu * t)
    kw = dict(threshold=1.0, tip_radius=r)
    m_force, _ = measured_contact_normal(x, f, None, **kw)
    assert np.degrees(np.arccos(m_force @ n)) == pytest.approx(
        np.degrees(np.arctan(mu))
    )
    m, p_c = measured_contact_normal(x, f, None, contact_point=p, **kw)
    np.testing.assert_allclose(m, n, atol=1e-12)
    np.testing.assert_allclose(p_c, p)
    # Below the threshold the point is not read: the kept point decides.
    m_off, kept = measured_contact_normal(x, 0.1 * n, p, contact_point=x, **kw)
    np.testing.assert_allclose(m_off, n, atol=1e-12)
    assert kept is p
    # A point at the centre (no geometry) falls back to the force.
    m_c, _ = measured_contact_normal(x, f, None, contact_point=x, **kw)
    np.testing.assert_allclose(m_c, m_force)


def test_blend_normal():
    n = np.array([0.0, 0.0, 1.0])
    m = np.array([1.0, 0.0, 0.0])
    np.testing.assert_allclose(blend_normal(n, m, 0.0), n)
    np.testing.assert_allclose(blend_normal(n, m, 1.0), m)
    np.testing.assert_allclose(blend_normal(n, m, 0.5), [2**-0.5, 0.0, 2**-0.5])
    # Opposite normals at w = 1/2 cancel: n is kept.
    np.testing.assert_allclose(blend_normal(n, -n, 0.5), n)
    with pytest.raises(ValueError, match="weight"):
        blend_normal(n, m, 1.5)


def test_height_limited_direction_slides_along_the_limit():
    d = np.array([0.01, 0.02, -0.03])
    kw = dict(z_min=0.575, z_max=0.80, margin=0.01)
    # Above the band, or pointing away from the limit: unchanged.
    np.testing.assert_array_equal(height_limited_direction(d, 0.60, **kw), d)
    up = np.array([0.01, 0.02, 0.03])
    np.testing.assert_array_equal(height_limited_direction(up, 0.57, **kw), up)
    # Half-way into the band: half the downward part; at the limit none.
    np.testing.assert_allclose(
        height_limited_direction(d, 0.58, **kw), [0.01, 0.02, -0.015]
    )
    np.testing.assert_allclose(
        height_limited_direction(d, 0.575, **kw), [0.01, 0.02, 0]
    )
    np.testing.assert_allclose(height_limited_direction(d, 0.56, **kw), [0.01, 0.02, 0])
    # The ceiling, mirrored; and continuity at the band's edge.
    np.testing.assert_allclose(
        height_limited_direction(up, 0.795, **kw), [0.01, 0.02, 0.015]
    )
    edge = height_limited_direction(d, 0.585 - 1e-9, **kw)
    np.testing.assert_allclose(edge, d, atol=1e-8)
    # The input is not modified.
    assert d[2] == -0.03


def test_height_limited_normal_levels_the_push_at_the_limit():
    kw = dict(z_min=0.575, z_max=0.80, margin=0.01)
    # The outward normal of a wall flaring out toward its foot: the push -n
    # points inward and down.
    n = np.array([0.8, 0.0, 0.6])
    # Above the band: unchanged.
    np.testing.assert_array_equal(height_limited_normal(n, 0.60, **kw), n)
    # At the lower limit the push is horizontal, toward the wall.
    np.testing.assert_allclose(height_limited_normal(n, 0.575, **kw), [1, 0, 0])
    # Half-way into the band: half the push's downward part, normalised.
    half = np.array([0.8, 0.0, 0.3]) / np.hypot(0.8, 0.3)
    np.testing.assert_allclose(height_limited_normal(n, 0.58, **kw), half)
    # A push pointing up, away from the lower limit, keeps its normal; at the
    # ceiling the upward push is levelled instead.
    under = np.array([0.6, 0.0, -0.8])
    np.testing.assert_allclose(height_limited_normal(under, 0.575, **kw), under)
    np.testing.assert_allclose(height_limited_normal(under, 0.80, **kw), [1, 0, 0])
    # A push straight into the limit has nothing left: n is kept.
    straight = height_limited_normal([0, 0, 1.0], 0.575, **kw)
    np.testing.assert_allclose(straight, [0, 0, 1])
    # Always a unit vector; continuous at the band's edge.
    edge = height_limited_normal(n, 0.585 - 1e-9, **kw)
    np.testing.assert_allclose(edge, n, atol=1e-7)
