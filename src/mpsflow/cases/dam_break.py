"""Dam break in a closed tank (Martin & Moyce 1952; the MPS geometry of Koshizuka & Oka 1996).

A water column of width a and height 2a (n^2 = 2) stands at rest against the left wall of a
tank tank_width wide and tank_height tall, open at the top, and collapses under gravity (0, -g).
Walls: the bottom and both sides are a wall layer with two dummy layers behind it, the corners
filled with dummies.  The box is not periodic: the search grid is periodic in x, and the tank
sits in it with a gap of ``GAP`` spacings beyond the right wall's dummies, wider than any
neighbour cutoff (re + skin < 6 l0), so no pair ever spans the periodic seam.

The run file records, at every output, the surge front z (the largest x of a fluid particle,
from the left wall's plane), the residual column height eta (the highest fluid particle within
1.5 l0 of the left wall) and the fluid particles outside the tank.  ``analyse`` compares
Z = z/a against T = t sqrt(2 g / a) with Martin & Moyce's n^2 = 2 surge-front data
(``mpsflow/data/martin_moyce_1952_n2_2.csv``, its source in its header) for T <= ``T_MAX``, and
reports H = eta / (2a) against t sqrt(g / a) (no experimental values of it are in the data file).
"""
from __future__ import annotations

from importlib import resources

import numpy as np
import pandas as pd
import xarray as xr

from ..kernels import DUMMY, FLUID, WALL
from ..scheme import ConfigError
from .base import Case, Layout, Param, Particles, check_divides, perturb

GAP = 8          # spacings of empty search grid beyond the right wall's dummies
T_MAX = 3.0      # the comparison with the surge-front data: T <= T_MAX
DATA = "martin_moyce_1952_n2_2.csv"


def experiment() -> pd.DataFrame:
    """Martin & Moyce's n^2 = 2 surge front: columns a_inch, T, Z."""
    with resources.files("mpsflow.data").joinpath(DATA).open() as fh:
        return pd.read_csv(fh, comment="#")


def _geometry(params):
    o = CASE.options(params)
    return o["a"], o["tank_width"], o["tank_height"]


def check(params):
    a, W, Ht = _geometry(params)
    if not a < W:
        raise ConfigError(f"dam_break.a={a!r}: the column must be narrower than the tank, "
                          f"dam_break.tank_width={W!r}")
    if not 2 * a <= Ht:
        raise ConfigError(f"dam_break.a={a!r}: the column (height 2a = {2 * a:g} m) must fit "
                          f"under dam_break.tank_height={Ht!r}")
    check_divides(params.spacing, "dam_break.a", a, 4)
    check_divides(params.spacing, "dam_break.tank_width", W, 1)
    check_divides(params.spacing, "dam_break.tank_height", Ht, 1)


def build(params) -> Layout:
    a, W, Ht = _geometry(params)
    l0 = params.spacing
    x0 = 3 * l0                        # the left wall's plane; its dummies at l0, 2 l0
    na, nh = round(a / l0), round(2 * a / l0)
    nw, nt = round(W / l0), round(Ht / l0)
    Lx = CASE.box_length(params)
    p = Particles()
    p.add(x0 + np.arange(1, na + 1) * l0, np.arange(1, nh + 1) * l0, FLUID, np.nan, 0.0)
    bottom_x = x0 + np.arange(0, nw + 1) * l0
    p.add(bottom_x, [0.0], WALL, 0.0, 1.0)
    p.add(bottom_x, [-l0, -2 * l0], DUMMY, 0.0, 1.0)
    corners = np.concatenate([x0 - np.array([2.0, 1.0]) * l0, x0 + W + np.array([1.0, 2.0]) * l0])
    p.add(corners, [0.0, -l0, -2 * l0], DUMMY, 0.0, 1.0)
    side_y = np.arange(1, nt + 1) * l0
    for xw, out in ((x0, -1.0), (x0 + W, 1.0)):  # side walls: normal 0 (no mirror image)
        p.add([xw], side_y, WALL, 0.0, 0.0)
        p.add([xw + out * l0, xw + 2 * out * l0], side_y, DUMMY, 0.0, 0.0)
    x, y, kind, plane, normal, _ = p.arrays()
    perturb(params, x, y, kind, Lx)
    return Layout(x=x, y=y, kind=kind, plane=plane, normal=normal, layer_y=np.zeros(0), Lx=Lx,
                  ymin=-3 * l0, ymax=Ht + 3 * l0, y_low=0.0, y_high=10.0 * Ht,
                  has_top_wall=False, x_low=x0, x_high=x0 + W)


def record(sim, rec):
    """Surge front z, residual height eta (m) and the fluid particles outside the tank."""
    fl = sim.kind == FLUID
    l0 = sim.l0
    x = sim.x[fl] - 3 * l0
    y = sim.y[fl]
    W = _geometry(sim.params)[1]
    near = x < 1.5 * l0
    return {"front": float(x.max()), "column_height": float(y[near].max()) if near.any()
            else float("nan"), "n_outside": float(((x <= 0) | (x >= W)).sum())}


SERIES = {
    "front": {"units": "m", "long_name": "surge front z: largest x of a fluid particle, from "
                                         "the left wall"},
    "column_height": {"units": "m", "long_name": "residual column height eta: highest fluid "
                                                 "particle within 1.5 l0 of the left wall"},
    "n_outside": {"units": "1", "long_name": "fluid particles outside the tank"},
}


def _analyse_series(run: xr.Dataset) -> xr.Dataset:
    """Z(T) and H(T') of the run, and the error of Z against the data at T <= T_MAX: for each
    of Martin & Moyce's two columns, the RMS and the largest |Z_sim - Z_exp| at their times."""
    a, g = float(run.attrs["a"]), float(run.attrs["g"])
    t = run["time"].values
    T = t * np.sqrt(2 * g / a)
    Z = run["front"].values / a
    H = run["column_height"].values / (2 * a)
    exp = experiment()
    rms, worst, npts = [], [], []
    sizes = sorted(exp["a_inch"].unique())
    for size in sizes:
        e = exp[(exp["a_inch"] == size) & (exp["T"] <= min(T_MAX, T[-1]))]
        d = np.interp(e["T"].values, T, Z) - e["Z"].values
        rms.append(float(np.sqrt(np.mean(d**2))) if d.size else np.nan)
        worst.append(float(np.max(np.abs(d))) if d.size else np.nan)
        npts.append(d.size)
    return xr.Dataset(dict(
        Z=("time", Z, {"units": "1", "long_name": "surge front z / a"}),
        H=("time", H, {"units": "1", "long_name": "residual column height eta / (2a)"}),
        T=("time", T, {"units": "1", "long_name": "t sqrt(2 g / a)"}),
        T_height=("time", t * np.sqrt(g / a), {"units": "1", "long_name": "t sqrt(g / a)"}),
        Z_error_rms=("column", rms, {"units": "1", "long_name": f"RMS of Z - Z_exp, T <= {T_MAX:g}"}),
        Z_error_max=("column", worst, {"units": "1", "long_name": f"max |Z - Z_exp|, T <= {T_MAX:g}"}),
        Z_points=("column", npts, {"units": "1", "long_name": "data points of the column "
                                   f"compared (T <= {T_MAX:g} and within the run)"}),
        n_outside_max=((), int(np.max(run["n_outside"].values)), {
            "units": "1", "long_name": "most fluid particles outside the tank at one output"}),
        n_particles=((), int(run.attrs["n_fluid"] + run.attrs["n_wall"] + run.attrs["n_dummy"]),
                     {"units": "1", "long_name": "particles (fluid, wall and dummy)"}),
        steps=((), int(run.attrs["steps"]), {"units": "1", "long_name": "time steps"}),
        particle_steps_per_s=((), float(run.attrs.get("particle_steps_per_s", np.nan)), {
            "units": "s-1", "long_name": "particle-steps per wall-clock second of the run"})),
        coords=dict(time=t, column=[f"a={s:g}in" for s in sizes]))


#: snapshot times (s) the figure draws when the runs hold particle snapshots
SNAPSHOT_TIMES = (0.1, 0.2, 0.3)


def _snapshots(run, out):
    """The fluid particles' positions at SNAPSHOT_TIMES (those the run holds), into ``out``."""
    if "snapshot_time" not in run.coords:
        return out
    st = run["snapshot_time"].values
    idx = [int(np.argmin(np.abs(st - t))) for t in SNAPSHOT_TIMES
           if np.min(np.abs(st - t)) < 1e-9 + 1e-6 * t]
    if not idx:
        return out
    fl = run["particle_kind"].values == FLUID
    return out.assign(
        snap_x=(("snap", "particle"),
                run["particle_x"].values[idx][:, fl] - 3 * float(run.attrs["spacing"]),
                {"units": "m", "long_name": "fluid particle x from the left wall"}),
        snap_y=(("snap", "particle"), run["particle_y"].values[idx][:, fl],
                {"units": "m", "long_name": "fluid particle height above the bottom"}),
    ).assign_coords(snap=st[idx])  # its attributes: validation._COORD_ATTRS


def analyse(run: xr.Dataset) -> xr.Dataset:
    """``_analyse_series`` (Z(T), H(T'), the error of Z against the data) and, where the run
    holds particle snapshots, the fluid's positions at SNAPSHOT_TIMES."""
    return _snapshots(run, _analyse_series(run))


def plot(f: xr.Dataset, path):
    """Z(T) with the data points, H(t sqrt(g/a)), and the finest paper run's particles."""
    import matplotlib.pyplot as plt

    from ..plots import _colors, _save

    exp = experiment()
    presets = [str(p) for p in f["preset"].values]
    spacings = f["spacing"].values
    has_snap = "snap_x" in f
    nsnap = f.sizes.get("snap", 0) if has_snap else 0
    fig = plt.figure(figsize=(12, 8 if nsnap else 4))
    grid = fig.add_gridspec(2 if nsnap else 1, max(nsnap, 2))
    half = max(nsnap, 2) // 2
    axes = [fig.add_subplot(grid[0, :half]), fig.add_subplot(grid[0, half:])]
    spacings = [sp for sp in spacings if np.isfinite(f["Z"].sel(spacing=sp)).any()]
    cols = _colors(len(spacings))
    for pre, ls in zip(presets, ("-", "--", ":")):
        for c, sp in zip(cols, spacings):
            one = f.sel(preset=pre, spacing=sp)
            if not np.isfinite(one["Z"]).any():
                continue
            axes[0].plot(one["T"].values, one["Z"].values, ls, color=c,
                         label=f"{pre}, l0 = {sp * 1e3:g} mm")
            axes[1].plot(one["T_height"].values, one["H"].values, ls, color=c)
    for size, mk in zip(sorted(exp["a_inch"].unique()), "os"):
        e = exp[exp["a_inch"] == size]
        axes[0].plot(e["T"], e["Z"], mk, mfc="none", color="k",
                     label=f"Martin & Moyce, a = {size:g} in")
    axes[0].axvline(T_MAX, color="0.7", lw=0.8)
    axes[0].set(xlim=(0, 3.5), ylim=(1, 4.5), xlabel="T = t sqrt(2g/a)", ylabel="Z = z/a",
                title="surge front")
    axes[0].legend(fontsize=6)
    axes[1].set(xlabel="t sqrt(g/a)", ylabel="H = eta/(2a)", title="residual column height")
    runs = [(p, sp) for sp in sorted(spacings) for p in presets
            if has_snap and np.isfinite(f["snap_x"].sel(preset=p, spacing=sp)).any()]
    if runs:  # the finest run with snapshots, one panel per snapshot time
        pre, sp = runs[0]
        one = f.sel(preset=pre, spacing=sp)
        xmax = float(np.nanmax(one["snap_x"].values))
        for k in range(nsnap):
            ax = fig.add_subplot(grid[1, k])
            ax.set_xlim(0.0, xmax)
            ax.plot(one["snap_x"].values[k], one["snap_y"].values[k], ".", ms=1.0, color="C0")
            ax.set(aspect="equal", xlabel="x from the left wall (m)", ylabel="y (m)",
                   title=f"{pre}, l0 = {sp * 1e3:g} mm, t = {float(one['snap'][k]):g} s")
    fig.suptitle("dam break, n^2 = 2")
    return _save(fig, path)


CASE = Case(
    name="dam_break",
    title="dam break",
    build=build,
    defaults={"spacing": 0.00365, "t_end": 0.3, "output_interval": 0.005},
    force=lambda params: (0.0, -params.g),
    parameters=(Param("a", 0.146, "width of the water column (m); its height is 2a"),
                Param("tank_width", 0.584, "inner width of the tank (m)"),
                Param("tank_height", 0.438, "height of the tank's side walls (m)")),
    check=check,
    record=record,
    series=SERIES,
    run_attrs=lambda params: dict(zip(("a", "tank_width", "tank_height"), _geometry(params))),
    analyse=analyse,
    plot=plot,
    box_length=lambda params: _geometry(params)[1] + (6 + GAP) * params.spacing,
)
