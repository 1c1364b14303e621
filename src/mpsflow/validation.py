"""The flows beyond the paper against their references (the ``validation`` target).

``collect(entries)`` stacks each run's ``Case.analyse`` over (preset, spacing), one block of
variables per flow named ``{case}_{var}`` (its own time axis ``{case}_time``, transient times
``{case}_t_transient`` and layers ``{case}_layer``, padded with NaN where a coarser spacing has
fewer), into ``results/validation.nc``; ``table(ds, case)`` is the flow's table (one row per
preset and spacing, its scalars as columns) and ``Case.plot`` its figure.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Iterable

import numpy as np
import pandas as pd
import xarray as xr

from . import io as _io
from .cases import get
from .scheme import PRESETS, Scheme

VALIDATION_DIMS = ("preset", "spacing")
#: dimensions of an analysis whose values become table columns (the rest: figures only)
SHORT_DIMS = ("t_transient", "column")


#: attributes of the flows' own coordinates, by the name ``Case.analyse`` gives them
_COORD_ATTRS = {
    "time": {"units": "s", "long_name": "output time"},
    "t_transient": {"units": "s", "long_name": "time of a transient comparison"},
    "layer": {"units": "1", "long_name": "fluid layer index (its height: layer_y)"},
    "column": {"long_name": "Martin & Moyce's column width a (inches) of the data compared"},
    "particle": {"units": "1", "long_name": "fluid particle index"},
    "snap": {"units": "s", "long_name": "snapshot time"},
}


def _own_dims(ds: xr.Dataset, case: str) -> xr.Dataset:
    """Rename the analysis' dims to the flow's own, layers by index (their heights kept)."""
    ren = {d: f"{case}_{'layer' if d == 'y' else d}" for d in ds.dims}
    out = ds.rename({d: n for d, n in ren.items()})
    if f"{case}_layer" in out.dims:
        out = out.assign(layer_y=(f"{case}_layer", ds["y"].values,
                                  {"units": "m", "long_name": "nominal height of the layer"}))
    out = out.rename({v: f"{case}_{v}" for v in out.data_vars})
    # index dims (layers, particles) by number, so runs with fewer are padded with NaN
    return out.assign_coords({d: np.arange(out.sizes[d]) for d in out.dims
                              if d in (f"{case}_layer", f"{case}_particle")})


def _over_preset(run, preset) -> str:
    """The run's scheme options that differ from its preset's ('key=value ...', '' if none)."""
    want = Scheme.from_dict(PRESETS[preset]).to_dict()
    got = {k[len("scheme_"):]: v for k, v in run.attrs.items() if k.startswith("scheme_")}
    diff = []
    for k, v in sorted(want.items()):
        if k in got and str(int(v) if isinstance(v, bool) else v) != str(got[k]):
            diff.append(f"{k}={got[k]}")
    return " ".join(diff)


#: results whose spread over a run's twins means nothing (a measured speed)
NO_SPREAD = ("particle_steps_per_s",)


def _spread(main: xr.Dataset, twins: list[xr.Dataset], case: str) -> xr.Dataset:
    """``{var}_spread``: max - min of each floating-point result of a table (dims preset x
    spacing, and at most one short dimension) over the run and its twins (counts, integers,
    have none)."""
    pre = f"{case}_"
    out = {}
    for v, da in main.data_vars.items():
        extra = [d[len(pre):] for d in da.dims if d not in VALIDATION_DIMS]
        if (da.dtype.kind != "f" or v[len(pre):] in NO_SPREAD or len(extra) > 1
                or (extra and extra[0] not in SHORT_DIMS)):
            continue
        stack = xr.concat([da] + [w[v] for w in twins], dim="member", join="outer")
        out[f"{v}_spread"] = (stack.max("member") - stack.min("member")).assign_attrs(
            units=da.attrs.get("units", ""), long_name=f"spread (max - min) of {v} over the "
            f"run and its {len(twins)} twin(s) (their options: the attribute 'twins')")
    return xr.Dataset(out)


def collect(entries: Iterable[tuple[str, str, float, xr.Dataset]], config: dict | None = None,
            twins: Iterable[tuple[str, str, float, int, xr.Dataset]] = ()) -> xr.Dataset:
    """``entries``: (case, preset, spacing, run dataset); ``twins``: (case, preset, spacing,
    twin index, run dataset) of the cases' twin runs (``study.validation_twin_runs``).  Returns
    the stacked analyses of every flow (see the module docstring), with each result's spread
    over a run and its twins where it has some; a duplicated run is an error, and so is a twin
    without its run."""
    twins = list(twins)
    twin_runs: dict[tuple, dict] = {}
    for case, preset, spacing, k, run in twins:
        key = (case, preset, float(spacing))
        if k in twin_runs.setdefault(key, {}):
            raise ValueError(f"duplicate twin {k} of {case}, preset {preset}, spacing "
                             f"{spacing:g}")
        twin_runs[key][k] = run
    by_case: dict[str, dict] = {}
    commits, hosts = set(), set()

    def analysed(case, preset, spacing, run):
        commits.add(str(run.attrs.get("git_commit", "unknown")))
        hosts.add(str(run.attrs.get("host", "unknown")))
        res = get(case).analyse(run).assign(scheme_over_preset=((), _over_preset(run, preset), {
            "long_name": "scheme options of the run that differ from its preset's"}))
        return _own_dims(res, case).expand_dims(preset=[preset], spacing=[float(spacing)])

    for case, preset, spacing, run in entries:
        key = (preset, float(spacing))
        cell = by_case.setdefault(case, {})
        if key in cell:
            raise ValueError(f"duplicate run {case}, preset {preset}, spacing {spacing:g}")
        cell[key] = analysed(case, preset, spacing, run)
        mine = twin_runs.pop((case, preset, float(spacing)), {})
        if mine:
            others = [analysed(case, preset, spacing, mine[k]) for k in sorted(mine)]
            cell[key] = xr.merge([cell[key], _spread(cell[key], others, case)],
                                 combine_attrs="override")
    if twin_runs:
        case, preset, spacing = next(iter(twin_runs))
        raise ValueError(f"twin of {case}, preset {preset}, spacing {spacing:g} without its run")
    blocks = []
    for case, cells in by_case.items():
        presets = list(dict.fromkeys(k[0] for k in cells))
        # "override": the variables keep the attributes of the first cell (units, long_name)
        rows = [xr.concat([cells[(p, s)] for s in sorted({k[1] for k in cells if k[0] == p})],
                          dim="spacing", join="outer", combine_attrs="override")
                for p in presets]
        blocks.append(xr.concat(rows, dim="preset", join="outer", combine_attrs="override"))
    ds = xr.merge(blocks, join="outer", combine_attrs="override")
    for case in by_case:
        for coord, a in _COORD_ATTRS.items():
            if f"{case}_{coord}" in ds.variables:
                ds[f"{case}_{coord}"].attrs.update(a)
    ds["spacing"].attrs.update(units="m", long_name="initial particle spacing l0")
    ds["preset"].attrs["long_name"] = "scheme preset (mpsflow simulate --preset)"
    ds.attrs.update(_io.provenance(config or {}))
    ds.attrs["title"] = "mpsflow validation: flows beyond the paper against their references"
    ds.attrs["cases"] = " ".join(by_case)
    ds.attrs["n_runs"] = sum(len(cells) for cells in by_case.values()) + len(twins)
    if config and "validation" in config:
        ds.attrs["twins"] = json.dumps({c: (config["validation"].get(c) or {}).get("twins", [])
                                        for c in by_case}, sort_keys=True)
    ds.attrs["run_git_commits"] = " ".join(sorted(commits))
    ds.attrs["run_hosts"] = "; ".join(sorted(hosts))
    return ds


def flow(ds: xr.Dataset, case: str) -> xr.Dataset:
    """The variables of one flow, with their names and dims as ``Case.analyse`` gives them."""
    pre = f"{case}_"
    sub = ds[[v for v in ds.data_vars if v.startswith(pre)]]
    sub = sub.rename({v: v[len(pre):] for v in sub.data_vars})
    return sub.rename({d: d[len(pre):] for d in sub.dims if d.startswith(pre)})


def table(ds: xr.Dataset, case: str) -> pd.DataFrame:
    """One row per (preset, spacing): the flow's scalars, and a column per transient time."""
    f = flow(ds, case)
    df = f[[v for v in f.data_vars if set(f[v].dims) == set(VALIDATION_DIMS)]].to_dataframe()
    for v in f.data_vars:  # one more short dimension (transient times, data sets): a column each
        extra = [d for d in f[v].dims if d not in VALIDATION_DIMS]
        if len(extra) == 1 and extra[0] in SHORT_DIMS:
            d = extra[0]
            for val in f[d].values:
                label = f"t={val:g} s" if d == "t_transient" else f"{val}"
                df[f"{v} {label}"] = f[v].sel({d: val}).transpose(*VALIDATION_DIMS).values.ravel()
    numeric = [c for c in df.columns if c != "scheme_over_preset"]
    df = df.dropna(how="all", subset=numeric).reset_index()  # the spacings of other flows
    df["spacing"] = df["spacing"].map(lambda s: f"{s:g}")
    return df


def write_tables(ds: xr.Dataset, outdir) -> list[Path]:
    """``validation_{case}.csv`` of every flow in ``ds`` (atomically)."""
    paths = []
    for case in ds.attrs["cases"].split():
        text = table(ds, case).to_csv(index=False, float_format="%.5g")
        paths.append(_io.write_text_atomic(text, Path(outdir) / f"validation_{case}.csv"))
    return paths


def write_figures(ds: xr.Dataset, outdir) -> list[Path]:
    """``validation_{case}.png`` of every flow (``Case.plot``)."""
    return [get(c).plot(flow(ds, c), Path(outdir) / f"validation_{c}.png")
            for c in ds.attrs["cases"].split()]


