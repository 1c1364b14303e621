"""`snakemake particles`: the particle runs with snapshots, the damping figures and the
row-force table (workflow/rules/particles.smk); its config block is checked before any job."""
import copy

import numpy as np
import pandas as pd
import pytest
import xarray as xr
import yaml

from conftest import QUICK, snakemake, solver_cli_available

from mpsflow.particle_plots import row_force_table

TINY = {"presets": ["paper", "consistent"], "case": "poiseuille", "angle": 2, "spacing": 0.001,
        "t_end": 0.1, "output_interval": 0.01, "snapshot_interval": 0.02,
        "times": [0.02, 0.1], "rows": [1, 6], "force_window_start": 0.0}


def _config(tmp_path, particles):
    cfg = yaml.safe_load(QUICK.read_text())
    cfg["particles"] = particles
    path = tmp_path / "particles.yaml"
    path.write_text(yaml.safe_dump(cfg))
    return path


def test_particles_target(tmp_path):
    ok, why = solver_cli_available()
    if not ok:
        pytest.skip(why)
    wd = tmp_path / "wd"
    wd.mkdir()
    conf = _config(tmp_path, TINY)
    res = snakemake(wd, "particles", "-j2", configfile=conf)
    assert res.returncode == 0, res.stderr[-3000:]
    runs = {}
    for p in TINY["presets"]:
        path = wd / f"results/particles/runs/{p}/poiseuille/angle2/dx0.001.nc"
        with xr.open_dataset(path) as ds:
            runs[p] = ds.load()
        np.testing.assert_allclose(runs[p]["snapshot_time"].values, [0.02, 0.04, 0.06, 0.08, 0.1])
    assert runs["consistent"].attrs["scheme_gradient"] == "corrected"
    assert runs["paper"].attrs["scheme_gradient"] == "pmin"
    for name in ("pressure_deviation", "velocity_ratio", "row_force"):
        assert (wd / f"results/figures/particles_{name}.png").stat().st_size > 10_000
    table = pd.read_csv(wd / "results/tables/particles_row_force.csv")
    want = row_force_table(runs, [1, 6], t_from=0.0)
    pd.testing.assert_frame_equal(table, want, check_exact=False, rtol=1e-12)
    assert (wd / "logs/particles/figures.log").exists()
    again = snakemake(wd, "particles", "-n", configfile=conf)
    assert "Nothing to be done" in again.stdout + again.stderr


@pytest.mark.parametrize("key, value, expect", [
    ("snapshot_interval", 0.015, "config key 'particles.snapshot_interval'"),
    ("times", [0.03], "config key 'particles.times': 0.03 is not a snapshot time"),
    ("times", [0.2], "config key 'particles.times': 0.2 is not a snapshot time"),
    ("rows", [12], "config key 'particles.rows': 12 is not a fluid layer (1 .. 11"),
    ("presets", ["fancy"], "config key 'particles.presets.0'"),
    ("spacing", 0.0007, "config key 'particles'"),
])
def test_bad_particles_config_fails_before_any_job(tmp_path, key, value, expect):
    bad = copy.deepcopy(TINY)
    bad[key] = value
    wd = tmp_path / "wd"
    wd.mkdir()
    res = snakemake(wd, "particles", "-n", configfile=_config(tmp_path, bad), timeout=120)
    out = res.stdout + res.stderr
    assert res.returncode != 0
    assert "invalid configuration" in out and expect in out, out[-2000:]
    assert not (wd / "results").exists()
