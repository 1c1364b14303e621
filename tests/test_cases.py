"""cases.py: the particle layouts of the two cases (paper §2.2.1, §4)."""
import numpy as np
import pytest

from mpsflow.cases import build
from mpsflow.kernels import DUMMY, FLUID, WALL
from mpsflow.scheme import RunParams


@pytest.mark.parametrize("case, fluid_layers, walls", [("poiseuille", 11, 2),
                                                       ("falling_film", 12, 1)])
def test_layout_counts_and_wall_positions(case, fluid_layers, walls):
    """12 mm across at l0 = 1 mm, 12 columns: channel fluid layers at y = j l0, j = 1..11,
    between plates at 0 and L; film layers j = 1..12 over one plate; each plate one wall layer
    on the plate and two dummy layers beyond it."""
    l0, L = 1e-3, 0.012
    lay = build(RunParams(case=case, spacing=l0))
    nx = 12
    assert lay.counts == {"n_fluid": fluid_layers * nx, "n_wall": walls * nx,
                          "n_dummy": 2 * walls * nx}
    fluid = lay.kind == FLUID
    np.testing.assert_allclose(np.unique(lay.y[fluid]), np.arange(1, fluid_layers + 1) * l0,
                               rtol=0, atol=1e-15)
    np.testing.assert_allclose(lay.layer_y, np.arange(1, fluid_layers + 1) * l0, rtol=0,
                               atol=1e-15)
    np.testing.assert_allclose(np.unique(lay.x), (np.arange(nx) + 0.5) * l0, rtol=0, atol=1e-15)
    wall_y = np.unique(lay.y[lay.kind == WALL])
    dummy_y = np.unique(lay.y[lay.kind == DUMMY])
    bottom = lay.normal == 1.0
    assert np.all(lay.plane[~fluid & bottom] == 0.0)
    if walls == 2:
        np.testing.assert_allclose(wall_y, [0.0, L], rtol=0, atol=1e-15)
        np.testing.assert_allclose(dummy_y, [-2 * l0, -l0, L + l0, L + 2 * l0], rtol=0,
                                   atol=1e-15)
        assert np.all(lay.plane[lay.normal == -1.0] == L) and lay.has_top_wall
        assert lay.y_high == L
    else:
        np.testing.assert_allclose(wall_y, [0.0], rtol=0, atol=1e-15)
        np.testing.assert_allclose(dummy_y, [-2 * l0, -l0], rtol=0, atol=1e-15)
        assert not lay.has_top_wall and lay.y_high == 2 * L
    assert np.all(np.isnan(lay.plane[fluid])) and np.all(lay.normal[fluid] == 0.0)
    assert lay.y_low == 0.0 and lay.Lx == 0.012


def test_perturbation_moves_only_fluid_particles_within_its_amplitude_and_keeps_x_in_the_box():
    prm = RunParams(case="falling_film", spacing=1e-3, perturbation=0.2, seed=7)
    base, moved = build(RunParams(case="falling_film", spacing=1e-3)), build(prm)
    fluid = base.kind == FLUID
    assert np.array_equal(base.y[~fluid], moved.y[~fluid])
    assert np.array_equal(base.x[~fluid], moved.x[~fluid])
    dy = moved.y[fluid] - base.y[fluid]
    dx = (moved.x[fluid] - base.x[fluid] + 0.006) % 0.012 - 0.006
    assert 0 < np.abs(dy).max() <= 0.2e-3 and 0 < np.abs(dx).max() <= 0.2e-3
    assert np.all((moved.x >= 0) & (moved.x < 0.012))
    assert np.array_equal(build(prm).x, moved.x)  # the seed fixes it
