"""mpsflow.summary: per-run synthetic_analyses stacked into the summary."""
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

sys.path.insert(0, str(Path(__file__).parent / "workflow"))

from mpsflow import io  # noqa: E402
from mpsflow.analysis import analyse_run  # noqa: E402
from mpsflow.summary import collect  # noqa: E402


def test_collect_dims_and_attrs(synthetic_analyses, tmp_path):
    summary = collect(list(synthetic_analyses.values()), config={"test": 1})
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
        collect(list(synthetic_analyses.values())[:2] * 2)

def test_collect_extra_dims(synthetic_runs):
    """The ablation shape: extra labelled dims (variant, normal_gravity_scale)."""
    ans = []
    for variant in ("paper", "pmin"):
        for key in [("poiseuille", 2.0, 0.001), ("poiseuille", 5.0, 0.001)]:
            ans.append(analyse_run(synthetic_runs[key], 0.6, 0.2, labels={"variant": variant}))
    s = collect(ans, dims=("variant", "normal_gravity_scale", "case", "angle", "spacing"))
    assert s["error_pct"].dims == ("variant", "normal_gravity_scale", "case", "angle",
                                   "spacing", "comparison")
    assert list(s["variant"].values) == ["paper", "pmin"]
