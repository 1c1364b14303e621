"""The `ablation` and `ensemble` targets on a tiny config (1 mm, one angle, 0.2 s), run once in a
temporary directory; plus the pure ensemble statistics and tables on synthetic data."""
import numpy as np
import pandas as pd
import pytest
import xarray as xr
import yaml

from conftest import QUICK, snakemake, solver_cli_available
from synthetic import synthetic_run

from mpsflow.analysis import analyse_run
from mpsflow.ensemble import ensemble_stats, ensemble_table, sign_verdict
from mpsflow.summary import collect

TIMING = {"t_end": 0.2, "t_compare": 0.2, "mean_window": 0.1, "output_interval": 0.02}
# kept small (< 1 min): the ablation and dt study on the channel, the ensemble on the film


def tiny_config():
    cfg = yaml.safe_load(QUICK.read_text())
    cfg["ablation"] = {
        "variants": {"paper_default": {},
                     "consistent": {"gradient": "corrected", "source": "mixed",
                                    "wall_velocity": "mirror"}},
        "normal_gravity_scales": [0, 1],
        "cases": ["poiseuille"],
        "angles": [5],
        "spacings": [0.001],
        "timing": {"poiseuille": dict(TIMING)},
        "dt_study": {"variants": ["consistent"], "dt_max": [2e-4, 1e-4],
                     "normal_gravity_scale": 1.0, "cases": ["poiseuille"], "angles": [5],
                     "spacings": [0.001]},
    }
    cfg["ensemble"] = {
        "variants": {"paper_default": {}},
        "seeds": [0, 1],
        "perturbation": 0.01,
        "cases": ["falling_film"],
        "angles": [5],
        "spacings": [0.001],
        "timing": {"falling_film": dict(TIMING)},
    }
    return cfg


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    ok, why = solver_cli_available()
    if not ok:
        pytest.skip(f"solver CLI not available yet ({why})")
    wd = tmp_path_factory.mktemp("ablation")
    conf = wd / "tiny.yaml"
    conf.write_text(yaml.safe_dump(tiny_config()))
    res = snakemake(wd, "-j2", "ablation", "ensemble", configfile=conf)
    if res.returncode != 0:
        logs = "\n".join(p.read_text()[-1500:] for p in (wd / "logs").rglob("*.log"))
        pytest.fail(f"ablation/ensemble failed:\n{res.stderr[-4000:]}\n--- logs ---\n{logs}")
    return wd, conf


def test_ablation_nc(tiny):
    wd, _ = tiny
    with xr.open_dataset(wd / "results/ablation.nc") as s:
        dims = ("variant", "normal_gravity_scale", "case", "angle", "spacing", "comparison")
        for v in ("error_pct", "delta_nu", "delta_nu_at_bound"):
            assert s[v].dims == dims, v
        assert list(s["variant"].values) == ["consistent", "paper_default"]
        assert list(s["normal_gravity_scale"].values) == [0.0, 1.0]
        assert list(s["case"].values) == ["poiseuille"]
        assert np.isfinite(s["error_pct"]).all()
        assert float(s["t_compare"].max()) == pytest.approx(0.2)  # ablation.timing applied
    with xr.open_dataset(wd / "results/ablation/runs/consistent/ngs0/poiseuille/angle5/dx0.001.nc") as r:
        assert r.attrs["scheme_gradient"] == "corrected" and float(r.attrs["normal_gravity_scale"]) == 0


def test_ablation_dt_nc_reuses_the_default_dt_run(tiny):
    wd, _ = tiny
    with xr.open_dataset(wd / "results/ablation_dt.nc") as s:
        assert s["error_pct"].dims == ("variant", "scheme_dt_max", "case", "angle", "spacing", "comparison")
        np.testing.assert_allclose(s["scheme_dt_max"].values, [1e-4, 2e-4])
        assert s["scheme_dt_max"].attrs["units"] == "s"
        assert np.isfinite(s["error_pct"]).all()
    # dt_max = 1e-4 is the variant's own dt_max: the ablation run is analysed, not rerun
    assert not (wd / "results/ablation_dt/runs/consistent/dt0.0001").exists()
    with xr.open_dataset(wd / "results/ablation_dt/runs/consistent/dt0.0002/poiseuille/angle5/dx0.001.nc") as r:
        assert float(r.attrs["scheme_dt_max"]) == 2e-4


def test_ensemble_nc(tiny):
    wd, _ = tiny
    with xr.open_dataset(wd / "results/ensemble.nc") as e:
        assert e["delta_nu"].dims == ("variant", "case", "angle", "spacing", "seed", "comparison")
        assert list(e["seed"].values) == [0, 1]
        stat_dims = ("variant", "case", "angle", "spacing", "comparison")
        for v in ("error_pct", "delta_nu"):
            for st in ("mean", "std", "min", "max"):
                assert e[f"{v}_{st}"].dims == stat_dims, (v, st)
        for v in ("delta_nu_sign", "n_members", "delta_nu_sem"):
            assert e[v].dims == stat_dims, v
        assert set(np.unique(e["delta_nu_sign"].values)) <= {-1, 0, 1}
        assert (e["n_members"].values == 2).all()
        np.testing.assert_allclose(e["delta_nu_mean"], e["delta_nu"].mean("seed"))
        assert (e["delta_nu_min"] <= e["delta_nu_max"]).all()
        assert e.attrs["perturbation"] == 0.01 and "verdict" in e.attrs
        # the seeds are different runs
        assert not np.allclose(e["delta_nu"].sel(seed=0), e["delta_nu"].sel(seed=1))
    with xr.open_dataset(wd / "results/ensemble/runs/paper_default/falling_film/angle5/dx0.001/seed1.nc") as r:
        assert int(r.attrs["seed"]) == 1 and float(r.attrs["perturbation"]) == 0.01


def test_tables_and_figures(tiny):
    wd, _ = tiny
    err = pd.read_csv(wd / "results/tables/ablation_error_pct.csv")
    assert list(err.columns) == ["variant", "normal_gravity_scale", "case", "angle", "comparison",
                                 "spacing=0.001 m"]
    assert len(err) == 2 * 2 * 1 * 1 * 3  # variant x ngs x case x angle x comparison
    dn = pd.read_csv(wd / "results/tables/ablation_delta_nu.csv")
    assert len(dn) == len(err)
    assert "order_p" in pd.read_csv(wd / "results/tables/ablation_convergence_order.csv")
    dt = pd.read_csv(wd / "results/tables/ablation_dt_error_pct.csv")
    assert [c for c in dt.columns if c.startswith("scheme_dt_max=")] == ["scheme_dt_max=0.0001 s",
                                                                  "scheme_dt_max=0.0002 s"]
    ens = pd.read_csv(wd / "results/tables/ensemble.csv")
    assert len(ens) == 1 * 1 * 1 * 1 * 3  # variant x case x angle x spacing x comparison
    for c in ("delta_nu_mean", "delta_nu_std", "delta_nu_min", "delta_nu_max", "delta_nu_sign",
              "error_pct_mean", "error_pct_std", "delta_nu[seed=0]", "delta_nu[seed=1]"):
        assert c in ens.columns, c
    figs = [f"ablation_poiseuille_{n}.png" for n in ("normal_gravity", "convergence")]
    figs += ["ablation_dt_convergence.png", "ensemble_delta_nu.png", "ensemble_error.png"]
    for f in figs:
        assert (wd / "results/figures" / f).stat().st_size > 5000, f


def test_nothing_left_to_do(tiny):
    wd, conf = tiny
    res = snakemake(wd, "-n", "ablation", "ensemble", configfile=conf)
    assert res.returncode == 0, res.stderr[-2000:]
    assert "Nothing to be done" in res.stdout + res.stderr


def test_bad_dt_study_variant_fails_before_any_job(tmp_path):
    cfg = tiny_config()
    cfg["ablation"]["dt_study"]["variants"] = ["nope"]
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(cfg))
    wd = tmp_path / "wd"
    wd.mkdir()
    res = snakemake(wd, "-n", "ablation", configfile=bad, timeout=120)
    assert res.returncode != 0
    assert "ablation.dt_study.variants" in res.stdout + res.stderr


# ---- pure functions (no solver) -----------------------------------------------------------------
def test_sign_verdict():
    x = np.array([[1.0, 1.2, 0.9, 1.1, 1.0],      # all positive, tight: +1
                  [1.0, -1.0, 1.0, -1.0, 1.0],    # mixed signs: 0
                  [-2.0, -1.0, -3.0, -2.5, -1.5],  # all negative, tight: -1
                  [0.1, 10.0, 0.1, 0.1, 0.1],     # same sign, but |mean| < 2 sem: 0
                  [1.0, np.nan, np.nan, np.nan, np.nan]])  # one member: 0
    verdict, n, m, s = sign_verdict(x, axis=-1)
    assert verdict.tolist() == [1, 0, -1, 0, 0]
    assert n.tolist() == [5, 5, 5, 5, 1]
    np.testing.assert_allclose(s[0], np.std(x[0], ddof=1))
    np.testing.assert_allclose(m[2], -2.0)


def test_ensemble_stats_and_table_on_synthetic_runs():
    analyses = []
    for seed in range(4):
        for sp in (0.001, 0.0005):
            run = synthetic_run(damping=0.05 + 0.01 * seed, spacing=sp, noise=1e-3, seed=seed)
            analyses.append(analyse_run(run, 0.2, 0.1, labels={"variant": "v", "seed": seed}))
    ens = ensemble_stats(collect(analyses, dims=["variant", "case", "angle", "spacing", "seed"]))
    sel = dict(variant="v", case="poiseuille", angle=5.0, comparison="mean")
    assert (ens["delta_nu_sign"].sel(**sel).values == 1).all()  # damped in every seed
    np.testing.assert_allclose(ens["delta_nu_max"].sel(**sel, spacing=0.001),
                               ens["delta_nu"].sel(**sel, spacing=0.001).max())
    df = ensemble_table(ens)
    assert len(df) == 2 * 2 and (df["n_members"] == 4).all()
    assert list(df.columns[:5]) == ["variant", "case", "angle", "spacing", "comparison"]
