"""Pictures of the particles, drawn from the snapshots of a run file (``snapshots.py``).

``plot_snapshot`` draws one snapshot, the fluid particles coloured by a field of ``FIELDS``
(free-surface particles ringed black), wall particles dark grey and dummies light grey, each a
disc of diameter l0 in data units; ``animate`` writes a GIF over the snapshots (matplotlib's
PillowWriter: pillow comes with matplotlib).  ``plot_damping_field`` and ``plot_row_force`` are
the pipeline's figures of docs/damping.md §5: runs side by side, coloured by the pressure's
deviation from hydrostatic and by u / u_exact, and the time history of one layer's mean x-force
from the pressure gradient against the body force.  Files are written atomically.
"""
from __future__ import annotations

import math
import sys
import tempfile
import time as _time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import xarray as xr  # noqa: E402
from matplotlib.animation import PillowWriter  # noqa: E402
from matplotlib.collections import EllipseCollection  # noqa: E402
from matplotlib.colors import Normalize, TwoSlopeNorm  # noqa: E402

from .io import atomic_write  # noqa: E402
from .kernels import DUMMY, FLUID, WALL  # noqa: E402
from .snapshots import row_mean_ax_pressure, snapshot_index  # noqa: E402

WALL_COLOUR, DUMMY_COLOUR = "0.25", "0.8"


def _pressure(ds, i):
    return ds["particle_pressure"].values[i]


def _speed(ds, i):
    return np.hypot(ds["particle_u"].values[i], ds["particle_v"].values[i])


def _vx(ds, i):
    return ds["particle_u"].values[i]


def _pnd(ds, i):
    return ds["particle_pnd"].values[i] / float(ds["particle_pnd"].attrs["n0"])


def _leff(ds, i):
    """The length of the series solution at snapshot i (the run's L_eff at that time)."""
    t = float(ds["snapshot_time"].values[i])
    if "L_eff" in ds:
        return float(np.interp(t, ds["time"].values, ds["L_eff"].values))
    return float(ds.attrs["L"])


def _case(ds):
    """The run's ``cases.Case``."""
    from .cases import get

    return get(str(ds.attrs.get("case")))


def pressure_deviation(ds, i):
    """P - P_hydrostatic (Pa).  P_hydrostatic = rho F_y (y - H): in the film H = L_eff (P = 0 at
    the surface); the closed channel's pressure level floats (docs/damping.md §2a), so there the
    level is the fluid particles' mean and only the deviation from rho F_y y is shown."""
    rho, fy = float(ds.attrs["rho"]), float(ds.attrs["F_y"])
    y = ds["particle_y"].values[i]
    dev = ds["particle_pressure"].values[i] - rho * fy * y
    fluid = ds["particle_kind"].values == FLUID
    if _case(ds).surface_rule:
        return dev + rho * fy * _leff(ds, i)
    return dev - dev[fluid].mean()


def vx_ratio(ds, i):
    """u_x / u_exact(y, t): the particle's velocity over the series solution at its height
    (paper Eqs. 10, 11, ``analytic``); 1 = no damping."""
    a = ds.attrs
    t = float(ds["snapshot_time"].values[i])
    y = ds["particle_y"].values[i]
    fn = _case(ds).solution
    if fn is None:  # no series solution of the layers' velocity
        return np.full(ds["particle_u"].values[i].shape, np.nan)
    exact = fn(np.clip(y, 0.0, None), t, float(a["F_x"]), float(a["nu"]), _leff(ds, i))
    with np.errstate(invalid="ignore", divide="ignore"):
        return ds["particle_u"].values[i] / exact


#: field name -> (values of snapshot i, colour-bar label with units, colour map, centre or None)
FIELDS = {
    "pressure": (_pressure, "pressure P (Pa)", "viridis", None),
    "speed": (_speed, "speed |u| (m/s)", "viridis", None),
    "vx": (_vx, "velocity u_x (m/s)", "viridis", None),
    "pnd": (_pnd, "particle number density n / n0 (1)", "RdBu_r", 1.0),
    "pressure_deviation": (pressure_deviation, "P - P_hydrostatic (Pa)", "RdBu_r", 0.0),
    "vx_ratio": (vx_ratio, "u_x / u_exact (1)", "RdBu_r", 1.0),
}


def field_values(ds, field, i):
    """The field's value at every particle of snapshot i (only fluid particles are drawn)."""
    return FIELDS[field][0](ds, i)


def _norm(values, centre, lo=None, hi=None):
    v = values[np.isfinite(values)]
    lo = float(v.min()) if lo is None and v.size else lo
    hi = float(v.max()) if hi is None and v.size else hi
    lo, hi = (0.0, 1.0) if lo is None or hi is None else (lo, hi)
    if centre is None:
        return Normalize(lo, hi if hi > lo else lo + 1e-12)
    half = max(abs(hi - centre), abs(centre - lo), 1e-12)
    return TwoSlopeNorm(centre, centre - half, centre + half)


def _discs(ax, x, y, l0, **kw):
    col = EllipseCollection(np.full(x.size, 0.95 * l0), np.full(x.size, 0.95 * l0),
                            np.zeros(x.size), units="xy", offsets=np.column_stack([x, y]),
                            offset_transform=ax.transData, **kw)
    ax.add_collection(col)
    return col


class _Panel:
    """One snapshot drawn in ``ax``; ``update(i)`` moves it to snapshot i (animations)."""

    def __init__(self, ax, ds, field, i, norm):
        self.ds, self.field = ds, field
        kind = ds["particle_kind"].values
        self.fluid = kind == FLUID
        l0 = float(ds.attrs["spacing"])
        x, y = ds["particle_x"].values[i], ds["particle_y"].values[i]
        for k, colour in ((WALL, WALL_COLOUR), (DUMMY, DUMMY_COLOUR)):
            m = kind == k
            _discs(ax, x[m], y[m], l0, facecolors=colour, edgecolors="none")
        _, _, cmap, _ = FIELDS[field]
        self.col = _discs(ax, x[self.fluid], y[self.fluid], l0, cmap=cmap, norm=norm,
                          linewidths=0.6)
        self.update(i)
        lx = float(ds.attrs["periodic_length"])
        ax.set_xlim(-0.5 * l0, lx + 0.5 * l0)
        ax.set_ylim(float(y.min()) - l0, float(y.max()) + l0)
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")

    def update(self, i):
        ds, fl = self.ds, self.fluid
        x, y = ds["particle_x"].values[i][fl], ds["particle_y"].values[i][fl]
        self.col.set_offsets(np.column_stack([x, y]))
        self.col.set_array(np.ma.masked_invalid(field_values(ds, self.field, i)[fl]))
        surf = ds["particle_free_surface"].values[i][fl].astype(bool)
        edge = np.zeros((fl.sum(), 4))
        edge[surf] = (0.0, 0.0, 0.0, 1.0)
        self.col.set_edgecolors(edge)


def _title(ds, i):
    a = ds.attrs
    t = float(ds["snapshot_time"].values[i])
    return (f"{a.get('case', '')}, {float(a['angle']):g} deg, l0 = {1e3 * float(a['spacing']):g}"
            f" mm, t = {t:.4g} s")


def _legend_note(ax):
    ax.text(0.0, 1.0, "dark grey: wall, light grey: dummy, black ring: free surface",
            transform=ax.transAxes, fontsize=7, va="bottom")


def _save_png(fig, path) -> Path:
    try:
        return atomic_write(path, lambda tmp: fig.savefig(tmp, format="png", dpi=120,
                                                          bbox_inches="tight"))
    finally:
        plt.close(fig)


def _all_values(ds, field, indices):
    fl = ds["particle_kind"].values == FLUID
    return np.concatenate([field_values(ds, field, i)[fl] for i in indices])


def plot_snapshot(ds: xr.Dataset, field: str, time: float, path) -> Path:
    """The particles of the snapshot nearest ``time``, coloured by ``field`` (PNG)."""
    i = snapshot_index(ds, time)
    fig, ax = plt.subplots(figsize=(6.4, 6.0))
    norm = _norm(_all_values(ds, field, [i]), FIELDS[field][3])
    panel = _Panel(ax, ds, field, i, norm)
    fig.colorbar(panel.col, ax=ax, label=FIELDS[field][1], shrink=0.85)
    ax.set_title(_title(ds, i), fontsize=9, pad=14)
    _legend_note(ax)
    return _save_png(fig, path)


def animate(ds: xr.Dataset, field: str, path, fps: float = 10.0, progress: bool = True) -> Path:
    """A GIF of every snapshot, coloured by ``field`` on one colour scale (the range over all
    snapshots); progress on stderr every few seconds."""
    n = ds.sizes["snapshot_time"]
    fig, ax = plt.subplots(figsize=(6.4, 6.0))
    norm = _norm(_all_values(ds, field, range(n)), FIELDS[field][3])
    panel = _Panel(ax, ds, field, 0, norm)
    fig.colorbar(panel.col, ax=ax, label=FIELDS[field][1], shrink=0.85)
    _legend_note(ax)
    title = ax.set_title(_title(ds, 0), fontsize=9, pad=14)

    def write(tmp):
        # PillowWriter picks the format from the file name: write a .gif, then move it to tmp
        with tempfile.TemporaryDirectory(dir=Path(tmp).parent) as d:
            gif = Path(d) / "animation.gif"
            writer = PillowWriter(fps=fps)
            last = _time.perf_counter()
            with writer.saving(fig, str(gif), dpi=100):
                for i in range(n):
                    panel.update(i)
                    title.set_text(_title(ds, i))
                    writer.grab_frame()
                    now = _time.perf_counter()
                    if progress and (now - last > 2.0 or i == n - 1):
                        print(f"[mpsflow] animation: frame {i + 1} / {n}", file=sys.stderr,
                              flush=True)
                        last = now
            Path(gif).replace(tmp)

    try:
        return atomic_write(path, write)
    finally:
        plt.close(fig)


# ---- the pipeline's damping figures (docs/damping.md §5) --------------------------------------
def plot_damping_field(runs: dict[str, xr.Dataset], field: str, times, path,
                       limit: float | None = None) -> Path:
    """Rows: ``times``; columns: the runs (name -> run dataset with snapshots), particles
    coloured by ``field`` on one colour scale (``limit``: its half-range about the centre;
    default: the largest deviation drawn)."""
    names = list(runs)
    idx = {n: [snapshot_index(runs[n], t) for t in times] for n in names}
    centre = FIELDS[field][3]
    vals = np.concatenate([_all_values(runs[n], field, idx[n]) for n in names])
    lo, hi = (centre - limit, centre + limit) if limit is not None else (None, None)
    norm = _norm(vals, centre, lo, hi)
    fig, axes = plt.subplots(len(times), len(names), figsize=(3.6 * len(names) + 1.2,
                                                              3.3 * len(times)),
                             squeeze=False, constrained_layout=True)
    for c, n in enumerate(names):
        for r, i in enumerate(idx[n]):
            ax = axes[r, c]
            panel = _Panel(ax, runs[n], field, i, norm)
            ax.set_title(f"{n}, t = {float(runs[n]['snapshot_time'].values[i]):.3g} s",
                         fontsize=9)
            if r < len(times) - 1:
                ax.set_xlabel("")
    extend = "neither" if limit is None else "both"
    fig.colorbar(panel.col, ax=axes, label=FIELDS[field][1], shrink=0.6, extend=extend)
    a = runs[names[0]].attrs
    fig.suptitle(f"{a.get('case')}, {float(a['angle']):g} deg, l0 = "
                 f"{1e3 * float(a['spacing']):g} mm: {FIELDS[field][1]} (wall dark grey, "
                 f"dummies light grey)", fontsize=10)
    return _save_png(fig, path)


def row_force_table(runs: dict[str, xr.Dataset], rows, t_from: float = 0.0) -> pd.DataFrame:
    """Per run and layer: the layer's mean pressure x-acceleration over the snapshots with
    t >= t_from, its RMS and extremes, against the body force F_x (m/s2)."""
    out = []
    for name, ds in runs.items():
        t = ds["snapshot_time"].values
        fx = float(ds.attrs["F_x"])
        for row in np.atleast_1d(rows):
            a = row_mean_ax_pressure(ds, int(row))[t >= t_from - 1e-12]
            rms = float(np.sqrt(np.nanmean(a * a)))
            out.append(dict(run=name, row=int(row), y_nominal_m=int(row) * float(ds.attrs["spacing"]),
                            t_from_s=t_from, snapshots=int(np.isfinite(a).sum()), F_x=fx,
                            mean=float(np.nanmean(a)), rms=rms, min=float(np.nanmin(a)),
                            max=float(np.nanmax(a)), mean_over_F_x=float(np.nanmean(a)) / fx,
                            rms_over_F_x=rms / fx))
    return pd.DataFrame(out)


def plot_row_force(runs: dict[str, xr.Dataset], rows, path) -> Path:
    """The mean x-force per unit mass from the pressure gradient on each fluid layer of
    ``rows`` against time, one panel per run (one y scale), with the body force
    F_x = g sin(theta), the drive, marked."""
    rows = [int(r) for r in np.atleast_1d(rows)]
    fig, axes = plt.subplots(len(runs), 1, figsize=(9.0, 2.7 * len(runs)), sharex=True,
                             sharey=True, squeeze=False, constrained_layout=True)
    for ax, (name, ds) in zip(axes[:, 0], runs.items()):
        t = ds["snapshot_time"].values
        fx = float(ds.attrs["F_x"])
        for k, row in enumerate(rows):
            a = row_mean_ax_pressure(ds, row)
            ax.plot(t, a, "-", lw=0.9, color=f"C{k}",
                    label=f"layer {row} (y = {1e3 * row * float(ds.attrs['spacing']):g} mm): "
                          f"mean {np.nanmean(a):+.3g}, rms {math.sqrt(np.nanmean(a * a)):.3g}")
        for s in (1, -1):
            ax.axhline(s * fx, color="k", ls="--", lw=0.9,
                       label=f"+- g sin(theta) = {fx:.3g} (the drive)" if s > 0 else None)
        ax.axhline(0.0, color="0.6", lw=0.5)
        ax.set_ylabel("-(1/rho) <dP/dx> (m/s2)")
        ax.set_title(name, fontsize=9)
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0),
                  title="m/s2", title_fontsize=7)
    axes[-1, 0].set_xlabel("t (s)")
    a = next(iter(runs.values())).attrs
    fig.suptitle(f"{a.get('case')}, {float(a['angle']):g} deg, l0 = "
                 f"{1e3 * float(a['spacing']):g} mm: mean x-force of the pressure gradient on a "
                 f"fluid layer (the washboard in the run)", fontsize=9)
    return _save_png(fig, path)
