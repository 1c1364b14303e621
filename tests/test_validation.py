"""mpsflow.validation: the flows' analyses stacked over preset x spacing, tables, figures."""
import numpy as np
import pytest
import xarray as xr

from mpsflow import validation
from mpsflow.cases import couette


def _couette_run(spacing, scale=1.0):
    """A Couette run file whose layers follow the series solution times ``scale``."""
    L, U, nu = 0.012, 0.01, 1e-3
    y = np.arange(1, round(L / spacing)) * spacing
    t = np.round(np.arange(0, 41) * 0.001, 12)
    ym = np.broadcast_to(y, (t.size, y.size)).copy()
    vx = scale * couette.velocity(ym, t[:, None], U, nu, L)
    ds = xr.Dataset(dict(vx=(("time", "y"), vx), y_mean=(("time", "y"), ym)),
                    coords=dict(time=t, y=y))
    ds.attrs.update(case="couette", U=U, nu=nu, L=L, spacing=spacing)
    return ds


def test_collect_stacks_each_flow_over_preset_and_spacing_and_tables_it(tmp_path):
    entries = [("couette", "paper", 1e-3, _couette_run(1e-3)),
               ("couette", "paper", 5e-4, _couette_run(5e-4, 1.01)),
               ("couette", "consistent", 1e-3, _couette_run(1e-3, 0.98))]
    ds = validation.collect(entries)
    f = validation.flow(ds, "couette")
    assert f["steady_error_pct"].dims == ("preset", "spacing")
    assert float(f["steady_error_pct"].sel(preset="paper", spacing=1e-3)) == pytest.approx(
        0.0, abs=1e-10)
    # 1 % too fast everywhere: nrmse = 1 % of RMS(v) / max(v) at the last output, t = 0.04 s
    v = couette.velocity(np.arange(1, 24) * 5e-4, 0.04, 0.01, 1e-3, 0.012)
    want = 100 * 0.01 * np.sqrt(np.mean(v**2)) / v.max()
    assert float(f["steady_error_pct"].sel(preset="paper", spacing=5e-4)) == pytest.approx(
        want, rel=1e-6)
    assert np.isnan(float(f["steady_error_pct"].sel(preset="consistent", spacing=5e-4)))
    assert f.sizes["layer"] == 23 and f.sizes["t_transient"] == 4
    assert [v for v in ds.variables if not ds[v].attrs.get("long_name")] == []
    table = validation.table(ds, "couette")
    assert list(zip(table["preset"], table["spacing"])) == [
        ("paper", "0.0005"), ("paper", "0.001"), ("consistent", "0.001")]
    assert "transient_error_pct t=0.005 s" in table.columns
    paths = validation.write_tables(ds, tmp_path)
    assert [p.name for p in paths] == ["validation_couette.csv"]
    png = validation.write_figures(ds, tmp_path)[0]
    assert png.stat().st_size > 10_000


def test_a_duplicated_run_is_refused():
    run = _couette_run(1e-3)
    with pytest.raises(ValueError, match="duplicate run couette, preset paper, spacing 0.001"):
        validation.collect([("couette", "paper", 1e-3, run), ("couette", "paper", 1e-3, run)])


def test_twins_give_each_result_its_spread():
    """A run and two twins (1 % and 2 % too fast): each floating-point result of the table gets
    a ``_spread`` (max - min over the three), time series and profiles none; a twin without its
    run, or the same twin twice, is refused."""
    main, tw1, tw2 = (_couette_run(1e-3, s) for s in (1.0, 1.01, 1.02))
    ds = validation.collect([("couette", "paper", 1e-3, main)],
                            twins=[("couette", "paper", 1e-3, 0, tw1),
                                   ("couette", "paper", 1e-3, 1, tw2)])
    f = validation.flow(ds, "couette")
    alone = [validation.flow(validation.collect([("couette", "paper", 1e-3, r)]), "couette")
             for r in (main, tw1, tw2)]
    got = float(f["steady_error_pct_spread"].sel(preset="paper", spacing=1e-3))
    vals = [float(a["steady_error_pct"].sel(preset="paper", spacing=1e-3)) for a in alone]
    assert got == pytest.approx(max(vals) - min(vals), rel=1e-12) and got > 0
    assert f["transient_error_pct_spread"].dims == ("preset", "spacing", "t_transient")
    assert {v for v in f.data_vars if v.endswith("_spread")} == {  # not of series, profiles
        "steady_error_pct_spread", "transient_error_pct_spread"}
    assert ds.attrs["n_runs"] == 3
    assert "steady_error_pct_spread" in validation.table(ds, "couette").columns
    with pytest.raises(ValueError, match="twin of couette, preset consistent, spacing 0.001 "
                                         "without its run"):
        validation.collect([("couette", "paper", 1e-3, main)],
                           twins=[("couette", "consistent", 1e-3, 0, tw1)])
    with pytest.raises(ValueError, match="duplicate twin 0 of couette"):
        validation.collect([("couette", "paper", 1e-3, main)],
                           twins=[("couette", "paper", 1e-3, 0, tw1),
                                  ("couette", "paper", 1e-3, 0, tw2)])
