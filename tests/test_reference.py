"""mpsflow.reference: the reference set writer and the regression check, on small tables."""
import json

import numpy as np
import pandas as pd
import pytest
import xarray as xr

from mpsflow.cli import main
from mpsflow.reference import compare, write_reference


def _tables(root, err=17.14, verdict="agrees"):
    root.mkdir(parents=True, exist_ok=True)
    pd.DataFrame({"case": ["poiseuille", "poiseuille"], "comparison": ["snapshot", "mean"],
                  "angle": ["2", "2"], "spacing=0.001 m": [err, 5.0]}).to_csv(
        root / "error_pct.csv", index=False)
    pd.DataFrame({"id": ["a", "b"], "verdict": [verdict, "partly"],
                  "measured": ["x 1.0", "y"]}).to_csv(root / "claims.csv", index=False)
    (root / "schemes" / "consistent").mkdir(parents=True, exist_ok=True)
    pd.DataFrame({"case": ["poiseuille"], "comparison": ["snapshot"], "angle": ["2"],
                  "spacing=0.001 m": [1.5]}).to_csv(root / "schemes/consistent/error_pct.csv",
                                                    index=False)
    return {p.relative_to(root).as_posix(): p for p in root.rglob("*.csv")}


def _summary():
    return xr.Dataset({"run_git_commit": (("case",), np.array(["abc", "abc"], dtype=object)),
                       "run_host": (("case",), np.array(["Zen 5", "Zen 5"], dtype=object))},
                      coords={"case": ["poiseuille", "falling_film"]}, attrs={"n_runs": 2})


@pytest.fixture
def reference(tmp_path):
    tables = _tables(tmp_path / "results" / "tables")
    out = tmp_path / "docs" / "results"
    write_reference(tables, out, {"main": _summary()}, {"angles": [2]})
    return tmp_path, out


def test_writer_copies_tables_and_records_provenance(reference):
    root, out = reference
    for rel in ("error_pct.csv", "claims.csv", "schemes/consistent/error_pct.csv"):
        assert (out / "tables" / rel).read_text() == (root / "results/tables" / rel).read_text()
    meta = json.loads((out / "manifest.json").read_text())
    assert meta["runs"]["main"] == {"git_commit": ["abc"], "host": ["Zen 5"], "n_runs": 2}
    assert meta["config"] == {"angles": [2]}
    assert set(meta["files"]) == {"tables/error_pct.csv", "tables/claims.csv",
                                  "tables/schemes/consistent/error_pct.csv"}
    readme = (out / "README.md").read_text()
    assert "snakemake -j2 reference" in readme
    assert "| a | agrees | x 1.0 |" in readme


def test_runs_kept_as_attributes_are_recorded(tmp_path):
    """A collection without per-run variables (results/validation.nc) names its runs' commits
    and hosts in attributes; the manifest takes them from there."""
    tables = _tables(tmp_path / "results" / "tables")
    val = xr.Dataset(attrs={"n_runs": 3, "run_git_commits": "abc def",
                            "run_hosts": "Zen 5; Ice Lake"})
    write_reference(tables, tmp_path / "out", {"validation": val}, {})
    meta = json.loads((tmp_path / "out" / "manifest.json").read_text())
    assert meta["runs"]["validation"] == {"git_commit": ["abc", "def"],
                                          "host": ["Ice Lake", "Zen 5"], "n_runs": 3}


def test_an_unchanged_sweep_moves_nothing(reference):
    root, out = reference
    assert compare(root / "results/tables", out) == []
    assert main(["compare-reference", "--results", str(root / "results/tables"),
                 "--reference", str(out)]) == 0


def test_moved_cells_are_listed(reference, capsys):
    root, out = reference
    fresh = root / "fresh"
    _tables(fresh, err=17.5, verdict="partly")
    moved = compare(fresh, out, rtol=1e-3)
    assert [(m.table, m.row, m.column) for m in moved] == [
        ("claims.csv", "id=a", "verdict"),
        ("error_pct.csv", "case=poiseuille, comparison=snapshot, angle=2", "spacing=0.001 m")]
    assert moved[1].reference == "17.14" and moved[1].fresh == "17.5"
    # within a loose tolerance the number does not move, the text still does
    assert [m.column for m in compare(fresh, out, rtol=0.05)] == ["verdict"]
    assert main(["compare-reference", "--results", str(fresh), "--reference", str(out)]) == 1
    assert "17.14 -> 17.5" in capsys.readouterr().out


def test_missing_table_row_and_bad_input(reference, capsys):
    root, out = reference
    fresh = root / "fresh2"
    _tables(fresh)
    (fresh / "schemes/consistent/error_pct.csv").unlink()
    df = pd.read_csv(fresh / "error_pct.csv")
    df.iloc[:1].to_csv(fresh / "error_pct.csv", index=False)
    moved = {(m.table, m.row, m.fresh) for m in compare(fresh, out)}
    assert ("schemes/consistent/error_pct.csv", "*", "<missing>") in moved
    assert ("error_pct.csv", "case=poiseuille, comparison=mean, angle=2", "<missing>") in moved
    assert main(["compare-reference", "--results", str(root / "nope"), "--reference",
                 str(out)]) == 2
    assert "results=" in capsys.readouterr().err
    assert main(["compare-reference", "--reference", str(root)]) == 2


def _with_table(reference, fresh_name, table, in_reference, in_fresh):
    """The reference set and a fresh one (``_tables``), each with one more table ``table``
    holding the given text; returns (fresh, reference) directories."""
    root, out = reference
    (out / "tables" / table).write_text(in_reference)
    fresh = root / fresh_name
    _tables(fresh)
    (fresh / table).write_text(in_fresh)
    return fresh, out


def test_cost_tables_are_not_compared(reference):
    head = "case,angle,spacing,wall_time_s\n"
    fresh, out = _with_table(reference, "fresh3", "cost.csv", head + "poiseuille,2,0.001,3.0\n",
                             head + "poiseuille,2,0.001,9.0\n")
    assert compare(fresh, out) == []


def test_rows_told_apart_by_their_preset_are_each_compared(reference):
    """The validation tables hold one row per preset and spacing: a moved cell of the first
    preset's row is found, and the measured speed is not compared (it holds for its host)."""
    table = "preset,spacing,particle_steps_per_s,Z_error_rms\npaper,0.01,2e5,{}\nconsistent,0.01,3e5,0.2\n"
    fresh, out = _with_table(reference, "fresh4", "validation_dam_break.csv", table.format(0.37),
                             table.replace("2e5", "4e5").format(0.39))
    moved = compare(fresh, out)
    assert [(m.row, m.column) for m in moved] == [("preset=paper, spacing=0.01", "Z_error_rms")]


def test_a_table_whose_key_columns_repeat_is_refused(reference):
    twice = "spacing,x\n0.01,1\n0.01,2\n"
    fresh, out = _with_table(reference, "fresh5", "twice.csv", twice, twice)
    with pytest.raises(ValueError, match="twice.csv: two rows have the key 'spacing=0.01'"):
        compare(fresh, out)
