"""In-process reference simulation of the Delta loop: the same component objects, wired by hand.

No FMI, no SSP wiring, no master: the blocks of :mod:`components` are called directly in a loop
written out below, with the parameters read from the same ``.ssv`` files as the co-simulation.
The loop reproduces, step for step, what the Gauss-Seidel master does with the Delta loop
(order trajectory, controller, motors, mechanics, disturbance; then the outputs with direct
feedthrough resolved at t_{k+1}), so that a co-simulation and this reference must agree to
rounding: a difference points at the FMI layer, the SSP wiring or the master.

Within a Gauss-Seidel step the controller, stepped after the trajectory, sees q_d(t_{k+1})
beside q(t_k); the motors see the controller's output of that step and the speed at t_k; the
mechanics sees the motor torque at t_{k+1} and the disturbance at t_k.
"""

from dataclasses import dataclass
from pathlib import PurePosixPath

import numpy as np

from . import ssp
from .errors import SspError


def _blocks(structure):
    """Each component's block, by the name of its FMU (ours are named after their model)."""
    from fmus.build import block_of

    blocks = {}
    for comp in structure.components:
        cls = block_of(PurePosixPath(comp.source).stem)
        if cls is None:
            raise SspError(f"the reference runs our own components only, not {comp.source}",
                           path=structure.path, component=comp.name)
        blocks[comp.name] = cls(**comp.parameters())
    return blocks


@dataclass
class ReferenceResult:
    time: np.ndarray
    q: np.ndarray      # (n, 3) joint angles [rad]
    q_d: np.ndarray    # (n, 3) desired joint angles [rad]
    tau: np.ndarray    # (n, 3) controller torque commands [N.m]


def simulate_delta_loop(ssd_path, step=None, stop=None):
    """Run the Delta loop of ``ssd_path`` in-process; returns a :class:`ReferenceResult`."""
    structure = ssp.read_ssd(ssd_path)
    exp = structure.experiment
    h = step if step is not None else exp.step_size
    t0 = exp.start_time
    n = int(round(((stop if stop is not None else exp.stop_time) - t0) / h))
    b = _blocks(structure)
    traj, ctrl, delta = b["trajectory"], b["controller"], b["delta"]
    motors = [b["motor1"], b["motor2"], b["motor3"]]
    dist = b.get("disturbance")

    for blk in b.values():
        blk.initialize(t0)
    y_traj = traj.output(t0, ())
    y_delta = delta.output(t0, ())
    q, qd = y_delta[0:3], y_delta[3:6]
    y_dist = dist.output(t0, qd) if dist else np.zeros(3)
    u_ctrl = np.concatenate((y_traj[0:9], q, qd))
    tau_cmd = ctrl.output(t0, u_ctrl)
    tau_m = np.array([m.output(t0, (tau_cmd[i], qd[i]))[0] for i, m in enumerate(motors)])

    time = t0 + h * np.arange(n + 1)
    rec_q, rec_qd, rec_tau = np.zeros((n + 1, 3)), np.zeros((n + 1, 3)), np.zeros((n + 1, 3))
    rec_q[0], rec_qd[0], rec_tau[0] = q, y_traj[0:3], tau_cmd
    for k in range(n):
        t, t1 = time[k], time[k + 1]
        # trajectory: no inputs, no state
        y_traj = traj.output(t1, ())
        # controller: q_d at t_{k+1}, q at t_k
        u_ctrl = np.concatenate((y_traj[0:9], q, qd))
        ctrl.advance(t, h, u_ctrl)
        tau_step = ctrl.output(t1, u_ctrl)
        # motors: torque command of this step, speed at t_k
        for i, m in enumerate(motors):
            m.advance(t, h, np.array((tau_step[i], qd[i])))
            tau_m[i] = m.output(t1, (tau_step[i], qd[i]))[0]
        # mechanics: motor torque at t_{k+1}, disturbance at t_k
        delta.advance(t, h, np.concatenate((tau_m, y_dist)))
        y_delta = delta.output(t1, ())
        q, qd = y_delta[0:3], y_delta[3:6]
        # disturbance and controller outputs resolved at t_{k+1}
        if dist:
            y_dist = dist.output(t1, qd)
        tau_cmd = ctrl.output(t1, np.concatenate((y_traj[0:9], q, qd)))
        rec_q[k + 1], rec_qd[k + 1], rec_tau[k + 1] = q, y_traj[0:3], tau_cmd
    return ReferenceResult(time, rec_q, rec_qd, rec_tau)
