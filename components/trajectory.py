"""Quintic-timed Cartesian trajectories mapped to joint space (seed 002 eq. 61-63, Table 3).

The path parameter follows the quintic time law (eq. 63)

    u(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5,   tau = (t - t_start) / t_f  in [0, 1],

so the plate starts and stops with zero speed and acceleration. Paths (Table 3):

- ``helix`` (eq. 61): k turns of radius R about a vertical axis through (x0 - R, y0),
  x = x0 - R + R cos(2 pi k u), y = y0 + R sin(2 pi k u), z = z0 + (z1 - z0) u.
  Seed 002: start (0.05, 0, -0.35), end height -0.25, R = 0.05, k = 4, t_f = 10 s.
- ``parabolic`` (eq. 62): straight in x, y from the start to the end point, with a parabolic
  lift of height h, z = z0 + (z1 - z0) u + 4 h u (1 - u).
  Seed 002: (-0.05, 0.05, -0.3) -> (0.05, -0.05, -0.3), t_f = 1 s. The paper gives no value of h;
  the default h = 0.1 m is the round height that reproduces both of Table 3's limits to their
  printed precision: v_max = 0.405 m/s ("0.4") and a_max = 2.81 m/s2 ("2.8"). (h = 0.0983 m
  would give 0.400 and 2.77.) See ``tests/test_trajectory.py``.

The joint trajectory comes through the inverse kinematics with analytic derivatives:
q_d = IK(p), qd_d = J^-1 p', qdd_d = J^-1 (p'' - Jdot qd_d) (computed arm by arm, without inverting J:
:func:`components.delta_kinematics.joint_rates`), p' = dp/du u', p'' = d2p/du2 u'^2 + dp/du u''.
Before ``t_start`` and after ``t_start + t_f`` the plate rests at the end points.
"""

import math

import numpy as np

from .delta_kinematics import inverse_kinematics, joint_rates
from .delta_robot import GEOMETRY_PORTS, geometry_of, plate_ports
from .errors import ParameterError
from .ports import Block, Port, indexed

SHAPES = ("helix", "parabolic")


def quintic(t, t_start, t_f):
    """Quintic time law and its first two time derivatives at ``t`` (eq. 63)."""
    tau = (t - t_start) / t_f
    if tau <= 0.0:
        return 0.0, 0.0, 0.0
    if tau >= 1.0:
        return 1.0, 0.0, 0.0
    t2, t3 = tau * tau, tau * tau * tau
    u = t3 * (10.0 - 15.0 * tau + 6.0 * t2)
    du = 30.0 * t2 * (1.0 - 2.0 * tau + t2) / t_f
    ddu = 60.0 * tau * (1.0 - 3.0 * tau + 2.0 * t2) / (t_f * t_f)
    return u, du, ddu


class Trajectory(Block):
    """Desired plate path with the quintic time law, and the joint trajectory it implies."""

    PORTS = (
        Port("shape", "parameter", "", "helix", "Path: 'helix' or 'parabolic'", type="String"),
        Port("x0", "parameter", "m", 0.05, "Start point x (Table 3)"),
        Port("y0", "parameter", "m", 0.0, "Start point y (Table 3)"),
        Port("z0", "parameter", "m", -0.35, "Start point z (Table 3)"),
        Port("x1", "parameter", "m", 0.05, "End point x (parabolic; the helix ends on its circle)"),
        Port("y1", "parameter", "m", 0.0, "End point y (parabolic)"),
        Port("z1", "parameter", "m", -0.25, "End point z (Table 3)"),
        Port("radius", "parameter", "m", 0.05, "Helix radius R", min=0.0),
        Port("turns", "parameter", "1", 4.0, "Helix number of turns k (Table 3)", min=0.0),
        Port("height", "parameter", "m", 0.1, "Parabolic lift h (not in the paper: see module doc)"),
        Port("t_start", "parameter", "s", 0.0, "Time the motion starts", min=0.0),
        Port("t_f", "parameter", "s", 10.0, "Duration of the motion (Table 3)", min=1e-6),
    ) + GEOMETRY_PORTS + (
        indexed("q_d", "output", unit="rad", description="Desired angle of joint {i}")
        + indexed("qd_d", "output", unit="rad/s", description="Desired speed of joint {i}")
        + indexed("qdd_d", "output", unit="rad/s2", description="Desired acceleration of joint {i}")
        + plate_ports("_d", "Desired plate position")
    )

    def _initialize(self, t0, u):
        if self.shape not in SHAPES:
            raise ParameterError(f"parameter shape = {self.shape!r} is not one of {SHAPES}", "shape")
        self.geometry = geometry_of(self)
        # Every point of the path must be reachable: check it now, not mid-run.
        for s in np.linspace(0.0, 1.0, 201):
            inverse_kinematics(self.geometry, self.path(s)[0])

    def path(self, s):
        """Plate position and its first two derivatives with respect to the path parameter."""
        if self.shape == "helix":
            w = 2.0 * math.pi * self.turns
            c, sn = math.cos(w * s), math.sin(w * s)
            R, dz = self.radius, self.z1 - self.z0
            p = (self.x0 - R + R * c, self.y0 + R * sn, self.z0 + dz * s)
            dp = (-R * w * sn, R * w * c, dz)
            ddp = (-R * w * w * c, -R * w * w * sn, 0.0)
        else:
            dx, dy, dz, h = self.x1 - self.x0, self.y1 - self.y0, self.z1 - self.z0, self.height
            p = (self.x0 + dx * s, self.y0 + dy * s, self.z0 + dz * s + 4.0 * h * s * (1.0 - s))
            dp = (dx, dy, dz + 4.0 * h * (1.0 - 2.0 * s))
            ddp = (0.0, 0.0, -8.0 * h)
        return np.array(p), np.array(dp), np.array(ddp)

    def cartesian(self, t):
        """Plate position, velocity and acceleration at time ``t``."""
        s, ds, dds = quintic(t, self.t_start, self.t_f)
        p, dp, ddp = self.path(s)
        return p, dp * ds, ddp * ds * ds + dp * dds

    def output(self, t, u):
        p, v, a = self.cartesian(t)
        q = inverse_kinematics(self.geometry, p)
        qd, qdd = joint_rates(self.geometry, q, p, v, a)
        return np.concatenate((q, qd, qdd, p))
