"""Figures of the study, drawn from the summary dataset (``results/summary.nc``).

One function per figure, each ``plot_*(summary, case, path) -> Path``; ``FIGURES`` maps the
figure name used in file names (``results/figures/{case}_{name}.png``) to its function, and
``make_figures`` draws them all.  Paper figures: profiles (Figs. 4, 8), error vs angle
(Figs. 5, 9), delta-nu vs angle (Figs. 6, 10); beyond the paper: the probe time history
(centreline / surface velocity against the series) and the convergence plot with fitted orders.
Files are written atomically (temporary file, then rename).
"""
from __future__ import annotations

import os
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import xarray as xr  # noqa: E402

from .metrics import fit_order  # noqa: E402

CASE_TITLES = {"poiseuille": "Poiseuille flow", "falling_film": "falling film"}
PROFILE_ANGLES = (2.0, 5.0)
_STYLE = {"snapshot": "-", "mean": "--"}


def _save(fig, path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp.png", dir=path.parent)
    os.close(fd)
    try:
        fig.savefig(tmp, dpi=120, bbox_inches="tight")
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    finally:
        plt.close(fig)
    return path


def _title(case):
    return CASE_TITLES.get(case, case)


def _mm(s):
    return f"{1e3 * s:g} mm"


def _colors(n):
    cmap = plt.get_cmap("viridis")
    return [cmap(x) for x in np.linspace(0.0, 0.85, max(n, 1))]


def _profile_angles(summary):
    avail = [float(a) for a in summary["angle"].values]
    chosen = [a for a in PROFILE_ANGLES if any(np.isclose(a, b) for b in avail)]
    return chosen or avail[:2]


def plot_profiles(summary: xr.Dataset, case: str, path) -> Path:
    """Velocity profiles vs the series solution, 2 and 5 deg, every spacing (paper Figs. 4, 8).

    Rows: snapshot at t_compare and window mean; columns: angles.
    """
    s = summary.sel(case=case)
    angles = _profile_angles(summary)
    spacings = s["spacing"].values
    cols = _colors(len(spacings))
    fig, axes = plt.subplots(2, len(angles), figsize=(4.6 * len(angles), 7.5), squeeze=False)
    eta = s["eta"].values
    for r, comp in enumerate(("snapshot", "mean")):
        for c, ang in enumerate(angles):
            ax = axes[r, c]
            sa = s.sel(angle=ang, method="nearest").sel(comparison=comp)
            drawn = False
            for k, sp in enumerate(spacings):
                v = sa["vx_sim"].sel(spacing=sp).values
                if np.all(np.isnan(v)):
                    continue
                ax.plot(v, eta, "-", lw=1, color=cols[k])
                if "layer_vx_sim" in sa:
                    ax.plot(sa["layer_vx_sim"].sel(spacing=sp).values,
                            sa["layer_eta"].sel(spacing=sp).values, "o", ms=3, color=cols[k],
                            label=f"MPS, l0 = {_mm(sp)} (layers)")
                else:
                    ax.plot([], [], "-", color=cols[k], label=f"MPS, l0 = {_mm(sp)}")
                if not drawn:
                    ax.plot(sa["vx_exact"].sel(spacing=sp).values, eta, "k--", lw=1.5,
                            label="series solution")
                    drawn = True
            tc = float(s["t_compare"].max())
            what = f"t = {tc:g} s" if comp == "snapshot" else \
                f"mean over last {float(s['mean_window'].max()):g} s"
            ax.set_title(f"{_title(case)}, {ang:g} deg, {what}")
            ax.set_xlabel("x-velocity v_x (m/s)")
            ax.set_ylabel("height y / L (-)")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    return _save(fig, path)


def _vs_angle(summary, case, var, ylabel, path, title, zero_line=False, mark_bound=False):
    s = summary.sel(case=case)
    angles = s["angle"].values
    spacings = s["spacing"].values
    cols = _colors(len(spacings))
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    for comp in ("snapshot", "mean"):
        for k, sp in enumerate(spacings):
            y = s[var].sel(spacing=sp, comparison=comp).values
            ax.plot(angles, y, _STYLE[comp], marker="o", ms=4, color=cols[k],
                    label=f"l0 = {_mm(sp)}, {comp}")
            if mark_bound and "delta_nu_at_bound" in s:
                b = s["delta_nu_at_bound"].sel(spacing=sp, comparison=comp).values == 1
                if np.any(b):
                    ax.plot(angles[b], y[b], "x", color="red", ms=9, mew=2)
    if mark_bound and "delta_nu_at_bound" in s and np.any(s["delta_nu_at_bound"].values == 1):
        ax.plot([], [], "x", color="red", ms=9, mew=2, label="fit on search bound")
    if zero_line:
        ax.axhline(0.0, color="k", lw=0.8)
    ax.set_xlabel("inclination angle (deg)")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    return _save(fig, path)


def plot_error_vs_angle(summary: xr.Dataset, case: str, path) -> Path:
    """error_pct against angle, one line per spacing; solid snapshot, dashed mean (Figs. 5, 9)."""
    return _vs_angle(summary, case, "error_pct", "velocity error, NRMSE (% of analytic max)", path,
                     f"{_title(case)}: error against the series solution")


def plot_delta_nu_vs_angle(summary: xr.Dataset, case: str, path) -> Path:
    """delta_nu against angle, one line per spacing; fits on a bound marked (Figs. 6, 10)."""
    return _vs_angle(summary, case, "delta_nu", "viscosity variation delta-nu (m^2/s)", path,
                     f"{_title(case)}: fitted viscosity variation", zero_line=True,
                     mark_bound=True)


def plot_history(summary: xr.Dataset, case: str, path) -> Path:
    """Centreline (Poiseuille) / surface (film) velocity against time, one panel per angle."""
    s = summary.sel(case=case)
    angles = s["angle"].values
    spacings = s["spacing"].values
    cols = _colors(len(spacings))
    n = len(angles)
    ncol = min(n, 3)
    nrow = int(np.ceil(n / ncol))
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.6 * ncol, 3.6 * nrow), squeeze=False)
    where = "centreline (layer nearest L/2)" if case == "poiseuille" else "surface (top layer)"
    t = s["time"].values
    for i, ang in enumerate(angles):
        ax = axes[i // ncol, i % ncol]
        drawn = False
        for k, sp in enumerate(spacings):
            v = s["probe_vx_sim"].sel(angle=ang, spacing=sp).values
            ok = np.isfinite(v)
            if not np.any(ok):
                continue
            ax.plot(t[ok], v[ok], color=cols[k], lw=1.2, label=f"MPS, l0 = {_mm(sp)}")
            if not drawn:
                e = s["probe_vx_exact"].sel(angle=ang, spacing=sp).values
                ax.plot(t[ok], e[ok], "k--", lw=1.2, label="series solution")
                drawn = True
        ax.set_title(f"{_title(case)}, {ang:g} deg")
        ax.set_xlabel("time t (s)")
        ax.set_ylabel(f"{where.split(' (')[0]} v_x (m/s)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    for j in range(n, nrow * ncol):
        axes[j // ncol, j % ncol].set_visible(False)
    fig.suptitle(f"{_title(case)}: {where} velocity against time")
    fig.tight_layout()
    return _save(fig, path)


def plot_convergence(summary: xr.Dataset, case: str, path) -> Path:
    """error_pct against spacing on log axes per angle, with the fitted order p in the legend."""
    s = summary.sel(case=case)
    angles = s["angle"].values
    sp = s["spacing"].values
    cols = _colors(len(angles))
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    for k, ang in enumerate(angles):
        for comp in ("snapshot", "mean"):
            e = s["error_pct"].sel(angle=ang, comparison=comp).values
            p, C = fit_order(sp, e)
            lab = f"{ang:g} deg, {comp}: p = {p:.2f}" if np.isfinite(p) else f"{ang:g} deg, {comp}: p n/a"
            ok = np.isfinite(e) & (e > 0)
            ax.plot(sp[ok] * 1e3, e[ok], _STYLE[comp], marker="o", ms=4, color=cols[k], label=lab)
            if np.isfinite(p):
                xs = np.array([sp[ok].min(), sp[ok].max()])
                ax.plot(xs * 1e3, C * xs**p, ":", color=cols[k], lw=1)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("particle spacing l0 (mm)")
    ax.set_ylabel("velocity error, NRMSE (%)")
    ax.set_title(f"{_title(case)}: convergence with spacing (dotted: fit error = C l0^p)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    return _save(fig, path)


FIGURES = {
    "profiles": plot_profiles,
    "error_vs_angle": plot_error_vs_angle,
    "delta_nu_vs_angle": plot_delta_nu_vs_angle,
    "history": plot_history,
    "convergence": plot_convergence,
}


def figure_path(outdir, case: str, name: str) -> Path:
    """Where figure ``name`` of ``case`` goes: ``{outdir}/{case}_{name}.png``."""
    return Path(outdir) / f"{case}_{name}.png"


def make_figures(summary: xr.Dataset, outdir, cases=None) -> list[Path]:
    """Draw every figure of ``FIGURES`` for each case (default: all cases in the summary)."""
    cases = list(cases) if cases is not None else [str(c) for c in summary["case"].values]
    return [fn(summary, c, figure_path(outdir, c, name)) for c in cases for name, fn in FIGURES.items()]
