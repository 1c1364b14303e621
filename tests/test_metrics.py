"""Unit tests of mpsflow.metrics: error measures and the delta-nu fit."""
import numpy as np
import pytest

from mpsflow.analytic import falling_film, poiseuille
from mpsflow.metrics import fit_delta_nu, fit_order, mse, nrmse_pct

L, NU = 0.012, 1e-3
Y = np.arange(1, 12) * 0.001


def test_nrmse_of_exact_is_zero():
    v = poiseuille(Y, 5.0, 0.855, NU, L)
    assert nrmse_pct(v, v) == 0.0
    assert mse(v, v) == 0.0


def test_nrmse_definition():
    v = poiseuille(Y, 5.0, 0.855, NU, L)
    sim = v + 0.01 * v.max()  # uniform offset of 1 % of the maximum
    assert nrmse_pct(sim, v) == pytest.approx(1.0, rel=1e-12)
    assert mse(sim, v) == pytest.approx((0.01 * v.max()) ** 2, rel=1e-12)


def test_nan_layers_ignored():
    v = poiseuille(Y, 5.0, 0.855, NU, L)
    sim = v * 1.02
    sim_nan = sim.copy()
    sim_nan[3] = np.nan
    keep = np.ones(Y.size, bool)
    keep[3] = False
    assert nrmse_pct(sim_nan, v) == pytest.approx(nrmse_pct(sim[keep], v[keep]))
    assert np.isnan(nrmse_pct(np.full(3, np.nan), np.ones(3)))


@pytest.mark.parametrize("case,sol,t", [("poiseuille", poiseuille, 5.0),
                                        ("falling_film", falling_film, 1.5),
                                        ("poiseuille", poiseuille, 0.05)])
def test_fit_recovers_viscosity(case, sol, t):
    F = 0.855
    v = sol(Y, t, F, NU * 1.3, L)
    fit = fit_delta_nu(Y, v, t, F, NU, L, case=case)
    assert fit.nu_fit == pytest.approx(1.3 * NU, rel=1e-4)
    assert fit.delta_nu == pytest.approx(0.3 * NU, rel=1e-3)
    assert fit.delta_nu_rel == pytest.approx(0.3, rel=1e-3)
    assert not fit.at_bound


def test_fit_time_averaged():
    F = 0.342
    t = np.linspace(0.05, 0.3, 26)[:, None]
    ymat = np.broadcast_to(Y, (t.size, Y.size))
    vbar = poiseuille(ymat, t, F, 0.8 * NU, L).mean(axis=0)
    fit = fit_delta_nu(ymat, vbar, t, F, NU, L)
    assert fit.nu_fit == pytest.approx(0.8 * NU, rel=1e-4)


def test_fit_flags_bound():
    F = 0.855
    stopped = np.zeros(Y.size)  # a flow that stopped: the best fit is "infinitely viscous"
    fit = fit_delta_nu(Y, stopped, 5.0, F, NU, L, bounds=(0.1, 10.0))
    assert fit.at_bound
    assert fit.nu_fit == pytest.approx(10 * NU, rel=1e-3)
    fast = poiseuille(Y, 5.0, F, NU / 20, L)
    fit = fit_delta_nu(Y, fast, 5.0, F, NU, L, bounds=(0.1, 10.0))
    assert fit.at_bound and fit.nu_fit == pytest.approx(0.1 * NU, rel=1e-3)


def test_fit_bad_bounds():
    with pytest.raises(ValueError):
        fit_delta_nu(Y, Y, 5.0, 1.0, NU, L, bounds=(2.0, 3.0))


def test_fit_order_recovers_slope():
    dx = np.array([0.0002, 0.0005, 0.0008, 0.001])
    p, C = fit_order(dx, 3.0 * dx**1.5)
    assert p == pytest.approx(1.5)
    assert C == pytest.approx(3.0)
    assert np.isnan(fit_order([0.001], [1.0])[0])
    assert np.isnan(fit_order([0.001, 0.002], [np.nan, 1.0])[0])


def test_three_error_measures_of_a_uniformly_scaled_profile():
    """A profile uniformly 5 % fast: rel L2 reads 5 %, NRMSE 5 % x RMS/max, MSE/max^2 its square."""
    from mpsflow.metrics import mse_max2_pct, nrmse_pct, rel_l2_pct

    y = np.linspace(0.0, 1.0, 13)[1:-1]
    exact = 4 * y * (1 - y)
    sim = 1.05 * exact
    ratio = np.sqrt(np.mean(exact ** 2)) / exact.max()
    assert rel_l2_pct(sim, exact) == pytest.approx(5.0, rel=1e-12)
    assert nrmse_pct(sim, exact) == pytest.approx(5.0 * ratio, rel=1e-12)
    assert mse_max2_pct(sim, exact) == pytest.approx((5.0 * ratio) ** 2 / 100, rel=1e-12)
    assert np.isnan(rel_l2_pct(sim, np.zeros_like(exact)))
    assert np.isnan(mse_max2_pct([np.nan], [1.0]))
