"""Longer studies of the helix PD system (marked slow: `python3 dev.py test-slow`, not in CI)."""

import numpy as np
import pytest

from deltacosim.plugin import simulate

from conftest import SSP_DIR

HELIX = SSP_DIR / "helix_pd.ssd"

pytestmark = pytest.mark.slow


def rmse(**kw):
    return np.array([m.rmse for m in simulate(HELIX, **kw).metrics])


def test_mechanics_substeps_do_not_change_the_result(fmu_paths):
    # RK4 at 1 ms on a loop whose fastest mode is ~20 rad/s: the local error is ~(20e-3)^5,
    # so 1, 2 and 8 sub-steps agree far below what the table shows (1e-6 deg).
    runs = [rmse(parameters={"delta.substeps": n}) for n in (1, 2, 8)]
    for r in runs[1:]:
        np.testing.assert_allclose(r, runs[0], rtol=0, atol=1e-6)


def test_communication_step_convergence(fmu_paths):
    # The controller and the zero-order holds are sampled at the communication step, so the
    # result moves with h: r(h) = r0 + a h + b h^2 + ... For successive halvings the ratio of
    # the changes d1 / d2 = (a h/2 + 3 b h^2/4) / (a h/4 + 3 b h^2/16) is 2 where the first-order
    # term leads and 4 where it vanishes; terms of opposite sign and higher order move it off
    # that range, by up to a quarter here (bounds 1.5 and 5).
    # Measured (2026-12-21, per-degree gains, 0.5 ms experiment): the joint RMSEs 1.82, 2.17,
    # 2.18 (first order, as the sampled PD makes them); the plate's x, y 2.06, 2.12, and z 4.12:
    # the first-order term of the plate's height nearly vanishes, so it converges at second order.
    r1, r2, r4 = (rmse(step=h) for h in (1e-3, 5e-4, 2.5e-4))
    d1, d2 = np.abs(r1 - r2), np.abs(r2 - r4)
    assert np.all(d2 < d1)
    ratio = d1 / d2
    assert np.all((ratio > 1.5) & (ratio < 5.0)), ratio
    # the joints: first order, the ratio within a quarter of 2 (the quarter as above)
    assert np.all((ratio[:3] > 1.5) & (ratio[:3] < 2.5)), ratio[:3]


def test_cosimulation_against_the_whole_loop_at_four_steps(fmu_paths):
    # docs/semantics.md's table: Gauss-Seidel and Jacobi against deltacosim.monolithic (one stiff
    # ODE of mechanics, electrics and disturbance, the PD sampled every h), over the first 2 s of
    # the helix, at h = 1, 0.5, 0.25 and 0.1 ms. What must hold: Gauss-Seidel is the closer at
    # every step, and both converge.
    from deltacosim.monolithic import simulate_monolithic

    stop, rows = 2.0, []
    for h in (1e-3, 5e-4, 2.5e-4, 1e-4):
        m = simulate_monolithic(HELIX, step=h, stop=stop)
        rmse_m = np.sqrt(np.mean(np.degrees(m.q_d - m.q) ** 2, axis=0))
        row = [h]
        for alg in ("gauss-seidel", "jacobi"):
            run = simulate(HELIX, step=h, stop=stop, algorithm=alg)
            q = np.column_stack([run.recorder.column(f"delta.q_{i}") for i in (1, 2, 3)])
            rmse = np.array([x.rmse for x in run.metrics if x.name.startswith("joint")])
            row += [np.degrees(np.abs(q - m.q).max()), np.abs(rmse - rmse_m).max()]
        rows.append(row)
    print("\n  h [ms]   GS max|dq| [deg]  GS dRMSE   Jacobi max|dq|  Jacobi dRMSE")
    for h, g, gr, j, jr in rows:
        print(f"  {h * 1e3:6.2f}   {g:12.3g}   {gr:10.3g}   {j:12.3g}   {jr:10.3g}")
    for h, g, gr, j, jr in rows:
        assert g < j, f"h = {h}: Gauss-Seidel {g} is not closer than Jacobi {j}"
    gs, jac = np.array([r[1] for r in rows]), np.array([r[3] for r in rows])
    steps = np.array([r[0] for r in rows])
    # both converge as h shrinks; Jacobi at least at first order (measured 2026-12-14: 0.385,
    # 2.4e-4, 6.1e-5, 2.0e-5 deg: far faster than first order between 1 and 0.5 ms, where its
    # extra step of delay brings this stiff loop, K_D h / M near 2, close to its stability limit,
    # then about 1.2 to 2); Gauss-Seidel's difference (4.9e-5 to 1.1e-5 deg) is set by the 53 us
    # electrical lag it removes, and shrinks slowly until h is well below L/R
    assert np.all(np.diff(gs) < 0) and np.all(np.diff(jac) < 0), (gs, jac)
    assert np.all(jac[:-1] / jac[1:] >= steps[:-1] / steps[1:]), jac
