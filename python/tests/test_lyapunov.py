"""gain_condition (30) and lyapunov (26) from Python."""

from __future__ import annotations

import numpy as np
import pytest

import clutch
from clutch import Gains, Params


def test_paper_gains_fail_the_condition_by_three_orders() -> None:
    # clutch-observer's README: with Table IV gains, (30) fails by about three orders of
    # magnitude; the best alpha = K theta_max needs l_y > 2 K theta_max / l_v ~ 1.0e4 1/s.
    c = clutch.gain_condition(Params(), Gains())
    assert not c.holds and c.alpha == c.best_alpha == c.k_theta
    assert c.required_l_y == pytest.approx(2 * c.k_theta / 2000.0)
    assert 0.9e4 < c.required_l_y < 1.1e4 and 5e-4 < c.margin < 2e-3
    assert c.margin == c.l_y / c.required_l_y
    strong = clutch.gain_condition(Params(), Gains(l_y=2 * c.required_l_y))
    assert strong.holds and strong.margin == pytest.approx(2.0)
    # Any other alpha needs more.
    assert clutch.gain_condition(Params(), Gains(), alpha=c.best_alpha / 3).required_l_y > c.required_l_y


def test_lyapunov_is_zero_at_the_truth_and_positive_elsewhere(run: clutch.Run) -> None:
    p, g = Params(), Gains()
    exact = {"y_hat": run.y, "v_hat": run.v, "z_hat": run.z, "m_hat_a": run.m_a, "m_hat_b": run.m_b,
             "theta_hat_1": np.full(len(run), p.theta[0]), "theta_hat_2": np.full(len(run), p.theta[1]),
             "d_hat": np.full(len(run), p.d)}
    v0 = clutch.lyapunov(p, g, run, exact)
    assert v0 is not None and v0.shape == (len(run),) and np.all(v0 == 0.0)
    est = clutch.run_observer(clutch.Config(), run.y_meas, run.u_supp, run.u_ex)
    v = clutch.lyapunov(p, g, run, est)
    assert v is not None and np.all(v > 0.0)
    # The theta term alone: 1/2 theta~^T Gamma^-1 theta~ with Gamma = 0.1 I.
    off = dict(exact, theta_hat_1=exact["theta_hat_1"] + 1.0)
    v1 = clutch.lyapunov(p, g, run, off)
    assert v1 is not None and np.allclose(v1, 0.5 * 1.0 / 0.1, rtol=1e-12)
    # A single estimate object works too.
    e = clutch.Observer(clutch.Config(), float(run.y_meas[0])).estimate()
    first = {k: float(getattr(run, k)[0]) for k in ("y", "v", "z", "m_a", "m_b")}
    single = clutch.lyapunov(p, g, first, e)
    assert single is not None and single.shape == (1,) and single[0] == v[0]
    # Undefined without the mass injection.
    assert clutch.lyapunov(p, g.replace(l_m=0.0), run, est) is None


def test_load_curve_matches_the_design_test_vector() -> None:
    # The load test vector of docs/design.md §2.3: 2525 N at 2 mm for theta = (4, 5).
    f = clutch.load_curve(Params(), [0.0, 2e-3], (4.0, 5.0))
    assert f[0] == pytest.approx(0.0, abs=1e-9) and f[1] == pytest.approx(2525.0, abs=1e-9)
