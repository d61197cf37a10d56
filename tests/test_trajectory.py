"""Quintic-timed helix and parabolic trajectories (seed 002 eq. 61-63, Table 3)."""

import numpy as np
import pytest

from components.errors import ParameterError, WorkspaceError
from components.trajectory import Trajectory, quintic

PARABOLIC = dict(shape="parabolic", x0=-0.05, y0=0.05, z0=-0.3, x1=0.05, y1=-0.05, z1=-0.3, t_f=1.0)


def make(**kw):
    tr = Trajectory(**kw)
    tr.initialize(0.0)
    return tr


def peak(tr, n=20001):
    ts = np.linspace(0.0, tr.t_f, n)
    v = max(np.linalg.norm(tr.cartesian(t)[1]) for t in ts)
    a = max(np.linalg.norm(tr.cartesian(t)[2]) for t in ts)
    return v, a


def test_quintic_boundary_conditions():
    assert quintic(0.0, 0.0, 2.0) == (0.0, 0.0, 0.0)
    assert quintic(2.0, 0.0, 2.0) == (1.0, 0.0, 0.0)
    u, du, ddu = quintic(1.0, 0.0, 2.0)
    assert u == pytest.approx(0.5) and du == pytest.approx(1.875 / 2.0) and ddu == pytest.approx(0.0, abs=1e-15)


def test_helix_starts_at_the_papers_configuration():
    # MODELS.md: (0.05, 0, -0.35) m gives about (38.6, 49.9, 49.9) degrees.
    q = np.degrees(make().output(0.0, ())[:3])
    np.testing.assert_allclose(q, [38.566, 49.864, 49.864], atol=1e-3)


@pytest.mark.parametrize("kw", [{}, PARABOLIC], ids=["helix", "parabolic"])
def test_joint_derivatives_match_finite_differences(kw):
    tr = make(**kw)
    h = 1e-6
    for t in np.linspace(0.05, tr.t_f - 0.05, 7):
        y, yp, ym = tr.output(t, ()), tr.output(t + h, ()), tr.output(t - h, ())
        # central differences: error O(h^2 q''') ~ 1e-12 rad/s, rounding ~ 1e-16 / 1e-6 = 1e-10
        np.testing.assert_allclose(y[3:6], (yp[:3] - ym[:3]) / (2 * h), atol=1e-8)
        np.testing.assert_allclose(y[6:9], (yp[3:6] - ym[3:6]) / (2 * h), atol=1e-6)


def test_helix_peak_speed_and_acceleration_against_table_3():
    v, a = peak(make())
    # Table 3: v_max 0.24 m/s: ours 0.236 (k = 4 turns of R = 0.05 m plus 0.1 m rise in 10 s).
    assert v == pytest.approx(0.24, abs=0.005)
    # Table 3: a_max 1.2 m/s2: ours 1.11. Not reproduced to the printed digit; the path and
    # time law are fully specified by eq. 61 and 63, so we report the difference, not tune it.
    assert a == pytest.approx(1.110, abs=0.001)


def test_parabolic_height_reproduces_table_3():
    # h is not printed; h = 0.1 m gives v_max 0.405 ("0.4") and a_max 2.81 ("2.8").
    v, a = peak(make(**PARABOLIC))
    assert v == pytest.approx(0.405, abs=0.001)
    assert a == pytest.approx(2.8125, abs=0.001)


def test_ends_at_rest_on_the_end_point():
    tr = make(**PARABOLIC)
    y = tr.output(1.5, ())
    np.testing.assert_allclose(y[9:12], [0.05, -0.05, -0.3], atol=1e-15)
    np.testing.assert_allclose(y[3:9], 0.0, atol=1e-12)


def test_unknown_shape_is_refused():
    with pytest.raises(ParameterError, match="shape = 'circle'"):
        make(shape="circle")


def test_unreachable_path_is_refused_at_initialization():
    with pytest.raises(WorkspaceError):
        make(z0=-0.6, z1=-0.6)
