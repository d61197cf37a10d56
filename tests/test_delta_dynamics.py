"""Tests of components.delta_dynamics: mass matrix, energy balance, statics, inverse dynamics."""

import itertools

import numpy as np
import pytest

from components.delta_dynamics import (
    DeltaInertia,
    dynamics_terms,
    forward_dynamics,
    inverse_dynamics,
    kinetic_energy,
    potential_energy,
    state_derivative,
)
from components.delta_kinematics import DeltaGeometry, forward_kinematics, inverse_kinematics
from components.errors import InputError, ParameterError, WorkspaceError

GEOM = DeltaGeometry()
NOMINAL = DeltaInertia()

GRID = []
for _p in itertools.product(np.linspace(-0.1, 0.1, 5), np.linspace(-0.1, 0.1, 5),
                            np.linspace(-0.40, -0.22, 5)):
    try:
        GRID.append(inverse_kinematics(GEOM, _p))
    except WorkspaceError:
        pass


def rk4(inertia, x0, tau, h, n):
    """Fixed-step classical RK4 of ``state_derivative``; returns the states, shape (n+1, 6)."""
    xs = np.empty((n + 1, 6))
    xs[0] = x = np.asarray(x0, dtype=float)
    for k in range(n):
        k1 = state_derivative(GEOM, inertia, x, tau)
        k2 = state_derivative(GEOM, inertia, x + 0.5 * h * k1, tau)
        k3 = state_derivative(GEOM, inertia, x + 0.5 * h * k2, tau)
        k4 = state_derivative(GEOM, inertia, x + h * k3, tau)
        x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        xs[k + 1] = x
    return xs


def energies(inertia, xs):
    kin = np.array([kinetic_energy(GEOM, inertia, x[:3], x[3:]) for x in xs])
    pot = np.array([potential_energy(GEOM, inertia, x[:3]) for x in xs])
    return kin, pot


def start(p, qd):
    return np.concatenate([inverse_kinematics(GEOM, p), qd])


# Integration step for the energy tests. RK4 has local error O(h^5) and global error
# O(h^4): the fastest motion here has rates |qd| <~ 10 rad/s and time scales T >~ 0.1 s, so the
# relative energy error over 1 s is of order (h / T)^4 * (1 s / T) ~ (1e-2)^4 * 10 = 1e-7 at
# worst, and measured ~1e-12 (the smooth motions are much slower than the bound). A 1e-8
# tolerance is therefore both safe and tight enough to catch any non-conservative term
# (a wrong C or a tau_g inconsistent with V shows up at 1e-3 or more).
H = 1e-3
ENERGY_RTOL = 1e-8


# --- parameters -------------------------------------------------------------------------------

def test_derived_masses():
    assert NOMINAL.m_pt == pytest.approx(0.317 + 0.082)
    assert NOMINAL.arm_mass == pytest.approx(0.046 + 0.048 + 2 / 3 * 0.082)
    assert NOMINAL.arm_inertia(GEOM) == pytest.approx(
        (0.046 / 3 + 0.048 + 2 / 3 * 0.082) * 0.175 ** 2)
    assert NOMINAL.arm_inertia(0.175) == NOMINAL.arm_inertia(GEOM)
    assert NOMINAL.arm_gravity_moment(GEOM) == pytest.approx(
        (0.046 / 2 + 0.048 + 2 / 3 * 0.082) * 0.175)


@pytest.mark.parametrize("field, value, message", [
    ("m_upper_arm", -0.046, "non-negative"),
    ("m_forearm", -1.0, "non-negative"),
    ("m_elbow", -1e-3, "non-negative"),
    ("m_load", -0.1, "non-negative"),
    ("m_plate", 0.0, "m_plate must be positive"),
    ("forearm_split", 1.5, r"in \[0, 1\]"),
    ("forearm_split", -0.1, "non-negative"),
    ("rotor_inertia", float("nan"), "finite"),
    ("rotor_friction", -0.01, "non-negative"),
    ("gravity", float("inf"), "finite"),
], ids=["upper-arm", "forearm", "elbow", "load", "plate-zero", "split-high", "split-low",
        "rotor-nan", "friction", "gravity-inf"])
def test_bad_inertia_raises_parameter_error(field, value, message):
    with pytest.raises(ParameterError, match=message) as info:
        DeltaInertia(**{field: value})
    assert info.value.variable == field


def test_negative_mass_raises_parameter_error():
    with pytest.raises(ParameterError, match="m_plate must be non-negative"):
        DeltaInertia(m_plate=-0.317)


# --- mass matrix ------------------------------------------------------------------------------

def test_grid_is_mostly_reachable():
    assert len(GRID) >= 100


def test_mass_matrix_symmetric_positive_definite():
    floor = NOMINAL.arm_inertia(GEOM) + NOMINAL.rotor_inertia
    for q in GRID:
        M = dynamics_terms(GEOM, NOMINAL, q, np.zeros(3))[0]
        np.testing.assert_array_equal(M, M.T)
        eig = np.linalg.eigvalsh(M)
        # M = (I_a + J_rotor) I + m_pt J^T J: every eigenvalue is at least I_a + J_rotor.
        assert eig.min() >= floor * (1 - 1e-12)
        np.linalg.cholesky(M)


def test_dynamics_terms_are_consistent():
    rng = np.random.default_rng(7)
    for q in GRID[::5]:
        qd = rng.normal(0.0, 1.0, 3)
        M, C, tau_g, p, J, Jdot = dynamics_terms(GEOM, NOMINAL, q, qd)
        np.testing.assert_allclose(p, forward_kinematics(GEOM, q), atol=1e-15)
        m_pt = NOMINAL.m_pt
        np.testing.assert_allclose(C, m_pt * J.T @ Jdot, rtol=1e-14, atol=1e-16)
        np.testing.assert_allclose(
            M, (NOMINAL.arm_inertia(GEOM) + NOMINAL.rotor_inertia) * np.eye(3) + m_pt * J.T @ J,
            rtol=1e-14)
        qdd = forward_dynamics(GEOM, NOMINAL, q, qd, np.zeros(3))
        np.testing.assert_allclose(M @ qdd + C @ qd + NOMINAL.rotor_friction * qd + tau_g,
                                   0.0, atol=1e-13)
        xdot = state_derivative(GEOM, NOMINAL, np.concatenate([q, qd]), np.zeros(3))
        np.testing.assert_allclose(xdot, np.concatenate([qd, qdd]), rtol=1e-13, atol=1e-13)


# --- statics and gravity ----------------------------------------------------------------------

def test_gravity_torque_is_gradient_of_potential():
    # Central differences, h = 1e-6: error ~ eps |V| / h ~ 1e-16 * 1 / 1e-6 = 1e-10 N m.
    h = 1e-6
    for q in GRID[::3]:
        tau_g = dynamics_terms(GEOM, NOMINAL, q, np.zeros(3))[2]
        grad = [(potential_energy(GEOM, NOMINAL, q + h * e)
                 - potential_energy(GEOM, NOMINAL, q - h * e)) / (2 * h) for e in np.eye(3)]
        np.testing.assert_allclose(tau_g, grad, rtol=0, atol=1e-8)


def test_holding_torque_keeps_robot_at_rest():
    for q in GRID:
        tau_g = dynamics_terms(GEOM, NOMINAL, q, np.zeros(3))[2]
        qdd = forward_dynamics(GEOM, NOMINAL, q, np.zeros(3), tau_g)
        np.testing.assert_allclose(qdd, 0.0, atol=1e-12)
        # Without the holding torque the robot does fall.
        assert np.abs(forward_dynamics(GEOM, NOMINAL, q, np.zeros(3), np.zeros(3))).max() > 1.0


def test_plate_falls_when_released():
    q = inverse_kinematics(GEOM, [0.0, 0.0, -0.3])
    qdd = forward_dynamics(GEOM, NOMINAL, q, np.zeros(3), np.zeros(3))
    J = dynamics_terms(GEOM, NOMINAL, q, np.zeros(3))[4]
    assert np.all(qdd > 0.0)          # arms swing down (q positive downward)
    assert (J @ qdd)[2] < 0.0         # the plate accelerates downward


# --- inverse dynamics -------------------------------------------------------------------------

@pytest.mark.parametrize("inertia", [NOMINAL, DeltaInertia(m_load=0.5)], ids=["empty", "loaded"])
def test_inverse_of_forward_dynamics_round_trip(inertia):
    rng = np.random.default_rng(3)
    for q in GRID[::2]:
        qd = rng.normal(0.0, 2.0, 3)
        tau = rng.normal(0.0, 1.0, 3)
        qdd = forward_dynamics(GEOM, inertia, q, qd, tau)
        np.testing.assert_allclose(inverse_dynamics(GEOM, inertia, q, qd, qdd), tau,
                                   rtol=0, atol=1e-12)


def test_forward_of_inverse_dynamics_round_trip():
    rng = np.random.default_rng(4)
    for q in GRID[1::2]:
        qd, qdd = rng.normal(0.0, 2.0, 3), rng.normal(0.0, 20.0, 3)
        tau = inverse_dynamics(GEOM, NOMINAL, q, qd, qdd)
        np.testing.assert_allclose(forward_dynamics(GEOM, NOMINAL, q, qd, tau), qdd,
                                   rtol=1e-12, atol=1e-10)


# --- energy -----------------------------------------------------------------------------------

@pytest.mark.parametrize("p0, qd0", [
    ((0.0, 0.0, -0.3), (0.3, -0.2, 0.1)),
    ((0.04, -0.03, -0.27), (-0.2, 0.25, 0.15)),
], ids=["home", "off-centre"])
def test_energy_conserved_without_gravity_and_friction(p0, qd0):
    free = DeltaInertia(gravity=0.0, rotor_friction=0.0)
    xs = rk4(free, start(p0, qd0), np.zeros(3), H, 1000)       # 1 s
    kin, pot = energies(free, xs)
    assert np.all(pot == 0.0)
    assert np.abs(xs[-1, :3] - xs[0, :3]).max() > 0.05          # it did move
    assert np.abs(kin - kin[0]).max() <= ENERGY_RTOL * kin[0]


@pytest.mark.parametrize("p0, qd0", [
    ((0.0, 0.0, -0.25), (0.0, 0.0, 0.0)),
    ((0.02, -0.01, -0.32), (-4.0, -3.8, -3.9)),
], ids=["symmetric-swing", "asymmetric-throw"])
def test_energy_conserved_with_gravity_without_friction(p0, qd0):
    # symmetric-swing: released from rest, the plate swings down through q = 90 deg (stretched,
    # z = -0.424) and back. A symmetric motion only: an asymmetric free fall reaches the
    # type-2 singularity at the bottom of the workspace (all forearms vertical when
    # L_A cos q = r_p - R_b, q = 83.4 deg, z = -0.423), where WorkspaceError is raised.
    # asymmetric-throw: thrown upward off-centre, it rises to z ~ -0.15 and falls back to
    # z ~ -0.35 within the second, clear of that singularity.
    swing = DeltaInertia(rotor_friction=0.0)
    xs = rk4(swing, start(p0, qd0), np.zeros(3), H, 1000)      # 1 s
    kin, pot = energies(swing, xs)
    total = kin + pot
    # The zero of V is arbitrary: measure the drift against the energy exchanged.
    scale = kin.max()
    assert scale > 0.1                                          # a real swing (~0.6 J)
    assert np.abs(total - total[0]).max() <= ENERGY_RTOL * scale


def test_energy_strictly_decreases_with_friction():
    damped = DeltaInertia(gravity=0.0)
    xs = rk4(damped, start((0.02, 0.01, -0.3), (0.3, -0.2, 0.25)), np.zeros(3), H, 1000)
    kin, _ = energies(damped, xs)
    # Loss per step f |qd|^2 h ~ 0.0186 * 0.1 * 1e-3 ~ 2e-6 of T, far above the RK4 error.
    assert np.all(np.diff(kin) < 0.0)
    # And it matches the dissipated work: T(0) - T(t) = int f |qd|^2 dt (Simpson).
    power = damped.rotor_friction * np.sum(xs[:, 3:] ** 2, axis=1)
    dissipated = H / 3 * (power[0] + power[-1] + 4 * power[1:-1:2].sum()
                          + 2 * power[2:-1:2].sum())
    assert kin[0] - kin[-1] == pytest.approx(dissipated, rel=1e-8)


def test_power_balance_with_torque_gravity_and_friction():
    # d(T + V)/dt = qd . (tau - f qd): integrate over 0.2 s with a constant torque and compare
    # the energy change with the work done (Simpson, error O(h^4) like RK4).
    tau = np.array([0.05, -0.03, 0.02])
    xs = rk4(NOMINAL, start((0.03, -0.02, -0.28), (0.2, 0.1, -0.1)), tau, H, 200)
    kin, pot = energies(NOMINAL, xs)
    total = kin + pot
    qd = xs[:, 3:]
    power = qd @ tau - NOMINAL.rotor_friction * np.sum(qd ** 2, axis=1)
    work = H / 3 * (power[0] + power[-1] + 4 * power[1:-1:2].sum() + 2 * power[2:-1:2].sum())
    assert total[-1] - total[0] == pytest.approx(work, rel=1e-7, abs=1e-10 * kin.max())


def test_state_derivative_leaving_workspace_raises():
    x = np.array([0.0, 0.0, 0.0, 1.0, 1.0, 1.0])
    short = DeltaGeometry(forearm=0.1)
    with pytest.raises(WorkspaceError, match="do not intersect"):
        state_derivative(short, NOMINAL, x, np.zeros(3))


def forearm_volume(q):
    """det of the unit forearm directions s_i / L_B: 0 at a type-2 (parallel) singularity."""
    p = forward_kinematics(GEOM, q)
    rows = []
    for qi, phi in zip(q, (0.0, 2 * np.pi / 3, 4 * np.pi / 3)):
        c, s = np.cos(phi), np.sin(phi)
        radial = GEOM.plate_radius - GEOM.base_radius - GEOM.upper_arm * np.cos(qi)
        rows.append(p + [c * radial, s * radial, GEOM.upper_arm * np.sin(qi)])
    return np.linalg.det(np.array(rows) / GEOM.forearm)


def test_free_fall_off_centre_reaches_the_type_2_singularity():
    # Documents a property of the model, not of the code (see the comment in
    # test_energy_conserved_with_gravity_without_friction): released off-centre, the robot
    # falls into the configuration where all forearms are vertical. The accelerations grow
    # without bound there, so the test stops as soon as the forearms are nearly parallel.
    swing = DeltaInertia(rotor_friction=0.0)
    x = start((0.01, -0.005, -0.26), (0.1, -0.1, 0.05))
    volume0 = forearm_volume(x[:3])
    for _ in range(1000):
        x = rk4(swing, x, np.zeros(3), 1e-4, 10)[-1]
        if abs(forearm_volume(x[:3])) < 1e-3 * abs(volume0):
            break
    else:
        pytest.fail("the free fall did not approach the type-2 singularity")
    q_vertical = np.arccos((GEOM.plate_radius - GEOM.base_radius) / GEOM.upper_arm)
    np.testing.assert_allclose(x[:3], q_vertical, atol=np.radians(3.0))
    assert forward_kinematics(GEOM, x[:3])[2] == pytest.approx(-0.423, abs=2e-3)


def test_non_finite_state_raises_input_error():
    x = np.array([np.nan, 0.5, 0.5, 0.0, 0.0, 0.0])
    with pytest.raises(InputError, match="joint angles must be finite"):
        state_derivative(GEOM, NOMINAL, x, np.zeros(3))
