"""Seeded-perturbation ensembles: statistics over the members and the delta-nu sign verdict.

``ensemble_stats(collected, dim='seed')`` adds mean / std / min / max over the members and
``delta_nu_sign`` (:func:`sign_verdict`); ``ensemble_table`` / ``write_ensemble_table`` give the
long table ``results/tables/ensemble.csv``.
"""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np
import pandas as pd
import xarray as xr

from . import io as _io
from .tables import label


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
    members.columns = [f"delta_nu[{dim}={label(c)}]" for c in members.columns]
    df = df.join(members).reset_index()
    for d in rows:
        if df[d].dtype.kind == "f":
            df[d] = df[d].map(label)
    for c in ("n_members", "delta_nu_sign", "delta_nu_any_at_bound"):
        if c in df:
            df[c] = df[c].astype("Int64")
    return df


def write_ensemble_table(ens: xr.Dataset, path, dim: str = "seed") -> Path:
    """:func:`ensemble_table` written to ``path`` as CSV (atomically)."""
    df = ensemble_table(ens, dim)
    return _io.write_text_atomic(df.to_csv(index=False, float_format="%.5g"), path)
