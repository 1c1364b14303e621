"""Diagnostics that explain the damping: the pressure force on a sheared lattice.

When the fluid layers slide past each other, a particle's neighbourhood is a lattice whose rows
are shifted by fractions of l0.  In a hydrostatic pressure field P = rho g (H - y) the exact
pressure force has no x-component, whatever the shift.  ``washboard_force`` evaluates the x-force
per unit mass, -<dP/dx>/rho, that each gradient model of ``operators.gradient`` gives on a sheared
lattice (row j shifted by j s l0): a force that is periodic in the shift acts like a
washboard on the sliding layers, pinning them when the driving force is weaker than its amplitude
and dragging them otherwise.  It is proportional to the gravity across the flow.
"""
from __future__ import annotations

import numpy as np

from . import operators, reference_operators
from .kernels import FLUID, LatticeConstants
from .neighbours import neighbour_list
from .scheme import GRADIENTS, LAPLACIANS


def sheared_lattice(shift: float, l0: float = 1e-3, nx: int = 12, ny: int = 12,
                    pattern: str = "shear"):
    """Square lattice periodic in x with row j shifted in x by ``j * shift * l0`` ('shear': the
    arrangement of a uniformly sheared lattice) or by ``shift * l0`` on odd rows ('alternate')."""
    if pattern not in ("shear", "alternate"):
        raise ValueError(f"pattern={pattern!r}: choose 'shear' or 'alternate'")
    x = (np.arange(nx) + 0.5) * l0
    rows = []
    for j in range(ny):
        k = j if pattern == "shear" else j % 2
        rows.append(np.mod(x + k * shift * l0, nx * l0))
    gx = np.concatenate(rows)
    gy = np.repeat(np.arange(ny) * l0, nx)
    return gx, gy, nx * l0


def washboard_force(gradient: str, shifts, g_normal: float = 9.81, rho: float = 1000.0,
                    l0: float = 1e-3, re_factor: float = 2.1, pattern: str = "shear"):
    """x-force per unit mass (m/s2) on an interior particle of an even row, for each shift."""
    mode = GRADIENTS[gradient]
    lc = LatticeConstants(l0, re_factor)
    out = []
    for s in np.atleast_1d(shifts):
        x, y, Lx = sheared_lattice(float(s), l0, pattern=pattern)
        kind = np.full(x.size, FLUID, dtype=np.int8)
        start, nbr, _ = neighbour_list(x, y, kind, Lx, -3 * l0, y.max() + 3 * l0, lc.re)
        ps, pe, pj, dx, dy, r, w, f = operators.active_pairs(x, y, kind, start, nbr, lc.re, Lx)
        p = rho * g_normal * (y.max() - y)
        gx = np.zeros(x.size)
        gy = np.zeros(x.size)
        operators.gradient(ps, pe, pj, dx, dy, f, p, kind, lc.gradient_coef, mode, gx, gy)
        i = int(np.argmin(np.abs(y - 6 * l0) + np.abs(x - 5.5 * l0)))  # an interior, even row
        out.append(-gx[i] / rho)
    return np.asarray(out)


def sheared_laplacian_ratio(laplacian: str, shifts, l0: float = 1e-3, re_factor: float = 2.1):
    """<lap(y^2)> / 2 on a uniformly sheared lattice (row j shifted by j s l0), for each shift.

    1 is exact.  Averaged over the shift it is the factor by which the viscous term, hence the
    viscosity, is misread while the layers slide: below 1 the flow runs fast.
    """
    mode = LAPLACIANS[laplacian]
    lc = LatticeConstants(l0, re_factor)
    coef = lc.viscous_coef(laplacian)
    out = []
    for s in np.atleast_1d(shifts):
        x, y, Lx = sheared_lattice(float(s), l0)
        kind = np.full(x.size, FLUID, dtype=np.int8)
        start, nbr, _ = neighbour_list(x, y, kind, Lx, -3 * l0, y.max() + 3 * l0, lc.re)
        ps, pe, pj, dx, dy, r, w, f = operators.active_pairs(x, y, kind, start, nbr, lc.re, Lx)
        lap = np.zeros(x.size)
        c = operators.laplacian_weights((ps, pe, pj, dx, dy, r, w, f), kind,
                                        np.zeros(x.size, dtype=np.bool_), lc.re, coef, mode, l0,
                                        False)
        reference_operators.laplacian_scalar(ps, pe, pj, c, y * y, kind, lap)
        i = int(np.argmin(np.abs(y - 6 * l0) + np.abs(x - 5.5 * l0)))
        out.append(lap[i] / 2.0)
    return np.asarray(out)
