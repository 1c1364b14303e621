"""mpsflow.analysis on synthetic run files of the run-file contract."""
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent / "workflow"))
from synthetic import synthetic_run  # noqa: E402

from mpsflow.analysis import analyse_run  # noqa: E402


def test_analyse_recovers_damping(synthetic_analyses):
    for (case, angle, spacing), an in synthetic_analyses.items():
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

def test_compare_time_must_be_output_time(synthetic_runs):
    run = synthetic_runs[("poiseuille", 2.0, 0.001)]
    with pytest.raises(ValueError, match="not an output time"):
        analyse_run(run, 0.305, 0.1)
    with pytest.raises(ValueError, match="past the end"):
        analyse_run(run, 10.0, 0.1)
    with pytest.raises(ValueError, match="before the first output"):
        analyse_run(run, 0.2, 0.5)


def test_spinup_comparison_measures_the_transient(synthetic_runs):
    """At t_spinup the profile is still growing: the damped run's error there is larger than at
    steady state relative to its size, and delta-nu is recovered from the transient too."""
    run = synthetic_runs[("poiseuille", 2.0, 0.001)]
    an = analyse_run(run, 0.6, 0.3, t_spinup=0.02)
    assert list(an["comparison"].values) == ["snapshot", "mean", "spinup"]
    sp = an.sel(comparison="spinup")
    assert float(sp["t_eval"]) == pytest.approx(0.02)
    np.testing.assert_allclose(float(sp["delta_nu_rel"]), 0.2, rtol=2e-3)
    # the spin-up profile is below the steady one
    assert float(sp["v_exact_max"]) < 0.8 * float(an.sel(comparison="snapshot")["v_exact_max"])
    with pytest.raises(ValueError, match="t_spinup=0.05 s is not an output time"):
        analyse_run(run, 0.6, 0.3, t_spinup=0.05)
    with pytest.raises(ValueError, match="t_spinup=0.0 s must be > 0"):
        analyse_run(run, 0.6, 0.3, t_spinup=0.0)


def test_error_measures_and_reynolds(synthetic_analyses):
    from mpsflow.metrics import ERROR_MEASURES, mse_max2_pct, nrmse_pct, rel_l2_pct

    for (case, angle, spacing), an in synthetic_analyses.items():
        for m in ERROR_MEASURES:
            assert "long_name" in an[m].attrs and "units" in an[m].attrs
        snap = an.sel(comparison="snapshot")
        v, ve = snap["layer_vx_sim"].values, snap["layer_vx_exact"].values
        assert float(snap["rel_l2_pct"]) == pytest.approx(rel_l2_pct(v, ve), rel=1e-12)
        assert float(snap["mse_max2_pct"]) == pytest.approx(mse_max2_pct(v, ve), rel=1e-12)
        # mse_max2_pct is error_pct squared over 100; for a parabola rel L2 > NRMSE
        assert float(snap["mse_max2_pct"]) == pytest.approx(nrmse_pct(v, ve) ** 2 / 100, rel=1e-9)
        assert float(snap["rel_l2_pct"]) > float(snap["error_pct"])
        re = float(snap["reynolds"])
        assert re == pytest.approx(float(snap["v_exact_max"]) * float(snap["L_eff"]) / 1e-3)
