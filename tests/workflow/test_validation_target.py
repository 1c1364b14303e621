"""`snakemake validation`: the flows beyond the paper at a tiny setting (workflow/rules/
validation.smk): one run per preset x spacing x flow, results/validation.nc, a table and a
figure per flow; and the reference target takes the validation tables when the config has
validation cases."""
import numpy as np
import pandas as pd
import pytest
import xarray as xr
import yaml

from conftest import QUICK, snakemake, solver_cli_available

TINY = {
    "cases": ["couette", "resting_layer", "dam_break"],
    "presets": ["paper", "consistent"],
    "spacings": [0.001],
    "couette": {"U": 0.01, "t_end": 0.02, "output_interval": 0.001},
    "resting_layer": {"H": 0.006, "t_end": 0.02, "output_interval": 0.01},
    "dam_break": {"a": 0.05, "tank_width": 0.2, "tank_height": 0.15, "nu": 1.0e-6,
                  "spacings": [0.01], "t_end": 0.05, "output_interval": 0.01,
                  "snapshot_interval": 0.05, "scheme": {"collision": True, "gradient": "pmin"},
                  "twins": [{"ppe_rtol": 1.0e-9}]},
}


@pytest.fixture(scope="module")
def validation_results(tmp_path_factory):
    ok, why = solver_cli_available()
    if not ok:
        pytest.skip(why)
    wd = tmp_path_factory.mktemp("validation")
    cfg = yaml.safe_load(QUICK.read_text())
    cfg["validation"] = TINY
    conf = wd / "validation.yaml"
    conf.write_text(yaml.safe_dump(cfg))
    res = snakemake(wd, "validation", "-j2", configfile=conf)
    assert res.returncode == 0, res.stderr[-3000:]
    return wd, conf


def test_runs_collection_tables_and_figures(validation_results):
    wd, _ = validation_results
    for preset in TINY["presets"]:
        for case, spacing in (("couette", "0.001"), ("resting_layer", "0.001"),
                              ("dam_break", "0.01")):
            assert (wd / f"results/validation/runs/{preset}/{case}/dx{spacing}.nc").exists()
            assert (wd / f"logs/validation/simulate/{preset}/{case}/dx{spacing}.log").exists()
        # the dam break's twin (a tighter ppe_rtol) and the spread it gives
        assert (wd / f"results/validation/twins/{preset}/dam_break/dx0.01/twin0.nc").exists()
    with xr.open_dataset(wd / "results/validation/twins/paper/dam_break/dx0.01/twin0.nc") as tw:
        assert '"ppe_rtol": 1e-09' in tw.attrs["config"]
    with xr.open_dataset(wd / "results/validation.nc") as ds:
        assert ds.attrs["cases"].split() == TINY["cases"]
        assert ds.attrs["n_runs"] == 6 + 2
        assert "dam_break_Z_error_rms_spread" in ds and "couette_steady_error_pct_spread" not in ds
        assert "dam_break_particle_steps_per_s_spread" not in ds
        assert ds.attrs["run_git_commits"] and ds.attrs["run_hosts"]
        assert list(ds["preset"].values) == TINY["presets"]
        unexplained = [v for v in ds.variables if not ds[v].attrs.get("long_name")]
        assert unexplained == []
    for case in TINY["cases"]:
        df = pd.read_csv(wd / f"results/tables/validation_{case}.csv")
        assert list(df["preset"]) == TINY["presets"]
        spread = [c for c in df.columns if "_spread" in c]
        assert bool(spread) == (case == "dam_break")
        assert (df[spread] >= 0).all().all()
        assert (wd / f"results/figures/validation_{case}.png").stat().st_size > 5000


def test_the_flows_stay_near_their_references(validation_results):
    """Loose physical bounds a broken solver or analysis would miss: Couette within a few %
    of the series at every transient time, the resting layer nearly still, the dam-break front
    advanced and no particle out of the tank."""
    wd, _ = validation_results
    cou = pd.read_csv(wd / "results/tables/validation_couette.csv")
    transient = cou[[c for c in cou.columns if c.startswith("transient_error_pct")]]
    assert transient.shape[1] == 4
    assert np.all(np.isfinite(transient.values)) and np.all(transient.values < 5.0)
    rest = pd.read_csv(wd / "results/tables/validation_resting_layer.csv")
    assert np.all(rest["u_max"] < 1e-2) and np.all(rest["p_error_rms"] < 0.5)
    dam = pd.read_csv(wd / "results/tables/validation_dam_break.csv")
    assert np.all(dam["n_outside_max"] == 0)
    assert np.all(dam["steps"] > 0) and np.all(dam["n_particles"] > 0)
    with xr.open_dataset(wd / "results/validation.nc") as ds:
        front = ds["dam_break_Z"].sel(spacing=0.01)
        assert np.all(front.isel(dam_break_time=-1) > front.isel(dam_break_time=0))


def test_reference_takes_the_validation_tables(validation_results):
    wd, conf = validation_results
    res = snakemake(wd, "-n", "reference", configfile=conf)
    assert res.returncode == 0, res.stderr[-3000:]
    assert "docs/results/tables/validation_couette.csv" in res.stdout + res.stderr
