"""cases/couette.py: the moving plate's layout, the U check and the series solution."""
import numpy as np
import pytest

from mpsflow import cases
from mpsflow.cases import couette
from mpsflow.kernels import FLUID
from mpsflow.scheme import ConfigError, RunParams

U, NU, L = 0.01, 1e-3, 0.012


def test_layout_top_plate_particles_carry_U_bottom_ones_rest():
    lay = cases.build(RunParams(case="couette", spacing=1e-3, case_options={"U": 0.02}))
    np.testing.assert_allclose(lay.layer_y, np.arange(1, 12) * 1e-3, rtol=1e-12)
    bnd = lay.kind != FLUID
    top = bnd & (lay.y >= L - 1e-12)
    assert top.sum() == 36 and np.all(lay.wall_u[top] == 0.02)
    assert np.all(lay.wall_u[~top] == 0.0)
    assert lay.has_top_wall


@pytest.mark.parametrize("U_bad,match", [(-0.01, r"couette\.U=-0\.01 must be > 0"),
                                         (0.0, r"couette\.U=0\.0 must be > 0"),
                                         ("fast", r"couette\.U='fast' must be a number")])
def test_bad_U_is_refused_naming_the_key(U_bad, match):
    with pytest.raises(ConfigError, match=match):
        RunParams(case="couette", case_options={"U": U_bad})


def test_unknown_parameter_lists_the_allowed_ones():
    with pytest.raises(ConfigError, match=r"unknown couette parameter 'V'; allowed: \['U'\]"):
        RunParams(case="couette", case_options={"V": 1.0})


def test_spacing_must_divide_L():
    with pytest.raises(ConfigError, match="does not divide L="):
        RunParams(case="couette", spacing=7e-4)


def test_series_meets_the_plates_and_tends_to_the_linear_profile():
    y = np.linspace(0.0, L, 13)
    for t in (1e-4, 0.003, 0.05):
        v = couette.velocity(y, t, U, NU, L)
        assert v[0] == pytest.approx(0.0, abs=1e-12 * U)
        assert v[-1] == pytest.approx(U, rel=1e-10)
        assert np.all(np.diff(v) >= -1e-15)
    np.testing.assert_allclose(couette.velocity(y, 0.6, U, NU, L), U * y / L, rtol=1e-12,
                               atol=1e-15)
    np.testing.assert_array_equal(couette.velocity(y[:-1], 0.0, U, NU, L), 0.0)


def test_image_and_fourier_forms_agree_at_the_switch():
    y = np.linspace(0.0, L, 25)
    t = couette._IMAGES * L * L / NU
    below = couette.velocity(y, t * (1 - 1e-12), U, NU, L)
    above = couette.velocity(y, t, U, NU, L)
    np.testing.assert_allclose(below, above, rtol=0, atol=1e-12 * U)


def test_series_solves_the_diffusion_equation():
    """dv/dt = nu d2v/dy2 by central differences, rtol 1e-4 of the terms."""
    y = np.linspace(0.002, 0.010, 9)
    for t in (0.002, 0.01):
        h, k = 1e-5, 1e-6
        dvdt = (couette.velocity(y, t + k, U, NU, L) - couette.velocity(y, t - k, U, NU, L)) / (2 * k)
        d2v = (couette.velocity(y + h, t, U, NU, L) - 2 * couette.velocity(y, t, U, NU, L)
               + couette.velocity(y - h, t, U, NU, L)) / h**2
        np.testing.assert_allclose(dvdt, NU * d2v, rtol=1e-4, atol=1e-4 * np.abs(dvdt).max())


def test_the_case_has_no_inclination_and_no_body_force():
    prm = RunParams(case="couette")
    assert prm.force == (0.0, 0.0) and not couette.CASE.inclined
    assert couette.CASE.options(prm) == {"U": 0.01}
