"""cases/poiseuille.py: the channel's layout, its run checks and its reference."""
import numpy as np
import pytest

from mpsflow import cases
from mpsflow.cases import poiseuille
from mpsflow.kernels import DUMMY, FLUID, WALL
from mpsflow.scheme import ConfigError, RunParams

CASE = poiseuille.CASE


def test_layout_fluid_layers_between_two_plates_with_two_dummy_layers_each():
    prm = RunParams(case="poiseuille", spacing=1e-3)
    lay = cases.build(prm)
    np.testing.assert_array_equal(lay.layer_y, np.arange(1, 12) * 1e-3)
    walls = np.unique(lay.y[lay.kind == WALL])
    np.testing.assert_allclose(walls, [0.0, 0.012], rtol=0, atol=1e-15)
    np.testing.assert_allclose(np.unique(lay.y[lay.kind == DUMMY]),
                               [-2e-3, -1e-3, 0.013, 0.014], rtol=1e-12)
    assert lay.counts == {"n_fluid": 11 * 12, "n_wall": 24, "n_dummy": 48}
    assert lay.has_top_wall and lay.wall_u is None and (lay.y_low, lay.y_high) == (0.0, 0.012)
    assert np.all(lay.normal[(lay.kind != FLUID) & (lay.y > 0.006)] == -1.0)


@pytest.mark.parametrize("opts,key,names", [
    ({"spacing": 7e-4}, "spacing", "does not divide L=0.012"),
    ({"angle": 90.0}, "angle", "must lie in (0.0, 90.0)"),
    ({"angle": 0.0}, "angle", "must lie in (0.0, 90.0)"),
    ({"spacing": 4e-3}, "spacing", "3 particle layers across L=0.012; at least 4"),
    ({"periodic_length": 0.0125}, "spacing", "does not divide periodic_length=0.0125"),
])
def test_run_checks_name_the_key(opts, key, names):
    with pytest.raises(ConfigError) as err:
        RunParams(case="poiseuille", **opts)
    assert err.value.key == key and names in str(err.value), str(err.value)


def test_reference_is_the_series_solution_steady_parabola_and_probe_is_the_centre():
    F, nu, L = 0.855, 1e-3, 0.012
    y = np.linspace(0.0, L, 7)
    np.testing.assert_allclose(CASE.solution(y, 50.0, F, nu, L), F / (2 * nu) * y * (L - y),
                               rtol=1e-10, atol=1e-14)
    assert CASE.steady_max(F, nu, L) == pytest.approx(F * L * L / (8 * nu), rel=1e-12)
    y_nom = np.arange(1, 12) * 1e-3
    assert CASE.probe(y_nom, L) == 5 and CASE.top_wall and not CASE.surface_rule
    assert CASE.run_length(RunParams(case="poiseuille")) == 0.012


def test_force_is_the_inclined_plates():
    fx, fy = RunParams(case="poiseuille", angle=30.0).force
    assert (fx, fy) == pytest.approx((9.81 * 0.5, -9.81 * np.cos(np.pi / 6)), rel=1e-12)
