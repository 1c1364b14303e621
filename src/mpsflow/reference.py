"""The reference result set in git (``docs/results/``) and the regression check against it.

``write_reference(tables, outdir, summaries, config)`` copies the study's tables (paths under
``results/tables/``, kept relative) into ``outdir/tables/`` and writes ``outdir/README.md`` (the
claims and the headline tables, machine-written) and ``outdir/manifest.json`` (the commit and
host of every run behind them, the writer's commit, the configuration, a SHA-256 per file).
The pipeline target ``snakemake -j2 reference`` calls it; nothing in ``docs/results/`` is
written by hand, and the docs quote their numbers from it.

``compare(results_dir, reference_dir, rtol)`` reads every table of the reference and the
same-named table of a fresh sweep and lists the cells that moved (numbers beyond ``rtol``, text
that differs) and what is missing on either side: ``mpsflow compare-reference`` prints them.
The tables of measured times (:data:`VOLATILE_TABLES`) are left out: they hold for one host.
"""
from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass
from pathlib import Path

import pandas as pd
import xarray as xr

from . import io as _io

#: tables of measured times: they hold for the host of their runs, so the regression check
#: leaves them out (``manifest.json`` names the host)
VOLATILE_TABLES = ("cost.csv",)
#: columns of measured speed in a physics table (the validation runs' particle-steps per
#: second): they hold for the host of their runs, so the regression check leaves them out too
VOLATILE_COLUMNS = ("particle_steps_per_s",)
#: columns that name a cell (row keys) wherever they appear in a table
KEY_COLUMNS = ("id", "run", "row", "variant", "normal_gravity_scale", "scheme_dt_max", "L", "case",
               "comparison", "angle", "spacing", "seed", "preset", "laplacian", "pattern",
               "gradient", "g_normal")


def _sha256(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _markdown(df: pd.DataFrame, columns=None) -> str:
    cols = list(columns or df.columns)
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for _, row in df[cols].iterrows():
        cells = [str(row[c]).replace("|", "/").replace("\n", " ") for c in cols]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _runs_meta(summaries: dict[str, xr.Dataset]) -> dict:
    """The distinct commits and hosts of the runs behind each summary."""
    out = {}
    for name, ds in summaries.items():
        meta = {}
        for var, sep in (("run_git_commit", " "), ("run_host", "; ")):
            if var in ds:
                vals = sorted({str(v) for v in ds[var].values.ravel() if str(v)})
                meta[var.removeprefix("run_")] = vals
            elif var + "s" in ds.attrs:  # a collection that keeps them as attributes
                meta[var.removeprefix("run_")] = sorted(ds.attrs[var + "s"].split(sep))
        meta["n_runs"] = int(ds.attrs.get("n_runs", 0))
        out[name] = meta
    return out


def write_reference(tables: dict[str, str | Path], outdir, summaries: dict[str, xr.Dataset],
                    config: dict, tables_root="results/tables") -> list[Path]:
    """Write the reference set (module docstring).  ``tables`` maps each table's path relative
    to ``tables_root`` (e.g. ``schemes/consistent/error_pct.csv``) to its file; ``summaries``
    names the collections behind them (their runs' commits and hosts go into the manifest)."""
    outdir = Path(outdir)
    written, files = [], {}
    for rel, src in sorted(tables.items()):
        dest = outdir / "tables" / rel
        written.append(_io.write_text_atomic(Path(src).read_text(), dest))
        files[f"tables/{rel}"] = _sha256(dest)
    meta = {
        "written_by": "snakemake -j2 reference (mpsflow.reference.write_reference)",
        "writer_git_commit": _io.git_commit(),
        "writer_host": _io.host_description(),
        "date_created": _io.provenance()["date_created"],
        "runs": _runs_meta(summaries),
        "config": config,
        "files": files,
    }
    written.append(_io.write_text_atomic(json.dumps(meta, indent=1, sort_keys=True) + "\n",
                                         outdir / "manifest.json"))
    written.append(_io.write_text_atomic(_readme(tables, meta, tables_root), outdir / "README.md"))
    return written


def _readme(tables, meta, tables_root) -> str:
    runs = meta["runs"]
    lines = [
        "# Reference results",
        "",
        "Written by `snakemake -j2 reference` (`mpsflow.reference`); not edited by hand. The",
        "tables under `tables/` are copies of the pipeline's `results/tables/` of the sweep",
        "described below; `manifest.json` has the configuration and a SHA-256 per file.",
        "`mpsflow compare-reference` lists the cells of a fresh sweep that moved from these.",
        "",
        f"* written at {meta['date_created']} by commit `{meta['writer_git_commit']}`",
    ]
    for name, m in runs.items():
        lines.append(f"* `{name}`: {m['n_runs']} runs, commit(s) "
                     + ", ".join(f"`{c}`" for c in m.get("git_commit", []))
                     + "; host(s) " + "; ".join(m.get("host", [])))
    for rel in sorted(tables):
        if rel.endswith("claims.csv"):
            df = pd.read_csv(tables[rel], keep_default_na=False)
            lines += ["", f"## Claims: `tables/{rel}`", "",
                      _markdown(df, [c for c in ("id", "section", "verdict", "holds", "measured")
                                     if c in df.columns])]
    if "error_measures.csv" in tables:
        df = pd.read_csv(tables["error_measures.csv"], keep_default_na=False)
        df = df[df["comparison"] == "snapshot"]
        lines += ["", "## Error measures of the main study, snapshot: `tables/error_measures.csv`",
                  "", _markdown(df)]
    lines += ["", "## Files", ""] + [f"* `tables/{rel}`" for rel in sorted(tables)]
    return "\n".join(lines) + "\n"


# ---- the regression check -----------------------------------------------------------------------
@dataclass(frozen=True)
class Moved:
    """One difference between a fresh table and the reference."""

    table: str
    row: str
    column: str
    reference: str
    fresh: str

    def __str__(self):
        return f"{self.table} [{self.row}] {self.column}: {self.reference} -> {self.fresh}"


def _read(path) -> pd.DataFrame:
    return pd.read_csv(path, dtype=str, keep_default_na=False)


def _keyed(df: pd.DataFrame, table: str):
    keys = [c for c in df.columns if c in KEY_COLUMNS]
    if not keys:
        raise ValueError(f"{table}: no key column (one of {list(KEY_COLUMNS)})")
    out = {}
    for _, row in df.iterrows():
        key = ", ".join(f"{k}={row[k]}" for k in keys)
        if key in out:  # two rows one key would hide one of them from the comparison
            raise ValueError(f"{table}: two rows have the key {key!r}; the key columns "
                             f"{keys} do not tell its rows apart (add the column that does "
                             f"to reference.KEY_COLUMNS)")
        out[key] = row
    return keys, out


def _differs(a: str, b: str, rtol: float, atol: float) -> bool:
    try:
        x, y = float(a), float(b)
    except ValueError:
        return a != b
    if math.isnan(x) or math.isnan(y):
        return not (math.isnan(x) and math.isnan(y))
    return abs(x - y) > atol + rtol * max(abs(x), abs(y))


def compare(results_dir, reference_dir, rtol: float = 1e-6, atol: float = 0.0) -> list[Moved]:
    """Every cell of the reference's tables that a fresh sweep's tables (``results_dir``, the
    pipeline's ``results/tables``) do not reproduce within ``rtol`` / ``atol``; a missing table,
    row or column is reported as a cell whose fresh value is ``<missing>``."""
    ref_root = Path(reference_dir) / "tables"
    if not ref_root.is_dir():
        raise FileNotFoundError(f"reference={str(reference_dir)!r} has no tables/ directory "
                                f"(written by snakemake -j2 reference)")
    new_root = Path(results_dir)
    if not new_root.is_dir():
        raise FileNotFoundError(f"results={str(results_dir)!r} is not a directory")
    moved = []
    for ref_path in sorted(ref_root.rglob("*.csv")):
        rel = str(ref_path.relative_to(ref_root))
        if ref_path.name in VOLATILE_TABLES:
            continue
        new_path = new_root / rel
        if not new_path.is_file():
            moved.append(Moved(rel, "*", "*", "present", "<missing>"))
            continue
        _, ref_rows = _keyed(_read(ref_path), rel)
        new_df = _read(new_path)
        _, new_rows = _keyed(new_df, rel)
        for key, ref_row in ref_rows.items():
            if key not in new_rows:
                moved.append(Moved(rel, key, "*", "present", "<missing>"))
                continue
            new_row = new_rows[key]
            for col, val in ref_row.items():
                if col in VOLATILE_COLUMNS:
                    continue
                if col not in new_row.index:
                    moved.append(Moved(rel, key, col, val, "<missing>"))
                elif _differs(val, new_row[col], rtol, atol):
                    moved.append(Moved(rel, key, col, val, new_row[col]))
    return moved
