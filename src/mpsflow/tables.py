"""The CSV tables of a summary: one variable per table, one column per spacing (or per dt_max,
per L), rows the other dims; and the long table of every error measure side by side.

``tables(summary, outdir)`` writes the main study's tables (:data:`TABLE_VARS` and
``error_measures.csv``); ``ablation_tables(ds, outdir, prefix)`` those of an ablation-like
collection (ablation, dt study, L study, a scheme's study).
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Sequence

import numpy as np
import pandas as pd
import xarray as xr

from . import io as _io
from .metrics import ERROR_MEASURES
from .summary import convergence_orders

#: the main study's wide tables and their float formats (None: integers)
TABLE_VARS = {
    "error_pct": "%.4g",
    "rel_l2_pct": "%.4g",
    "mse_max2_pct": "%.4g",
    "mse": "%.4e",
    "delta_nu": "%.4e",
    "delta_nu_rel": "%.4g",
    "delta_nu_at_bound": None,
    "reynolds": "%.4g",
}
#: the main study's table files (TABLE_VARS, the long error-measure table, the runs' cost)
TABLE_FILES = tuple(TABLE_VARS) + ("error_measures", "cost")
#: run statistics of ``cost.csv`` (measured times: they hold for the host of the runs only)
COST_COLUMNS = ("n_fluid", "n_wall", "n_dummy", "steps", "ppe_iterations_mean", "wall_time_s",
                "first_step_s", "particle_steps_per_s")
MAIN_ROWS = ("case", "comparison", "angle")
ABLATION_TABLE_VARS = {"error_pct": "%.4g", "rel_l2_pct": "%.4g", "delta_nu": "%.4e",
                       "delta_nu_rel": "%.4g", "delta_nu_at_bound": None}
ABLATION_ROWS = ("variant", "normal_gravity_scale", "scheme_dt_max", "L", "case", "angle",
                 "spacing", "seed", "comparison")


def label(v):
    """How a dim value appears in a table: floats as ``f"{x:g}"``, the rest as ``str``."""
    return f"{v:g}" if isinstance(v, (float, np.floating, int, np.integer)) else str(v)


def _float_labels(df, dims):
    for d in dims:
        if df[d].dtype.kind == "f":
            df[d] = df[d].map(label)
    return df


def wide_table(ds: xr.Dataset, var: str, column_dim: str = "spacing",
               rows: Sequence[str] | None = None) -> pd.DataFrame:
    """``ds[var]`` as a wide table: one column per ``column_dim`` value, rows = the other dims.

    ``rows`` orders the row dims (dims of ``var`` not listed follow in dataset order).  Column
    names are ``{column_dim}={value:g} {units}``; float row labels are written ``f"{x:g}"``.
    """
    da = ds[var]
    if column_dim not in da.dims:
        raise ValueError(f"{var!r} has no dimension {column_dim!r} (dims: {da.dims})")
    other = [d for d in da.dims if d != column_dim]
    order = [d for d in (rows or ABLATION_ROWS) if d in other]
    order += [d for d in other if d not in order]
    df = da.transpose(*order, column_dim).to_dataframe(name=var)[var].unstack(column_dim)
    if var == "delta_nu_at_bound":
        df = df.astype("Int8").where(df >= 0)
    unit = ds[column_dim].attrs.get("units", "")
    df.columns = [f"{column_dim}={label(c)}{(' ' + unit) if unit else ''}" for c in df.columns]
    return _float_labels(df.reset_index(), order)


def table(summary: xr.Dataset, var: str, column_dim: str = "spacing") -> pd.DataFrame:
    """One variable of the main summary: rows case, comparison, angle; columns spacing."""
    return wide_table(summary, var, column_dim, rows=MAIN_ROWS)


def error_measures_table(ds: xr.Dataset, rows: Sequence[str] = ("case", "comparison", "angle",
                                                                 "spacing")) -> pd.DataFrame:
    """Every error measure of ``metrics.ERROR_MEASURES`` side by side, one row per cell."""
    names = [m for m in ERROR_MEASURES if m in ds]
    order = [d for d in rows if d in ds[names[0]].dims]
    order += [d for d in ds[names[0]].dims if d not in order]
    df = ds[names].to_dataframe(dim_order=order)[names].reset_index()
    return _float_labels(df, order)


def cost_table(ds: xr.Dataset, rows: Sequence[str] = ("case", "angle", "spacing")) -> pd.DataFrame:
    """What each run cost: particle counts, steps, PPE iterations, wall times and the sustained
    rate (the run statistics of :data:`COST_COLUMNS` the summary has), one row per run."""
    cols = [c for c in COST_COLUMNS if c in ds]
    if not cols:
        return pd.DataFrame(columns=list(rows))
    order = [d for d in rows if d in ds[cols[0]].dims]
    order += [d for d in ds[cols[0]].dims if d not in order]
    df = ds[cols].to_dataframe(dim_order=order)[cols].reset_index()
    return _float_labels(df, order)


def _write(df, path, fmt):
    text = df.to_csv(index=False, float_format=fmt) if fmt else df.to_csv(index=False)
    return _io.write_text_atomic(text, path)


def tables(summary: xr.Dataset, outdir) -> list[Path]:
    """Write ``{var}.csv`` for each of :data:`TABLE_VARS` and ``error_measures.csv`` into
    ``outdir`` (atomically); return the paths.

    The wide tables have one row per (case, comparison, angle) and one column per spacing
    (``spacing=0.0002 m``, ...); error measures in %, except mse (m2/s2); delta_nu in m2/s,
    delta_nu_rel = delta_nu / nu; delta_nu_at_bound is 1 where the fit ended on a bound.
    """
    outdir = Path(outdir)
    paths = [_write(table(summary, var), outdir / f"{var}.csv", fmt)
             for var, fmt in TABLE_VARS.items()]
    paths.append(_write(error_measures_table(summary), outdir / "error_measures.csv", "%.5g"))
    paths.append(_write(cost_table(summary), outdir / "cost.csv", "%.5g"))
    return paths


def ablation_tables(ds: xr.Dataset, outdir, prefix: str = "ablation",
                    column_dim: str = "spacing", order_dim: str | None = "spacing") -> list[Path]:
    """Write ``{prefix}_{var}.csv`` for each of :data:`ABLATION_TABLE_VARS` (atomically).

    Rows: variant, normal_gravity_scale (or scheme_dt_max, L), case, angle, comparison; one
    column per ``column_dim`` value.  With ``order_dim`` (a dim of ``ds``),
    ``{prefix}_convergence_order.csv`` is added: the fitted order p of error_pct ~ C x^p over
    ``order_dim`` (one column ``order_p``).  Returns the paths written.
    """
    outdir = Path(outdir)
    paths = [_write(wide_table(ds, var, column_dim), outdir / f"{prefix}_{var}.csv", fmt)
             for var, fmt in ABLATION_TABLE_VARS.items() if var in ds]
    if order_dim is not None and order_dim in ds.dims:
        p = convergence_orders(ds, order_dim)
        rows = [d for d in ABLATION_ROWS if d in p.dims]
        df = _float_labels(p.transpose(*rows).to_dataframe(name="order_p")["order_p"]
                           .reset_index(), rows)
        paths.append(_write(df, outdir / f"{prefix}_convergence_order.csv", "%.3f"))
    return paths


def config_json(config: dict) -> str:
    """Canonical JSON of a configuration mapping (for attributes and params)."""
    return json.dumps(config, sort_keys=True, default=str)
