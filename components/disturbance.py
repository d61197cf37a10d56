"""Joint disturbance torque of seed 002 eq. 65: tau_D,i = a_i sin(qd_i).

With a = (0.4, 0.8, 1.1) N.m and qd in rad/s. It enters the mechanics as a load that opposes
the motor torque (seed 002 eq. 35): M qdd + C qd + tau_g + tau_D = tau.
"""

import numpy as np

from .ports import Block, indexed


class Disturbance(Block):
    """Velocity-dependent sinusoidal disturbance torque on each joint."""

    PORTS = (
        indexed("a", "parameter", unit="N.m", start=(0.4, 0.8, 1.1),
                description="Amplitude on joint {i} (seed 002 eq. 65)")
        + indexed("qd", "input", unit="rad/s", description="Speed of joint {i}")
        + indexed("tau", "output", unit="N.m", description="Disturbance torque on joint {i}",
                  depends_on=("qd_{i}",))
    )

    def _initialize(self, t0, u):
        self._a = np.array([self.a_1, self.a_2, self.a_3], dtype=float)

    def output(self, t, u):
        return self._a * np.sin(u)
