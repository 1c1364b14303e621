"""mpsflow.study on synthetic run files of the contract's shape: analyse -> collect -> tables."""
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import xarray as xr

sys.path.insert(0, str(Path(__file__).parent / "workflow"))
from synthetic import synthetic_run  # noqa: E402

from mpsflow import io  # noqa: E402
from mpsflow.study import analyse_run, collect, tables  # noqa: E402

T_END = {"poiseuille": 0.6, "falling_film": 0.4}


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Synthetic runs written to and read back from netCDF (as the pipeline does)."""
    d = tmp_path_factory.mktemp("runs")
    out = {}
    for case in ("poiseuille", "falling_film"):
        for angle in (2.0, 5.0):
            for spacing in (0.0005, 0.001):
                ds = synthetic_run(case, angle, spacing, T_END[case], 0.02,
                                   damping=0.2 * spacing / 0.001)
                path = io.write_netcdf_atomic(ds, d / f"{case}_{angle:g}_{spacing:g}.nc")
                out[(case, angle, spacing)] = xr.load_dataset(path)
    return out


@pytest.fixture(scope="module")
def analyses(runs):
    return {k: analyse_run(r, T_END[k[0]], T_END[k[0]] / 2) for k, r in runs.items()}


def test_analyse_recovers_damping(analyses):
    for (case, angle, spacing), an in analyses.items():
        expect = 0.2 * spacing / 0.001
        np.testing.assert_allclose(an["delta_nu_rel"].values, expect, rtol=2e-3, atol=2e-4)
        assert (an["delta_nu_at_bound"].values == 0).all()
        assert (an["error_pct"].values > 0).all()
        assert an["error_pct"].attrs["units"] == "%"
        assert an["delta_nu"].attrs["units"] == "m2 s-1"
        assert list(an["comparison"].values) == ["snapshot", "mean"]
        assert an["vx_sim"].dims == ("comparison", "eta")
        assert an["eta"].size == 51
        assert an.coords["case"].item() == case


def test_analyse_exact_run_has_zero_error():
    ds = synthetic_run("poiseuille", 5.0, 0.001, 0.4, 0.02)
    an = analyse_run(ds, 0.4, 0.2)
    assert np.all(an["error_pct"].values < 1e-8)
    np.testing.assert_allclose(an["delta_nu"].values, 0.0, atol=1e-9)
    # on the eta grid the simulated profile matches the series up to interpolation error
    sim, ex = an["vx_sim"].sel(comparison="snapshot"), an["vx_exact"].sel(comparison="snapshot")
    assert float(abs(sim - ex).max()) < 0.02 * float(ex.max())


def test_compare_time_must_be_output_time(runs):
    run = runs[("poiseuille", 2.0, 0.001)]
    with pytest.raises(ValueError, match="not an output time"):
        analyse_run(run, 0.305, 0.1)
    with pytest.raises(ValueError, match="past the end"):
        analyse_run(run, 10.0, 0.1)
    with pytest.raises(ValueError, match="before the first output"):
        analyse_run(run, 0.2, 0.5)


def test_collect_dims_and_attrs(analyses, tmp_path):
    summary = collect(list(analyses.values()), config={"test": 1})
    assert summary["error_pct"].dims == ("case", "angle", "spacing", "comparison")
    assert summary["vx_sim"].dims == ("case", "angle", "spacing", "comparison", "eta")
    assert summary["probe_vx_sim"].dims == ("case", "angle", "spacing", "time")
    assert list(summary["case"].values) == ["poiseuille", "falling_film"]
    assert list(summary["spacing"].values) == [0.0005, 0.001]
    for v in ("error_pct", "mse", "delta_nu", "delta_nu_rel", "delta_nu_at_bound", "vx_sim",
              "vx_exact"):
        assert "long_name" in summary[v].attrs
    for v in ("error_pct", "mse", "delta_nu", "delta_nu_rel", "vx_sim"):
        assert "units" in summary[v].attrs
    for a in ("Conventions", "mpsflow_version", "git_commit", "config"):
        assert a in summary.attrs
    assert "convergence_order" in summary
    # the film probe history is shorter than the channel's: padded with NaN
    film = summary["probe_vx_sim"].sel(case="falling_film", angle=2.0, spacing=0.001)
    assert np.isnan(film.sel(time=0.6)).item() and np.isfinite(film.sel(time=0.4)).item()
    path = io.write_netcdf_atomic(summary, tmp_path / "summary.nc")
    back = xr.load_dataset(path)
    assert back["delta_nu_at_bound"].dtype == np.int8
    assert back["run_config"].sel(case="poiseuille", angle=2.0, spacing=0.001).item().startswith("{")
    with pytest.raises(ValueError, match="duplicate"):
        collect(list(analyses.values())[:2] * 2)


def test_tables(analyses, tmp_path):
    summary = collect(list(analyses.values()))
    paths = tables(summary, tmp_path / "tables")
    names = sorted(p.name for p in paths)
    assert names == ["delta_nu.csv", "delta_nu_at_bound.csv", "delta_nu_rel.csv", "error_pct.csv"]
    err = pd.read_csv(tmp_path / "tables" / "error_pct.csv")
    assert list(err.columns) == ["case", "comparison", "angle", "spacing=0.0005 m", "spacing=0.001 m"]
    assert len(err) == 2 * 2 * 2
    row = err[(err.case == "falling_film") & (err.comparison == "mean") & (err.angle == 5)]
    expect = summary["error_pct"].sel(case="falling_film", comparison="mean", angle=5.0,
                                      spacing=0.001).item()
    assert row["spacing=0.001 m"].item() == pytest.approx(expect, rel=1e-3)
    dn = pd.read_csv(tmp_path / "tables" / "delta_nu.csv")
    assert np.isfinite(dn.iloc[:, 3:].to_numpy()).all()


def test_collect_extra_dims(runs):
    """The ablation shape: extra labelled dims (variant, normal_gravity_scale)."""
    ans = []
    for variant in ("paper", "pmin"):
        for key in [("poiseuille", 2.0, 0.001), ("poiseuille", 5.0, 0.001)]:
            ans.append(analyse_run(runs[key], 0.6, 0.2, labels={"variant": variant}))
    s = collect(ans, dims=("variant", "normal_gravity_scale", "case", "angle", "spacing"))
    assert s["error_pct"].dims == ("variant", "normal_gravity_scale", "case", "angle",
                                   "spacing", "comparison")
    assert list(s["variant"].values) == ["paper", "pmin"]


def test_plots(analyses, tmp_path):
    from mpsflow.plots import FIGURES, make_figures

    summary = collect(list(analyses.values()))
    paths = make_figures(summary, tmp_path)
    assert len(paths) == 2 * len(FIGURES)
    for p in paths:
        assert p.stat().st_size > 10_000
