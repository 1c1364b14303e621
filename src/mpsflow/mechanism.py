"""The damping mechanism in numbers: the washboard force of the pressure gradient on sliding
rows, what a one-layer model makes of it, and how the Laplacians misread a sliding lattice.

Three tables (``results/tables/mechanism_*.csv``, the default target; docs/damping.md quotes
them from the reference set):

``washboard_table``
    amplitude (max over the shift) and shift-mean of the x-force per unit mass of each gradient
    model in a hydrostatic field, on the uniformly sheared lattice (row j shifted by j s l0) and
    on the alternate one (odd rows shifted by s l0), at each spacing (``diagnostics.washboard_force``).
``sliding_table``
    a one-layer model of the paper's flows: a row driven by F = g sin(theta) slides over its
    neighbours against the washboard force f(s) of the sheared lattice at the normal gravity
    g cos(theta), with a drag proportional to its speed.  Where F + f(s) > 0 for every shift it
    slides at the time-mean speed F / <F / (F + f)>_s times its free speed (the harmonic mean of
    the instantaneous speeds over one period); where F <= max(-f) it is pinned (ratio 0).  The
    shift-mean of f is zero, so a row dragged at a constant speed feels no mean force: the
    damping comes from the row lingering where f opposes it.
``laplacian_table``
    lap(y^2)/2 on the sheared lattice, mean / min / max over the shift, per Laplacian
    (``diagnostics.sheared_laplacian_ratio``): 1 is exact, below 1 the viscous term reads low
    and the flow runs fast, above 1 it damps.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from .diagnostics import sheared_laplacian_ratio, washboard_force

#: shifts (fractions of l0) over one period of the washboard
SHIFTS = np.linspace(0.0, 1.0, 129)[:-1]


def washboard_table(spacings=(0.001, 0.0005, 0.0002), g_normal: float = 9.81) -> pd.DataFrame:
    rows = []
    for pattern in ("shear", "alternate"):
        for grad in ("pmin", "paper", "corrected"):
            for l0 in spacings:
                f = washboard_force(grad, SHIFTS, g_normal=g_normal, l0=l0, pattern=pattern)
                rows.append(dict(pattern=pattern, gradient=grad, spacing=l0, g_normal=g_normal,
                                 amplitude=float(np.abs(f).max()), shift_mean=float(f.mean())))
    return pd.DataFrame(rows)


def sliding_ratio(drive: float, force) -> float:
    """Time-mean over free sliding speed of a row driven by ``drive`` against the periodic
    ``force`` (samples over one period, m/s2): 0 when the row is pinned."""
    total = drive + np.asarray(force, dtype=float)
    if np.any(total <= 0):
        return 0.0
    return float(1.0 / np.mean(drive / total))


def sliding_table(angles=(2, 5, 7.5, 10, 15), gradient: str = "pmin", g: float = 9.81,
                  l0: float = 0.001) -> pd.DataFrame:
    rows = []
    for a in angles:
        th = np.radians(float(a))
        drive, gn = g * np.sin(th), g * np.cos(th)
        f = washboard_force(gradient, SHIFTS, g_normal=gn, l0=l0)
        amp = float(np.abs(f).max())
        ratio = sliding_ratio(drive, f)
        rows.append(dict(angle=float(a), gradient=gradient, drive=drive, amplitude=amp,
                         amplitude_over_drive=amp / drive, speed_ratio=ratio,
                         pinned=int(ratio == 0.0)))
    return pd.DataFrame(rows)


def laplacian_table(l0: float = 0.001) -> pd.DataFrame:
    rows = []
    for lap in ("original", "khayyer_gotoh", "least_squares"):
        r = sheared_laplacian_ratio(lap, SHIFTS, l0=l0)
        rows.append(dict(laplacian=lap, spacing=l0, mean=float(r.mean()), min=float(r.min()),
                         max=float(r.max())))
    return pd.DataFrame(rows)


#: table name -> builder of ``results/tables/mechanism_{name}.csv``
TABLES = {"washboard": washboard_table, "sliding": sliding_table, "laplacian": laplacian_table}


def write_tables(outdir) -> list:
    """Write every table of :data:`TABLES` as ``mechanism_{name}.csv`` (atomically)."""
    from pathlib import Path

    from . import io as _io

    return [_io.write_text_atomic(build().to_csv(index=False, float_format="%.5g"),
                                  Path(outdir) / f"mechanism_{name}.csv")
            for name, build in TABLES.items()]
