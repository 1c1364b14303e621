"""mpsflow.tables: the CSV tables of a summary."""
import numpy as np
import pandas as pd
import pytest

from mpsflow.summary import collect
from mpsflow.tables import tables


def test_tables(synthetic_analyses, tmp_path):
    summary = collect(list(synthetic_analyses.values()))
    paths = tables(summary, tmp_path / "tables")
    names = sorted(p.name for p in paths)
    from mpsflow.tables import TABLE_FILES

    assert names == sorted(f"{n}.csv" for n in TABLE_FILES)
    err = pd.read_csv(tmp_path / "tables" / "error_pct.csv")
    assert list(err.columns) == ["case", "comparison", "angle", "spacing=0.0005 m", "spacing=0.001 m"]
    assert len(err) == 2 * 2 * 2
    row = err[(err.case == "falling_film") & (err.comparison == "mean") & (err.angle == 5)]
    expect = summary["error_pct"].sel(case="falling_film", comparison="mean", angle=5.0,
                                      spacing=0.001).item()
    assert row["spacing=0.001 m"].item() == pytest.approx(expect, rel=1e-3)
    dn = pd.read_csv(tmp_path / "tables" / "delta_nu.csv")
    assert np.isfinite(dn.iloc[:, 3:].to_numpy()).all()


def test_error_measures_side_by_side(synthetic_analyses, tmp_path):
    summary = collect(list(synthetic_analyses.values()))
    tables(summary, tmp_path)
    df = pd.read_csv(tmp_path / "error_measures.csv")
    assert list(df.columns) == ["case", "comparison", "angle", "spacing", "error_pct",
                                "rel_l2_pct", "mse_max2_pct", "mse"]
    row = df[(df.case == "poiseuille") & (df.comparison == "snapshot") & (df.angle == 2)
             & (df.spacing == 0.001)]
    one = summary.sel(case="poiseuille", comparison="snapshot", angle=2.0, spacing=0.001)
    for m in ("error_pct", "rel_l2_pct", "mse_max2_pct", "mse"):
        assert row[m].item() == pytest.approx(float(one[m]), rel=1e-4)


def test_cost_table_has_the_run_statistics(synthetic_analyses, tmp_path):
    summary = collect(list(synthetic_analyses.values()))
    tables(summary, tmp_path)
    df = pd.read_csv(tmp_path / "cost.csv")
    assert list(df.columns[:3]) == ["case", "angle", "spacing"]
    assert {"steps", "wall_time_s", "n_fluid"} <= set(df.columns)
    assert len(df) == 8
