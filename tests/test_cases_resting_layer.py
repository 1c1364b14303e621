"""cases/resting_layer.py: the layer's layout, the H check, the hydrostatic reference and the
recorded pressure error."""
import numpy as np
import pytest

from mpsflow import cases
from mpsflow.cases import resting_layer
from mpsflow.scheme import ConfigError, RunParams


def test_layout_is_H_over_l0_layers_with_a_free_surface():
    lay = cases.build(RunParams(case="resting_layer", spacing=1e-3,
                                case_options={"H": 0.008}))
    np.testing.assert_allclose(lay.layer_y, np.arange(1, 9) * 1e-3, rtol=1e-12)
    assert not lay.has_top_wall and lay.y_high == pytest.approx(0.016, rel=1e-12)


@pytest.mark.parametrize("opts,match", [
    ({"case_options": {"H": -0.01}}, r"resting_layer\.H=-0\.01 must be > 0"),
    ({"spacing": 7e-4}, r"spacing=0\.0007 does not divide resting_layer\.H=0\.012"),
    ({"case_options": {"H": 0.002}}, r"2 particle layers across resting_layer\.H"),
])
def test_bad_settings_are_refused_naming_the_key(opts, match):
    with pytest.raises(ConfigError, match=match):
        RunParams(case="resting_layer", **opts)


def test_force_is_full_gravity_normal_to_the_plate():
    assert RunParams(case="resting_layer", g=9.81).force == (0.0, -9.81)


def test_hydrostatic_reference():
    y = np.array([0.0, 0.006, 0.012])
    np.testing.assert_allclose(resting_layer.hydrostatic(y, 0.012, 1000.0, 9.81),
                               [117.72, 58.86, 0.0], rtol=1e-12, atol=1e-12)


def test_a_short_run_records_the_spurious_speed_and_the_pressure_error():
    """1 mm, 0.05 s, the paper scheme: the recorded series exist at every output, the pressure
    error is below 10 % of rho g H (at t = 0, with P = 0, it is 58 %) and the fluid stays
    slower than 1 cm/s (sqrt(g H) = 0.34 m/s)."""
    from mpsflow.solver import Simulation

    prm = RunParams(case="resting_layer", spacing=1e-3, t_end=0.05, output_interval=0.01)
    sim = Simulation(prm)
    ds = sim.run().to_dataset(sim)
    assert ds["p_error_rms"].shape == (6,) and ds["u_rms"].shape == (6,)
    assert ds["p_error_rms"].values[0] == pytest.approx(0.58, abs=0.02)
    assert np.all(ds["p_error_rms"].values[1:] < 0.10)
    assert np.all(ds["u_max"].values < 0.01)
    assert ds.attrs["H"] == 0.012 and "angle" not in ds.attrs
    res = resting_layer.analyse(ds)
    assert float(res["u_max"]) == pytest.approx(ds["u_max"].values[1:].max(), rel=1e-12)
