import numpy as np
import pytest

from mpsflow.analytic import falling_film, poiseuille, steady_max

L, NU, F = 0.012, 1e-3, 0.855


@pytest.mark.parametrize("sol,width", [(poiseuille, L), (falling_film, 2 * L)])
def test_initial_condition_and_no_slip(sol, width):
    y = np.linspace(0, L, 41)
    assert np.all(sol(y, 0.0, F, NU, L) == 0.0)
    t = np.array([1e-6, 1e-3, 0.01, 0.1, 1.0])
    v = sol(0.0, t, F, NU, L)
    np.testing.assert_allclose(v, 0.0, atol=1e-12 * steady_max("poiseuille", F, NU, L))


def test_steady_parabolas():
    y = np.linspace(0, L, 41)
    np.testing.assert_allclose(poiseuille(y, 50.0, F, NU, L), F / (2 * NU) * y * (L - y),
                               rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(falling_film(y, 50.0, F, NU, L), F / (2 * NU) * y * (2 * L - y),
                               rtol=1e-12, atol=1e-15)
    assert falling_film(L, 50.0, F, NU, L) == pytest.approx(steady_max("falling_film", F, NU, L))
    assert poiseuille(L / 2, 50.0, F, NU, L) == pytest.approx(steady_max("poiseuille", F, NU, L))


@pytest.mark.parametrize("sol", [poiseuille, falling_film])
@pytest.mark.parametrize("t", [2e-4, 5e-3, 0.03, 0.2])
def test_satisfies_the_pde(sol, t):
    y = np.linspace(0.1 * L, 0.9 * L, 9)
    h, k = 1e-5 * L, 1e-4 * t
    vt = (sol(y, t + k, F, NU, L) - sol(y, t - k, F, NU, L)) / (2 * k)
    vyy = (sol(y + h, t, F, NU, L) - 2 * sol(y, t, F, NU, L) + sol(y - h, t, F, NU, L)) / h**2
    scale = F
    np.testing.assert_allclose(vt, NU * vyy + F, atol=2e-4 * scale)


def test_film_has_no_shear_at_surface():
    h = 1e-7
    for t in (0.01, 0.1, 1.0):
        dv = (falling_film(L + h, t, F, NU, L) - falling_film(L - h, t, F, NU, L)) / (2 * h)
        assert abs(dv) < 1e-6 * F * L / NU


@pytest.mark.parametrize("t", [0.0, 1e-9, 1e-6, 1.4e-4, 1e-3, 0.1, 5.0])
def test_converged_to_1e_10(t):
    """Series and short-time form agree at the switch; the sum is converged to 1e-10 relative."""
    y = np.linspace(0, L, 25)
    v = poiseuille(y, t, F, NU, L)
    vmax = max(np.abs(v).max(), 1e-300)
    # reference: many more terms of the series (mpmath-free check), valid for t > 0
    if t > 0:
        k = np.arange(1, 40001, 2, dtype=float)[None, :]
        tau = NU * t / L**2
        if tau >= 1e-3:
            ref = F / (2 * NU) * y * (L - y) - (4 * F * L**2 / (NU * np.pi**3 * k**3)
                  * np.sin(np.pi * y[:, None] * k / L) * np.exp(-k**2 * np.pi**2 * tau)).sum(1)
            np.testing.assert_allclose(v, ref, rtol=0, atol=1e-10 * vmax)
        else:
            # short times: the interior moves as a rigid body, v = F t, to 1e-10
            mid = (y > 0.25 * L) & (y < 0.75 * L)
            np.testing.assert_allclose(v[mid], F * t, rtol=1e-10)


def test_short_time_form_matches_series_at_the_switch():
    tau = 1e-3
    t = tau * L**2 / NU
    y = np.linspace(0, L, 51)
    below = poiseuille(y, t * (1 - 1e-13), F, NU, L)
    above = poiseuille(y, t, F, NU, L)
    np.testing.assert_allclose(below, above, atol=1e-10 * above.max())


def test_bad_arguments():
    with pytest.raises(ValueError, match="nu"):
        poiseuille(0.0, 1.0, F, -1.0, L)
    with pytest.raises(ValueError, match="t must"):
        poiseuille(0.0, -1.0, F, NU, L)
    with pytest.raises(ValueError, match="case"):
        steady_max("no_such_flow", F, NU, L)
