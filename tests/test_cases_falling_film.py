"""cases/falling_film.py: the film's layout, its surface rule and its reference."""
import numpy as np
import pytest

from mpsflow import cases
from mpsflow.cases import falling_film
from mpsflow.kernels import WALL
from mpsflow.scheme import ConfigError, RunParams

CASE = falling_film.CASE


def test_layout_fluid_layers_up_to_L_with_a_free_surface():
    lay = cases.build(RunParams(case="falling_film", spacing=5e-4))
    np.testing.assert_allclose(lay.layer_y, np.arange(1, 25) * 5e-4, rtol=1e-12)
    np.testing.assert_array_equal(np.unique(lay.y[lay.kind == WALL]), [0.0])
    assert not lay.has_top_wall and lay.y_high == pytest.approx(0.024, rel=1e-12)
    assert lay.ymax == pytest.approx(0.024 + 1.5e-3, rel=1e-12)


def test_spacing_that_does_not_divide_L_is_refused_naming_L():
    with pytest.raises(ConfigError, match=r"does not divide L=") as err:
        RunParams(case="falling_film", spacing=9e-4)
    assert err.value.key == "spacing"


def test_reference_is_half_a_channel_and_the_surface_rule_holds():
    F, nu, L = 0.855, 1e-3, 0.0125
    y = np.linspace(0.0, L, 9)
    np.testing.assert_allclose(CASE.solution(y, 50.0, F, nu, L), F / (2 * nu) * y * (2 * L - y),
                               rtol=1e-10, atol=1e-14)
    assert CASE.steady_max(F, nu, L) == pytest.approx(F * L * L / (2 * nu), rel=1e-12)
    assert CASE.surface_rule and not CASE.top_wall
    assert CASE.probe(np.arange(1, 13) * 1e-3, 0.012) == 11
