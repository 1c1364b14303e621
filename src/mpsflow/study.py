"""The study: per-run comparison with the series solution, the summary over runs, the tables.

Three public functions, one per pipeline stage after ``simulate``:

``analyse_run(run, t_compare, mean_window)``
    one run file (``results/runs/...nc``, see the run-file contract in ``docs/pipeline.md``) ->
    an analysis dataset: error and delta-nu for the *snapshot* at ``t_compare`` and for the
    *mean* profile over ``[t_compare - mean_window, t_compare]``, both profiles on a fixed
    ``eta = y / L_eff`` grid, and the centreline (Poiseuille) / surface (film) time history.
``collect(analyses)``
    a list of analysis datasets -> the summary dataset with dimensions (case, angle, spacing)
    [+ comparison, eta, time] (``results/summary.nc``).
``tables(summary, outdir)``
    the summary -> ``error_pct.csv``, ``delta_nu.csv``, ``delta_nu_rel.csv``,
    ``delta_nu_at_bound.csv`` (rows: case, comparison, angle; columns: spacing).

Conventions (decided once, used everywhere):

* The series solution is evaluated at each fluid layer's measured mean height ``y_mean``
  (``y_position='mean'``, the default; ``'nominal'`` uses ``y = j l0``), with the length
  ``L_eff`` of the run file (Poiseuille: L; film: top layer's mean height + l0/2).
* Wall particles sit at y = 0 (and y = L for Poiseuille) with zero velocity; on the eta grid the
  simulated profile is interpolated linearly between the layers with v = 0 at the walls and left
  NaN above the top fluid layer of the film (no extrapolation).
* The mean comparison averages the simulated profile over all output times in the window
  (inclusive) and compares it with the series solution averaged over the same times, at the
  time-mean layer heights and the time-mean L_eff.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np
import pandas as pd
import xarray as xr

from . import io as _io
from .analytic import SOLUTIONS
from .metrics import fit_delta_nu, fit_order, mse, nrmse_pct

COMPARISONS = ("snapshot", "mean")
DEFAULT_DIMS = ("case", "angle", "spacing")
_CASE_ORDER = ("poiseuille", "falling_film")

# run statistics copied from the run file's attributes into the summary (when present)
RUN_STATS = {
    "n_fluid": ("1", "number of fluid particles"),
    "n_wall": ("1", "number of wall particles"),
    "n_dummy": ("1", "number of dummy particles"),
    "steps": ("1", "number of time steps"),
    "dt_min": ("s", "smallest time step"),
    "dt_max": ("s", "largest time step"),
    "dt_mean": ("s", "mean time step"),
    "wall_time_s": ("s", "wall-clock time of the simulation"),
    "ppe_iterations_mean": ("1", "mean PPE solver iterations per step"),
    "ppe_iterations_max": ("1", "largest PPE solver iteration count"),
}

_VAR_ATTRS = {
    "error_pct": ("%", "normalised RMS velocity error: 100 RMS(v_sim - v_exact) / max(v_exact)"),
    "mse": ("m2 s-2", "mean squared velocity error over the fluid layers"),
    "delta_nu": ("m2 s-1", "viscosity variation: nu_fit - nu of the best-fitting series solution"),
    "delta_nu_rel": ("1", "relative viscosity variation delta_nu / nu"),
    "delta_nu_at_bound": ("1", "1 if the delta_nu fit ended on a search bound (value is a limit)"),
    "nu_fit": ("m2 s-1", "viscosity of the best-fitting series solution"),
    "fit_rms": ("m s-1", "RMS residual of the delta_nu fit"),
    "v_exact_max": ("m s-1", "maximum of the series solution over the fluid layers"),
    "v_sim_max": ("m s-1", "maximum simulated layer velocity"),
    "L_eff": ("m", "length L used in the series solution"),
    "vx_sim": ("m s-1", "simulated x-velocity on the eta = y/L_eff grid"),
    "vx_exact": ("m s-1", "series-solution x-velocity on the eta = y/L_eff grid"),
    "probe_vx_sim": ("m s-1", "simulated velocity of the probe layer (Poiseuille: nearest L/2; film: top layer)"),
    "probe_vx_exact": ("m s-1", "series-solution velocity at the probe layer's height"),
    "probe_y": ("m", "height of the probe layer"),
    "layer_vx_sim": ("m s-1", "simulated x-velocity of each fluid layer"),
    "layer_vx_exact": ("m s-1", "series-solution x-velocity at each fluid layer"),
    "layer_y": ("m", "height of each fluid layer used in the comparison"),
    "layer_eta": ("1", "height y / L_eff of each fluid layer used in the comparison"),
    "convergence_order": ("1", "fitted order p of error_pct ~ C spacing^p over the spacings"),
    "t_compare": ("s", "comparison time"),
    "mean_window": ("s", "length of the averaging window ending at t_compare"),
    "run_config": ("", "resolved run+scheme configuration of the run (JSON)"),
    "run_git_commit": ("", "git commit of the code that produced the run"),
}


def _set_attrs(ds: xr.Dataset) -> xr.Dataset:
    for name, (units, long_name) in _VAR_ATTRS.items():
        if name in ds.variables:
            if units:
                ds[name].attrs["units"] = units
            ds[name].attrs["long_name"] = long_name
    for name, (units, long_name) in RUN_STATS.items():
        if name in ds.variables:
            ds[name].attrs.update(units=units, long_name=long_name)
    if "delta_nu_at_bound" in ds.variables:
        ds["delta_nu_at_bound"].attrs.update(flag_values=np.array([-1, 0, 1], dtype="i1"),
                                             flag_meanings="no_run interior on_bound")
    coords = {
        "eta": ("1", "normalised height y / L_eff"),
        "time": ("s", "time"),
        "angle": ("degree", "inclination angle theta"),
        "spacing": ("m", "initial particle distance l0"),
        "y": ("m", "nominal height j l0 of fluid layer j"),
        "normal_gravity_scale": ("1", "factor on the gravity component normal to the flow"),
        "scheme_dt_max": ("s", "time-step cap (Scheme option dt_max)"),
        "seed": ("1", "seed of the initial random displacement of the fluid particles"),
    }
    for name, (units, long_name) in coords.items():
        if name in ds.coords:
            ds[name].attrs.update(units=units, long_name=long_name)
    if "layer" in ds.coords:
        ds["layer"].attrs["long_name"] = "fluid layer index from the wall (0 = lowest; NaN-padded)"
    if "comparison" in ds.coords:
        ds["comparison"].attrs["long_name"] = (
            "snapshot: profile at t_compare; mean: profile averaged over [t_compare - mean_window, t_compare]"
        )
    if "case" in ds.coords:
        ds["case"].attrs["long_name"] = "benchmark case"
    if "variant" in ds.coords:
        ds["variant"].attrs["long_name"] = "scheme variant (name of a set of Scheme options)"
    return ds


def _time_index(times: np.ndarray, t: float, what: str = "t_compare") -> int:
    tol = 1e-9 * max(1.0, abs(t))
    if t > times[-1] + tol:
        raise ValueError(f"{what}={t!r} s is past the end of the run (last output at "
                         f"{float(times[-1])!r} s)")
    hit = np.flatnonzero(np.abs(times - t) <= tol)
    if hit.size == 0:
        near = float(times[np.argmin(np.abs(times - t))])
        raise ValueError(f"{what}={t!r} s is not an output time of the run (nearest: {near!r} s)")
    return int(hit[0])


def _eta_profile(eta, y, v, L, top_wall: bool):
    """Interpolate a layer profile onto ``eta`` with v = 0 at the wall(s); NaN outside data."""
    ok = np.isfinite(y) & np.isfinite(v)
    ys, vs = y[ok] / L, v[ok]
    order = np.argsort(ys)
    xs = np.concatenate([[0.0], ys[order]])
    vv = np.concatenate([[0.0], vs[order]])
    if top_wall:
        xs = np.concatenate([xs, [1.0]])
        vv = np.concatenate([vv, [0.0]])
    out = np.interp(eta, xs, vv, left=np.nan, right=np.nan)
    return out


def analyse_run(
    run: xr.Dataset,
    t_compare: float,
    mean_window: float,
    eta_points: int = 51,
    delta_nu_bounds: Sequence[float] = (0.02, 50.0),
    y_position: str = "mean",
    labels: dict | None = None,
) -> xr.Dataset:
    """Compare one run with the series solution (snapshot and window mean); see module docstring.

    Parameters
    ----------
    run : xr.Dataset
        A run file (contract in ``docs/pipeline.md``): ``vx(time, y)``, ``L_eff(time)``, optional
        ``y_mean(time, y)`` and ``count(time, y)``, attributes ``case, angle, spacing, nu, F_x``.
    t_compare : float (s)
        Comparison time; must be one of the run's output times (ValueError otherwise, or when it
        is past the end of the run).
    mean_window : float (s)
        Length of the averaging window ending at ``t_compare`` (0 = the snapshot alone); it must
        not start before t = 0.
    eta_points : int
        Points of the common ``eta = y / L_eff`` grid in [0, 1].
    delta_nu_bounds : (lo, hi)
        Search interval of the delta-nu fit, multiples of nu.
    y_position : 'mean' or 'nominal'
        Where each layer is compared with the series: its measured mean height or ``j l0``.
    labels : dict, optional
        Extra scalar coordinates to attach (for example ``{"variant": "paper"}`` in an ablation).
    """
    if y_position not in ("mean", "nominal"):
        raise ValueError(f"y_position={y_position!r} must be 'mean' or 'nominal'")
    if not (mean_window >= 0):
        raise ValueError(f"mean_window={mean_window!r} must be >= 0")
    a = run.attrs
    for key in ("case", "angle", "spacing", "nu", "F_x"):
        if key not in a:
            raise ValueError(f"run file lacks the attribute {key!r}")
    case = str(a["case"])
    if case not in SOLUTIONS:
        raise ValueError(f"unknown case {case!r}; expected one of {sorted(SOLUTIONS)}")
    sol = SOLUTIONS[case]
    F, nu = float(a["F_x"]), float(a["nu"])
    top_wall = case == "poiseuille"

    times = np.asarray(run["time"].values, dtype=float)
    it = _time_index(times, float(t_compare))
    t_start = float(t_compare) - float(mean_window)
    tol = 1e-9 * max(1.0, abs(float(t_compare)))
    if t_start < times[0] - tol:
        raise ValueError(
            f"mean_window={mean_window!r} s starts at {t_start!r} s, before the first output "
            f"({float(times[0])!r} s)"
        )
    win = np.flatnonzero((times >= t_start - tol) & (times <= float(t_compare) + tol))

    vx = np.asarray(run["vx"].transpose("time", "y").values, dtype=float)
    y_nom = np.asarray(run["y"].values, dtype=float)
    if "count" in run:
        cnt = np.asarray(run["count"].transpose("time", "y").values, dtype=float)
        vx = np.where(cnt > 0, vx, np.nan)
    ypos = np.broadcast_to(y_nom, vx.shape).copy()
    if y_position == "mean" and "y_mean" in run:
        ym = np.asarray(run["y_mean"].transpose("time", "y").values, dtype=float)
        ypos = np.where(np.isfinite(ym), ym, ypos)
    if "L_eff" in run:
        L_eff = np.asarray(run["L_eff"].values, dtype=float)
    else:
        L_eff = np.full(times.shape, float(a["L"]))

    eta = np.linspace(0.0, 1.0, int(eta_points))
    lo, hi = (float(b) for b in delta_nu_bounds)
    ny = y_nom.size
    res = {k: np.full(2, np.nan) for k in
           ("error_pct", "mse", "delta_nu", "delta_nu_rel", "nu_fit", "fit_rms",
            "v_exact_max", "v_sim_max", "L_eff")}
    bound = np.zeros(2, dtype="i1")
    prof_sim = np.full((2, eta.size), np.nan)
    prof_exact = np.full((2, eta.size), np.nan)
    lay_sim = np.full((2, ny), np.nan)
    lay_exact = np.full((2, ny), np.nan)
    lay_y = np.full((2, ny), np.nan)

    for k, comp in enumerate(COMPARISONS):
        if comp == "snapshot":
            idx = np.array([it])
        else:
            idx = win
        tt = times[idx]
        v = np.nanmean(vx[idx], axis=0) if idx.size > 1 else vx[idx[0]]
        yk = np.mean(ypos[idx], axis=0)
        Lk = float(np.mean(L_eff[idx]))
        tcol = tt[:, None]
        exact = np.mean(sol(yk[None, :], tcol, F, nu, Lk), axis=0)
        valid = np.isfinite(v)
        ve = np.where(valid, exact, np.nan)
        res["error_pct"][k] = nrmse_pct(v, ve)
        res["mse"][k] = mse(v, ve)
        res["v_exact_max"][k] = np.nanmax(ve) if np.any(valid) else np.nan
        res["v_sim_max"][k] = np.nanmax(v) if np.any(valid) else np.nan
        res["L_eff"][k] = Lk
        t_fit = tt[0] if tt.size == 1 else tcol
        y_fit = yk if tt.size == 1 else np.broadcast_to(yk, (tt.size, ny))
        fit = fit_delta_nu(y_fit, v, t_fit, F, nu, Lk, case=case, bounds=(lo, hi))
        res["delta_nu"][k] = fit.delta_nu
        res["delta_nu_rel"][k] = fit.delta_nu_rel
        res["nu_fit"][k] = fit.nu_fit
        res["fit_rms"][k] = fit.rms
        bound[k] = 1 if fit.at_bound else 0
        prof_sim[k] = _eta_profile(eta, yk, v, Lk, top_wall)
        prof_exact[k] = np.mean(sol(eta[None, :] * Lk, tcol, F, nu, Lk), axis=0)
        lay_sim[k], lay_exact[k], lay_y[k] = v, ve, yk

    # probe: Poiseuille centreline (layer nearest L/2), film surface (top layer)
    if top_wall:
        j = int(np.argmin(np.abs(y_nom - float(a.get("L", np.nanmean(L_eff))) / 2.0)))
    else:
        j = int(np.argmax(y_nom))
    py = ypos[:, j]
    pex = np.array([float(sol(py[i], times[i], F, nu, L_eff[i])) for i in range(times.size)])

    coords = {"comparison": list(COMPARISONS), "eta": eta, "y": y_nom, "time": times}
    ds = xr.Dataset(
        {
            **{name: ("comparison", val) for name, val in res.items()},
            "delta_nu_at_bound": ("comparison", bound),
            "vx_sim": (("comparison", "eta"), prof_sim),
            "vx_exact": (("comparison", "eta"), prof_exact),
            "layer_vx_sim": (("comparison", "y"), lay_sim),
            "layer_vx_exact": (("comparison", "y"), lay_exact),
            "layer_y": (("comparison", "y"), lay_y),
            "probe_vx_sim": ("time", vx[:, j]),
            "probe_vx_exact": ("time", pex),
            "probe_y": ("time", py),
            "t_compare": ((), float(t_compare)),
            "mean_window": ((), float(mean_window)),
        },
        coords=coords,
    )
    scalars = {"case": case, "angle": float(a["angle"]), "spacing": float(a["spacing"])}
    if "normal_gravity_scale" in a:
        scalars["normal_gravity_scale"] = float(a["normal_gravity_scale"])
    scalars.update(labels or {})
    ds = ds.assign_coords({k: v for k, v in scalars.items()})
    for stat in RUN_STATS:
        if stat in a:
            ds[stat] = ((), float(a[stat]))
    ds["run_config"] = ((), str(a.get("config", "")))
    ds["run_git_commit"] = ((), str(a.get("git_commit", "unknown")))
    ds = _set_attrs(ds)
    ds.attrs.update(_io.provenance({
        "t_compare": float(t_compare), "mean_window": float(mean_window),
        "eta_points": int(eta_points), "delta_nu_bounds": [lo, hi], "y_position": y_position,
    }))
    ds.attrs.update(
        title=f"mpsflow analysis of {case}, angle {a['angle']:g} deg, spacing {a['spacing']:g} m",
        case=case, angle=float(a["angle"]), spacing=float(a["spacing"]), nu=nu, F_x=F,
        window_start=float(times[win[0]]), n_window_times=int(win.size),
        y_position=y_position,
    )
    return ds


def _ordered(values, key):
    vals = list(dict.fromkeys(values))
    if key == "case":
        return sorted(vals, key=lambda c: (_CASE_ORDER.index(c) if c in _CASE_ORDER else 99, c))
    try:
        return sorted(vals)
    except TypeError:
        return vals


def collect(
    analyses: Iterable[xr.Dataset],
    dims: Sequence[str] = DEFAULT_DIMS,
    config: dict | None = None,
) -> xr.Dataset:
    """Stack per-run analysis datasets into one summary with dimensions ``dims``.

    Every analysis must carry the scalar coordinates named in ``dims`` (``analyse_run`` sets
    case, angle, spacing, normal_gravity_scale; others via its ``labels``).  Combinations not
    present are NaN ("" for strings); a duplicated combination is an error.  Scalars get
    dimensions ``dims + (comparison,)``, eta profiles ``dims + (comparison, eta)``, the probe
    history ``dims + (time,)`` on the union of output times.  ``convergence_order`` is fitted
    over ``spacing`` when it is one of the dims.
    """
    analyses = list(analyses)
    if not analyses:
        raise ValueError("collect needs at least one analysis dataset")
    dims = tuple(dims)
    keys = []
    for ds in analyses:
        try:
            key = tuple(ds.coords[d].item() for d in dims)
        except KeyError as err:
            raise ValueError(f"analysis dataset lacks the coordinate {err}") from None
        keys.append(key)
    if len(set(keys)) != len(keys):
        dup = [k for k in keys if keys.count(k) > 1][0]
        raise ValueError(f"duplicate run {dict(zip(dims, dup))} in collect")
    levels = {d: _ordered([k[i] for k in keys], d) for i, d in enumerate(dims)}
    shape = tuple(len(levels[d]) for d in dims)
    pos = [tuple(levels[d].index(k[i]) for i, d in enumerate(dims)) for k in keys]

    eta = analyses[0]["eta"].values
    times = np.unique(np.round(np.concatenate([ds["time"].values for ds in analyses]), 9))
    comp = list(COMPARISONS)

    def alloc(extra, dtype=float, fill=np.nan):
        return np.full(shape + extra, fill, dtype=dtype)

    comp_vars = ["error_pct", "mse", "delta_nu", "delta_nu_rel", "nu_fit", "fit_rms",
                 "v_exact_max", "v_sim_max", "L_eff"]
    out = {v: alloc((2,)) for v in comp_vars}
    out["delta_nu_at_bound"] = alloc((2,), dtype="i1", fill=-1)
    out["vx_sim"] = alloc((2, eta.size))
    out["vx_exact"] = alloc((2, eta.size))
    n_layer = max(ds["y"].size for ds in analyses)
    for v in ("layer_vx_sim", "layer_vx_exact", "layer_eta"):
        out[v] = alloc((2, n_layer))
    for v in ("probe_vx_sim", "probe_vx_exact", "probe_y"):
        out[v] = alloc((times.size,))
    scal = ["t_compare", "mean_window"] + list(RUN_STATS)
    for v in scal:
        out[v] = alloc(())
    out["run_config"] = np.full(shape, "", dtype=object)
    out["run_git_commit"] = np.full(shape, "", dtype=object)

    for ds, p in zip(analyses, pos):
        if not np.allclose(ds["eta"].values, eta):
            raise ValueError("all analyses must share the same eta grid")
        for v in comp_vars + ["delta_nu_at_bound"]:
            out[v][p] = ds[v].sel(comparison=comp).values
        out["vx_sim"][p] = ds["vx_sim"].sel(comparison=comp).values
        out["vx_exact"][p] = ds["vx_exact"].sel(comparison=comp).values
        ny = ds["y"].size
        for v in ("layer_vx_sim", "layer_vx_exact"):
            out[v][p + (slice(None), slice(0, ny))] = ds[v].sel(comparison=comp).values
        out["layer_eta"][p + (slice(None), slice(0, ny))] = (
            ds["layer_y"].sel(comparison=comp) / ds["L_eff"].sel(comparison=comp)).values
        ti = np.searchsorted(times, np.round(ds["time"].values, 9))
        for v in ("probe_vx_sim", "probe_vx_exact", "probe_y"):
            out[v][p + (ti,)] = ds[v].values
        for v in scal:
            if v in ds:
                out[v][p] = float(ds[v].values)
        out["run_config"][p] = str(ds["run_config"].values)
        out["run_git_commit"][p] = str(ds["run_git_commit"].values)

    data = {}
    for v, arr in out.items():
        if v in comp_vars or v == "delta_nu_at_bound":
            data[v] = (dims + ("comparison",), arr)
        elif v in ("vx_sim", "vx_exact"):
            data[v] = (dims + ("comparison", "eta"), arr)
        elif v.startswith("layer_"):
            data[v] = (dims + ("comparison", "layer"), arr)
        elif v.startswith("probe_"):
            data[v] = (dims + ("time",), arr)
        elif v in RUN_STATS and np.all(np.isnan(arr)):
            continue
        else:
            data[v] = (dims, arr.astype(str) if arr.dtype == object else arr)
    coords = {d: np.array(levels[d]) for d in dims}
    coords.update(comparison=comp, eta=eta, time=times, layer=np.arange(n_layer))
    summary = xr.Dataset(data, coords=coords)

    if "spacing" in dims:
        err = summary["error_pct"]
        other = [d for d in err.dims if d != "spacing"]
        stacked = err.transpose(*other, "spacing")
        sp = summary["spacing"].values
        flat = stacked.values.reshape(-1, sp.size)
        order = np.array([fit_order(sp, row)[0] for row in flat]).reshape(stacked.shape[:-1])
        summary["convergence_order"] = (tuple(other), order)

    summary = _set_attrs(summary)
    summary.attrs.update(_io.provenance(config))
    summary.attrs.update(
        title="mpsflow: numerical damping of MPS, error and viscosity variation against the series solutions",
        summary=(
            "error_pct and delta_nu per case, angle and spacing, for the snapshot at t_compare "
            "and the mean over the window before it; profiles on eta = y/L_eff; probe histories."
        ),
        n_runs=len(analyses),
    )
    return summary


def _label(v):
    return f"{v:g}" if isinstance(v, (float, np.floating, int, np.integer)) else str(v)


def table(summary: xr.Dataset, var: str, column_dim: str = "spacing") -> pd.DataFrame:
    """One variable of the summary as a wide table: rows = the other dims, columns = spacing."""
    da = summary[var]
    rows = [d for d in da.dims if d != column_dim]
    # case and comparison first, then the rest in summary order
    first = [d for d in ("case", "comparison") if d in rows]
    rows = first + [d for d in rows if d not in first]
    df = da.transpose(*rows, column_dim).to_dataframe(name=var)[var].unstack(column_dim)
    if var == "delta_nu_at_bound":
        df = df.astype("Int8").where(df >= 0)
    unit = summary[column_dim].attrs.get("units", "")
    df.columns = [f"{column_dim}={_label(c)}{(' ' + unit) if unit else ''}" for c in df.columns]
    df = df.reset_index()
    for d in rows:
        if df[d].dtype.kind == "f":
            df[d] = df[d].map(_label)
    return df


TABLE_VARS = {
    "error_pct": "%.4g",
    "delta_nu": "%.4e",
    "delta_nu_rel": "%.4g",
    "delta_nu_at_bound": None,
}


def tables(summary: xr.Dataset, outdir) -> list[Path]:
    """Write ``{var}.csv`` into ``outdir`` for each of ``TABLE_VARS`` (atomically); return paths.

    Each table has one row per (case, comparison, angle) and one column per spacing
    (``spacing=0.0002 m``, ...).  error_pct is in %, delta_nu in m2/s, delta_nu_rel is
    delta_nu/nu; delta_nu_at_bound is 1 where the fit ended on a bound.
    """
    outdir = Path(outdir)
    paths = []
    for var, fmt in TABLE_VARS.items():
        df = table(summary, var)
        text = df.to_csv(index=False, float_format=fmt) if fmt else df.to_csv(index=False)
        paths.append(_io.write_text_atomic(text, outdir / f"{var}.csv"))
    return paths


def config_json(config: dict) -> str:
    """Canonical JSON of a configuration mapping (for attributes and params)."""
    return json.dumps(config, sort_keys=True, default=str)


# ---- ablation and ensemble (issue 6) ------------------------------------------------------------
ABLATION_TABLE_VARS = {"error_pct": "%.4g", "delta_nu": "%.4e", "delta_nu_at_bound": None}
ABLATION_ROWS = ("variant", "normal_gravity_scale", "scheme_dt_max", "case", "angle", "spacing", "seed",
                 "comparison")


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
    df.columns = [f"{column_dim}={_label(c)}{(' ' + unit) if unit else ''}" for c in df.columns]
    df = df.reset_index()
    for d in order:
        if df[d].dtype.kind == "f":
            df[d] = df[d].map(_label)
    return df


def ablation_tables(ds: xr.Dataset, outdir, prefix: str = "ablation",
                    column_dim: str = "spacing", order_dim: str | None = "spacing") -> list[Path]:
    """Write ``{prefix}_{var}.csv`` for error_pct, delta_nu, delta_nu_at_bound (atomically).

    Rows: variant, normal_gravity_scale (or scheme_dt_max), case, angle, comparison; one column per
    ``column_dim`` value.  With ``order_dim`` (a dim of ``ds``), ``{prefix}_convergence_order.csv``
    is added: the fitted order p of error_pct ~ C x^p over ``order_dim`` (one column ``order_p``).
    Returns the paths written.
    """
    outdir = Path(outdir)
    paths = []
    for var, fmt in ABLATION_TABLE_VARS.items():
        df = wide_table(ds, var, column_dim)
        text = df.to_csv(index=False, float_format=fmt) if fmt else df.to_csv(index=False)
        paths.append(_io.write_text_atomic(text, outdir / f"{prefix}_{var}.csv"))
    if order_dim is not None and order_dim in ds.dims:
        p = convergence_orders(ds, order_dim)
        rows = [d for d in ABLATION_ROWS if d in p.dims]
        df = p.transpose(*rows).to_dataframe(name="order_p")["order_p"].reset_index()
        for d in rows:
            if df[d].dtype.kind == "f":
                df[d] = df[d].map(_label)
        paths.append(_io.write_text_atomic(df.to_csv(index=False, float_format="%.3f"),
                                           outdir / f"{prefix}_convergence_order.csv"))
    return paths


def convergence_orders(ds: xr.Dataset, dim: str = "spacing", var: str = "error_pct") -> xr.DataArray:
    """Order p of the least-squares fit ``log var = log C + p log dim`` along ``dim`` (NaN when
    fewer than two positive points), for every combination of the other dims."""
    da = ds[var]
    other = [d for d in da.dims if d != dim]
    x = np.asarray(ds[dim].values, dtype=float)
    st = da.transpose(*other, dim)
    flat = st.values.reshape(-1, x.size)
    p = np.array([fit_order(x, row)[0] for row in flat]).reshape(st.shape[:-1])
    out = xr.DataArray(p, dims=other, coords={d: st[d] for d in other})
    out.attrs.update(units="1", long_name=f"fitted order p of {var} ~ C {dim}^p")
    return out


SIGN_FLAGS = dict(flag_values=np.array([-1, 0, 1], dtype="i1"),
                  flag_meanings="negative_beyond_spread not_beyond_spread positive_beyond_spread")


def sign_verdict(values, axis: int = -1, k: float = 2.0):
    """Whether the sign of an ensemble mean is beyond its spread, along ``axis``.

    With the n finite members x_i, mean m and sample standard deviation s (ddof = 1), the sign
    is *beyond the spread* when n >= 2, ``|m| > k s / sqrt(n)`` (k = 2: about a 95 % interval of
    the mean) **and** every member has the sign of m.  Returns ``(verdict, n, m, s)`` with
    verdict = sign(m) (+1 / -1, int8) where that holds, else 0.
    """
    x = np.moveaxis(np.asarray(values, dtype=float), axis, -1)
    ok = np.isfinite(x)
    n = ok.sum(axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        m = np.where(n > 0, np.nansum(x, axis=-1) / np.maximum(n, 1), np.nan)
        dev2 = np.nansum((x - m[..., None]) ** 2, axis=-1)
        s = np.where(n > 1, np.sqrt(dev2 / np.maximum(n - 1, 1)), np.nan)
        sm = np.sign(m)
        same = np.all(~ok | (np.sign(x) == sm[..., None]), axis=-1)
        beyond = (n >= 2) & (sm != 0) & same & (np.abs(m) > k * s / np.sqrt(np.maximum(n, 1)))
    verdict = np.where(beyond, sm, 0).astype("i1")
    return verdict, n.astype("i4"), m, s


def ensemble_stats(collected: xr.Dataset, dim: str = "seed",
                   variables: Sequence[str] = ("error_pct", "delta_nu", "delta_nu_rel"),
                   k: float = 2.0) -> xr.Dataset:
    """Add the ensemble statistics over ``dim`` to a collected dataset (``collect(..., dims)``
    with ``dim`` among the dims): for each of ``variables`` ``{v}_mean``, ``{v}_std`` (sample,
    ddof = 1), ``{v}_min``, ``{v}_max``; ``n_members`` (finite delta_nu per cell);
    ``delta_nu_sem = delta_nu_std / sqrt(n)``; ``delta_nu_any_at_bound``; and the verdict
    ``delta_nu_sign`` of :func:`sign_verdict` (+1/-1: the sign of delta_nu is beyond the spread,
    0: it is not).  The per-member values stay in the dataset with their ``dim`` dimension.
    """
    ds = collected.copy()
    if dim not in ds.dims:
        raise ValueError(f"ensemble_stats: the dataset has no dimension {dim!r}")
    for v in variables:
        da = ds[v]
        units = da.attrs.get("units", "")
        name = da.attrs.get("long_name", v)
        for stat, fn in (("mean", lambda a: a.mean(dim, skipna=True)),
                         ("std", lambda a: a.std(dim, ddof=1, skipna=True)),
                         ("min", lambda a: a.min(dim, skipna=True)),
                         ("max", lambda a: a.max(dim, skipna=True))):
            out = fn(da)
            out.attrs = {"units": units, "long_name": f"ensemble {stat} over {dim} of: {name}"}
            if stat == "std":
                out.attrs["long_name"] += " (sample standard deviation, ddof=1)"
            ds[f"{v}_{stat}"] = out
    dn = ds["delta_nu"]
    other = [d for d in dn.dims if d != dim]
    verdict, n, _, s = sign_verdict(dn.transpose(*other, dim).values, axis=-1, k=k)
    ds["n_members"] = (tuple(other), n, {"units": "1",
                                         "long_name": f"ensemble members ({dim}s) with a finite delta_nu"})
    with np.errstate(invalid="ignore", divide="ignore"):
        sem = s / np.sqrt(np.maximum(n, 1))
    ds["delta_nu_sem"] = (tuple(other), sem, {
        "units": dn.attrs.get("units", "m2 s-1"),
        "long_name": "standard error of the ensemble mean of delta_nu: std / sqrt(n)"})
    ds["delta_nu_sign"] = (tuple(other), verdict, {
        "units": "1",
        "long_name": (f"sign of delta_nu beyond the ensemble spread: sign(mean) if n >= 2, "
                      f"|mean| > {k:g} std/sqrt(n) and every {dim} has that sign; else 0"),
        **SIGN_FLAGS})
    if "delta_nu_at_bound" in ds:
        b = (ds["delta_nu_at_bound"] == 1).any(dim).astype("i1")
        b.attrs = {"units": "1", "long_name": f"1 if any {dim}'s delta_nu fit ended on a search bound"}
        ds["delta_nu_any_at_bound"] = b
    ds.attrs.update(
        ensemble_dim=dim, verdict_k=float(k),
        verdict=(f"delta_nu_sign = sign(mean) where n >= 2, |mean| > {k:g} std/sqrt(n) (std with "
                 f"ddof=1) and all {dim}s share that sign; 0 = not beyond the ensemble spread"),
    )
    return ds


ENSEMBLE_COLUMNS = ("n_members",
                    "error_pct_mean", "error_pct_std", "error_pct_min", "error_pct_max",
                    "delta_nu_mean", "delta_nu_std", "delta_nu_sem", "delta_nu_min",
                    "delta_nu_max", "delta_nu_sign", "delta_nu_any_at_bound")


def ensemble_table(ens: xr.Dataset, dim: str = "seed") -> pd.DataFrame:
    """The ensemble statistics as one long table: rows variant, case, angle, spacing,
    comparison; columns :data:`ENSEMBLE_COLUMNS` and the member values ``delta_nu[{dim}=k]``."""
    rows = [d for d in ("variant", "case", "angle", "spacing", "comparison") if d in ens["delta_nu_mean"].dims]
    rows += [d for d in ens["delta_nu_mean"].dims if d not in rows]
    cols = [c for c in ENSEMBLE_COLUMNS if c in ens]
    df = ens[cols].transpose(*rows).to_dataframe()[cols]
    members = ens["delta_nu"].transpose(*rows, dim).to_dataframe(name="delta_nu")["delta_nu"].unstack(dim)
    members.columns = [f"delta_nu[{dim}={_label(c)}]" for c in members.columns]
    df = df.join(members).reset_index()
    for d in rows:
        if df[d].dtype.kind == "f":
            df[d] = df[d].map(_label)
    for c in ("n_members", "delta_nu_sign", "delta_nu_any_at_bound"):
        if c in df:
            df[c] = df[c].astype("Int64")
    return df


def write_ensemble_table(ens: xr.Dataset, path, dim: str = "seed") -> Path:
    """:func:`ensemble_table` written to ``path`` as CSV (atomically)."""
    df = ensemble_table(ens, dim)
    return _io.write_text_atomic(df.to_csv(index=False, float_format="%.5g"), path)
