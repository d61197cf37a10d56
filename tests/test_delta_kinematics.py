"""Tests of components.delta_kinematics: IK/FK, branch choice, Jacobian and its derivative."""

import itertools
import math

import numpy as np
import pytest

from components.delta_kinematics import (
    ARM_AZIMUTHS,
    DeltaGeometry,
    forward_kinematics,
    inverse_kinematics,
    jacobian,
    jacobian_and_dot,
    jacobian_dot,
)
from components.errors import InputError, ParameterError, WorkspaceError

GEOM = DeltaGeometry()

# Cartesian grid over the working volume of the seed-002 robot.
GRID_XY = np.linspace(-0.1, 0.1, 5)
GRID_Z = np.linspace(-0.40, -0.22, 7)
GRID = [np.array(p) for p in itertools.product(GRID_XY, GRID_XY, GRID_Z)]


def reachable_grid():
    points = []
    for p in GRID:
        try:
            points.append((p, inverse_kinematics(GEOM, p)))
        except WorkspaceError:
            pass
    return points


REACHABLE = reachable_grid()


def random_configurations(seed, n):
    """``n`` joint configurations drawn in [-10, 80] deg, a box that is all elbow-out."""
    rng = np.random.default_rng(seed)
    return np.radians(rng.uniform(-10.0, 80.0, size=(n, 3)))


def fd_jacobian(geom, q, h=1e-6):
    cols = [(forward_kinematics(geom, q + h * e) - forward_kinematics(geom, q - h * e)) / (2 * h)
            for e in np.eye(3)]
    return np.column_stack(cols)


# --- geometry parameters ----------------------------------------------------------------------

def test_defaults_are_table_2():
    assert (GEOM.upper_arm, GEOM.forearm, GEOM.base_radius, GEOM.plate_radius) == (
        0.175, 0.25, 0.07, 0.09)


@pytest.mark.parametrize("field", ["upper_arm", "forearm", "base_radius", "plate_radius"])
@pytest.mark.parametrize("value", [-0.25, 0.0, math.nan, math.inf, "0.2", True],
                         ids=["negative", "zero", "nan", "inf", "string", "bool"])
def test_bad_length_raises_parameter_error(field, value):
    with pytest.raises(ParameterError, match=field) as info:
        DeltaGeometry(**{field: value})
    assert info.value.variable == field


def test_negative_forearm_raises_parameter_error():
    with pytest.raises(ParameterError, match="forearm must be a finite positive length"):
        DeltaGeometry(forearm=-0.25)


# --- inverse kinematics -----------------------------------------------------------------------

def test_sanity_point_seed_002():
    q = np.degrees(inverse_kinematics(GEOM, [0.05, 0.0, -0.35]))
    np.testing.assert_allclose(q, [38.6, 49.9, 49.9], atol=0.1)


def test_home_position_is_symmetric():
    q = inverse_kinematics(GEOM, [0.0, 0.0, -0.3])
    assert q[0] == pytest.approx(q[1], abs=1e-12) == pytest.approx(q[2], abs=1e-12)


def test_most_of_the_grid_is_reachable():
    assert len(REACHABLE) >= 0.8 * len(GRID)


def test_elbow_out_branch():
    """The returned root puts each elbow farther from the z axis than the other root."""
    la, lb, rb, rp = GEOM.upper_arm, GEOM.forearm, GEOM.base_radius, GEOM.plate_radius
    for p, q in REACHABLE:
        for i, phi in enumerate(ARM_AZIMUTHS):
            c, s = math.cos(phi), math.sin(phi)
            xp, yp, z = c * p[0] + s * p[1], -s * p[0] + c * p[1], p[2]
            a = xp + rp - rb
            ca, cb = -2 * a * la, 2 * z * la
            k = lb ** 2 - a ** 2 - la ** 2 - yp ** 2 - z ** 2
            other = math.atan2(cb, ca) - math.acos(k / math.hypot(ca, cb))
            assert rb + la * math.cos(q[i]) >= rb + la * math.cos(other) - 1e-12


def test_ik_satisfies_the_constraints():
    for p, q in REACHABLE:
        for i, phi in enumerate(ARM_AZIMUTHS):
            rz = np.array([[math.cos(phi), -math.sin(phi), 0.0],
                           [math.sin(phi), math.cos(phi), 0.0],
                           [0.0, 0.0, 1.0]])
            elbow = rz @ [GEOM.base_radius + GEOM.upper_arm * math.cos(q[i]), 0.0,
                          -GEOM.upper_arm * math.sin(q[i])]
            joint = p + rz @ [GEOM.plate_radius, 0.0, 0.0]
            assert np.linalg.norm(joint - elbow) == pytest.approx(GEOM.forearm, abs=1e-13)


@pytest.mark.parametrize("p", [[0.0, 0.0, -1.0], [0.5, 0.0, -0.3], [0.0, 0.0, -0.01]],
                         ids=["too-deep", "too-far-out", "too-close-to-base"])
def test_unreachable_point_raises_workspace_error(p):
    with pytest.raises(WorkspaceError, match="out of reach of arm") as info:
        inverse_kinematics(GEOM, p)
    assert info.value.variable == "p"


@pytest.mark.parametrize("p", [[0.0, 0.0], [0.0, math.nan, -0.3]], ids=["short", "nan"])
def test_bad_point_raises_input_error(p):
    with pytest.raises(InputError, match="p must"):
        inverse_kinematics(GEOM, p)


# --- forward kinematics -----------------------------------------------------------------------

def test_fk_of_ik_round_trip_over_grid():
    for p, q in REACHABLE:
        np.testing.assert_allclose(forward_kinematics(GEOM, q), p, rtol=0, atol=1e-12)


@pytest.mark.parametrize("seed", [0, 1, 2], ids=lambda s: f"seed{s}")
def test_ik_of_fk_round_trip(seed):
    for q in random_configurations(seed, 200):
        p = forward_kinematics(GEOM, q)
        assert p[2] < 0.0
        np.testing.assert_allclose(inverse_kinematics(GEOM, p), q, rtol=0, atol=1e-10)


def test_fk_takes_the_lower_solution():
    q = inverse_kinematics(GEOM, [0.03, -0.02, -0.3])
    assert forward_kinematics(GEOM, q)[2] == pytest.approx(-0.3, abs=1e-12)


def test_fk_no_intersection_raises_workspace_error():
    short = DeltaGeometry(forearm=0.1)  # sphere centres at radius 0.155 > L_B at q = 0
    with pytest.raises(WorkspaceError, match="do not intersect") as info:
        forward_kinematics(short, [0.0, 0.0, 0.0])
    assert info.value.variable == "q"


# --- Jacobian ---------------------------------------------------------------------------------

@pytest.mark.parametrize("seed", [10, 11], ids=lambda s: f"seed{s}")
def test_jacobian_matches_finite_differences(seed):
    # Central differences with h = 1e-6: truncation ~ h^2 |p'''| / 6 ~ 1e-13 m/rad and
    # rounding ~ eps |p| / h ~ 1e-16 * 0.4 / 1e-6 ~ 4e-11 m/rad, against |J| ~ 0.1-0.3 m/rad:
    # a relative error of a few 1e-10. 1e-7 of |J| leaves a wide margin yet catches any
    # wrong term (those are O(1) relative).
    for q in random_configurations(seed, 50):
        p = forward_kinematics(GEOM, q)
        J = jacobian(GEOM, q, p)
        np.testing.assert_allclose(J, fd_jacobian(GEOM, q), rtol=0,
                                   atol=1e-7 * np.linalg.norm(J))


def test_jacobian_at_sanity_point():
    q = inverse_kinematics(GEOM, [0.05, 0.0, -0.35])
    J = jacobian(GEOM, q, [0.05, 0.0, -0.35])
    np.testing.assert_allclose(J, fd_jacobian(GEOM, q), rtol=0, atol=1e-7 * np.linalg.norm(J))


@pytest.mark.parametrize("seed", [20, 21, 22], ids=lambda s: f"seed{s}")
def test_jacobian_dot_matches_finite_differences_along_trajectory(seed):
    # q(t) = q0 + qd t, Jdot(0) against (J(h) - J(-h)) / 2h with h = 1e-5 (in time).
    # J itself is exact to rounding (~1e-16), so rounding gives ~1e-16 / 1e-5 = 1e-11 and
    # truncation h^2 |J'''| / 6 ~ 1e-10 for |qd| ~ 1 rad/s; |Jdot| ~ 0.1-1: 1e-6 of |Jdot|
    # is a wide margin.
    rng = np.random.default_rng(seed)
    h = 1e-5
    for q0 in random_configurations(seed, 30):
        qd = rng.normal(0.0, 1.0, 3)

        def jac_at(t):
            q = q0 + qd * t
            return jacobian(GEOM, q, forward_kinematics(GEOM, q))

        p0 = forward_kinematics(GEOM, q0)
        J, Jdot = jacobian_and_dot(GEOM, q0, p0, qd)
        np.testing.assert_array_equal(J, jacobian(GEOM, q0, p0))
        np.testing.assert_array_equal(Jdot, jacobian_dot(GEOM, q0, p0, qd))
        fd = (jac_at(h) - jac_at(-h)) / (2 * h)
        np.testing.assert_allclose(Jdot, fd, rtol=0, atol=1e-6 * np.linalg.norm(Jdot) + 1e-12)


def test_jacobian_dot_is_zero_at_rest():
    q = inverse_kinematics(GEOM, [0.02, 0.01, -0.3])
    p = forward_kinematics(GEOM, q)
    assert np.all(jacobian_dot(GEOM, q, p, np.zeros(3)) == 0.0)


def test_plate_velocity_is_j_qdot():
    q0 = inverse_kinematics(GEOM, [-0.04, 0.03, -0.28])
    qd = np.array([0.7, -0.4, 0.2])
    h = 1e-6
    fd = (forward_kinematics(GEOM, q0 + qd * h) - forward_kinematics(GEOM, q0 - qd * h)) / (2 * h)
    J = jacobian(GEOM, q0, forward_kinematics(GEOM, q0))
    np.testing.assert_allclose(J @ qd, fd, rtol=0, atol=1e-9)


def test_singular_jacobian_raises_workspace_error():
    # r_p = R_b + L_A + L_B: at q = 0, p = 0 all three forearms are horizontal (coplanar).
    flat = DeltaGeometry(plate_radius=0.07 + 0.175 + 0.25)
    with pytest.raises(WorkspaceError, match="singular configuration") as info:
        jacobian(flat, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    assert info.value.variable == "q"
    with pytest.raises(WorkspaceError, match="singular configuration"):
        jacobian_and_dot(flat, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.1, 0.2, 0.3])


@pytest.mark.parametrize("seed", [1, 2, 3], ids=["seed1", "seed2", "seed3"])
def test_joint_rates_equal_the_jacobian_solution(seed):
    from components.delta_kinematics import joint_rates, jacobian_and_dot

    rng = np.random.default_rng(seed)
    geom = DeltaGeometry()
    for _ in range(20):
        p = np.array([rng.uniform(-0.08, 0.08), rng.uniform(-0.08, 0.08), rng.uniform(-0.38, -0.24)])
        v, a = rng.normal(size=3) * 0.3, rng.normal(size=3) * 2.0
        q = inverse_kinematics(geom, p)
        J, _ = jacobian_and_dot(geom, q, p, np.zeros(3))
        qd_ref = np.linalg.solve(J, v)
        _, Jdot = jacobian_and_dot(geom, q, p, qd_ref)
        qdd_ref = np.linalg.solve(J, a - Jdot @ qd_ref)
        qd, qdd = joint_rates(geom, q, p, v, a)
        # both are exact formulas; they differ by rounding only (J's condition number here < 1e3)
        np.testing.assert_allclose(qd, qd_ref, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(qdd, qdd_ref, rtol=1e-10, atol=1e-10)
