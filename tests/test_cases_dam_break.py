"""cases/dam_break.py: the closed tank's layout, its checks and the surge-front data."""
import numpy as np
import pytest
import xarray as xr

from mpsflow import cases
from mpsflow.cases import dam_break
from mpsflow.kernels import DUMMY, FLUID, WALL
from mpsflow.neighbours import periodic_dx
from mpsflow.scheme import ConfigError, RunParams, Scheme, check_compatible

L0 = 0.0073  # a / 20


def test_layout_column_walls_and_corners():
    lay = cases.build(RunParams(case="dam_break", spacing=L0))
    fl = lay.kind == FLUID
    assert fl.sum() == 20 * 40
    x0 = 3 * L0
    np.testing.assert_allclose([lay.x[fl].min() - x0, lay.x[fl].max() - x0, lay.y[fl].max()],
                               [L0, 0.146, 0.292], rtol=1e-9)
    # walls: the bottom row 0 .. W and the two side walls up to the tank height
    assert (lay.kind == WALL).sum() == 81 + 2 * 60
    assert (lay.kind == DUMMY).sum() == 2 * 81 + 12 + 2 * 2 * 60
    assert lay.layer_y.size == 0 and lay.wall_u is None and not lay.has_top_wall


def test_no_pair_spans_the_periodic_seam():
    """The search grid is periodic in x: the tank's outermost particles on either side are
    further apart across the seam than the largest cutoff (re_factor 5 + skin 1) * l0."""
    lay = cases.build(RunParams(case="dam_break", spacing=L0))
    left = lay.x < lay.x.min() + 0.5 * L0
    right = lay.x > lay.x.max() - 0.5 * L0
    dx = abs(periodic_dx(lay.x[left].min() - lay.x[right].max(), lay.Lx))
    assert dx > 6.0 * L0
    assert dx < 0.5 * lay.Lx  # the seam is the short way round
    check_compatible(RunParams(case="dam_break", spacing=L0), Scheme())


@pytest.mark.parametrize("opts,match", [
    ({"case_options": {"a": 0.6}}, r"dam_break\.a=0\.6: the column must be narrower than the tank"),
    ({"case_options": {"a": 0.292}}, r"must fit under dam_break\.tank_height=0\.438"),
    ({"spacing": 0.005}, r"spacing=0\.005 does not divide dam_break\.a=0\.146"),
    ({"case_options": {"tank_width": 0.5}}, r"does not divide dam_break\.tank_width=0\.5"),
    ({"case_options": {"a": -0.1}}, r"dam_break\.a=-0\.1 must be > 0"),
    ({"case_options": {"height": 1.0}}, r"unknown dam_break parameter 'height'; allowed: "
                                        r"\['a', 'tank_height', 'tank_width'\]"),
])
def test_bad_geometry_is_refused_naming_the_key(opts, match):
    with pytest.raises(ConfigError, match=match):
        RunParams(case="dam_break", **{"spacing": L0, **opts})


def test_the_data_file_holds_both_columns_with_its_source():
    exp = dam_break.experiment()
    assert sorted(exp["a_inch"].unique()) == [1.125, 2.25]
    assert len(exp) == 25 and np.all(np.diff(exp[exp["a_inch"] == 2.25]["Z"]) > 0)
    from importlib import resources

    head = resources.files("mpsflow.data").joinpath(dam_break.DATA).read_text()[:600]
    assert "Martin and W. J. Moyce" in head and "Phil. Trans. R. Soc. Lond. A 244" in head


def test_analyse_scores_the_data_itself_as_no_error():
    """A run whose front follows the a = 2.25 in data exactly: error 0 there (to 1e-12), and
    the other column's error is the two data sets' own difference."""
    exp = dam_break.experiment()
    e = exp[exp["a_inch"] == 2.25]
    a, g = 0.146, 9.81
    scale = np.sqrt(2 * g / a)
    Tz = np.concatenate([[0.0], e["T"].values])
    Zz = np.concatenate([[1.0], e["Z"].values])
    t = np.union1d(np.linspace(0.0, 3.5, 71), e["T"].values) / scale  # the data times included
    run = xr.Dataset(dict(front=("time", a * np.interp(t * scale, Tz, Zz)),
                          column_height=("time", np.full(t.size, 2 * a)),
                          n_outside=("time", np.zeros(t.size))), coords=dict(time=t))
    run.attrs.update(a=a, g=g, n_fluid=800, n_wall=201, n_dummy=414, steps=10)
    res = dam_break.analyse(run)
    err = res["Z_error_rms"].sel(column="a=2.25in")
    assert float(err) == pytest.approx(0.0, abs=1e-12)
    assert 0.0 < float(res["Z_error_rms"].sel(column="a=1.125in")) < 0.3
    assert int(res["Z_points"].sel(column="a=2.25in")) == int((e["T"] <= 3.0).sum())
    np.testing.assert_allclose(res["H"].values, 1.0, rtol=1e-12)
