"""MPS differential operators on a CSR neighbour list (paper §2.1, Eqs. 4-7).

Every function loops over particles with ``prange``; each iteration writes only its own slots and
sums its neighbours in list order, so results do not depend on the number of threads.  Sums run
over the neighbours with r < re; ``kind`` selects who takes part (dummy particles complete the
particle number density and the viscous term; they carry no pressure).
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from .kernels import DUMMY, FLUID, WALL, weight, weight_hl
from .neighbours import periodic_dx

LAP_ORIGINAL, LAP_HL = 0, 1
GRAD_PMIN, GRAD_PAPER, GRAD_CORRECTED = 0, 1, 2
WALLV_ZERO, WALLV_MIRROR = 0, 1


@njit(cache=True, parallel=True)
def particle_number_density(x, y, kind, start, nbr, re, Lx, pnd, count):
    """PND of Eq. 4 and the neighbour count with the Eq. 9 weight, for fluid and wall particles."""
    n = x.shape[0]
    for i in prange(n):
        if kind[i] == DUMMY:
            pnd[i] = 0.0
            count[i] = 0.0
            continue
        s = 0.0
        c = 0.0
        for k in range(start[i], start[i + 1]):
            j = nbr[k]
            dx = periodic_dx(x[j] - x[i], Lx)
            dy = y[j] - y[i]
            r = np.sqrt(dx * dx + dy * dy)
            if r < re:
                s += re / r - 1.0
                c += 1.0
        pnd[i] = s
        count[i] = c


@njit(cache=True, inline="always")
def _wall_value(ui, yi, yj, plane, normal, mode, l0):
    """Velocity a wall/dummy particle j shows to fluid particle i in the viscous term.

    'zero' (paper): 0.  'mirror': the antisymmetric image across the wall plane, u_j = -(h_j/h_i) u_i
    with h the distances to the plane (Morris, Fox & Zhu 1997, the paper's ref. [4]); h_i is kept
    >= l0/2 so a particle near the wall cannot make the image blow up.
    """
    if mode == WALLV_ZERO:
        return 0.0
    hj = (plane - yj) * normal
    hi = (yi - plane) * normal
    if hi < 0.5 * l0:
        hi = 0.5 * l0
    if hj < 0.0:
        hj = 0.0
    return -ui * hj / hi


@njit(cache=True, parallel=True)
def laplacian_velocity(x, y, u, v, kind, plane, normal, start, nbr, re, Lx, coef, lap_mode,
                       wall_mode, l0, lu, lv):
    """Laplacian of the velocity at fluid particles.

    lap_mode 0: Eq. 6, coef = 2d / (n0 lambda), weight w.
    lap_mode 1: Khayyer & Gotoh (2010) higher-order Laplacian, coef from the lattice, weight 3 re/r^3.
    Wall and dummy particles enter with the velocity of ``_wall_value``.
    """
    n = x.shape[0]
    for i in prange(n):
        if kind[i] != FLUID:
            lu[i] = 0.0
            lv[i] = 0.0
            continue
        su = 0.0
        sv = 0.0
        for k in range(start[i], start[i + 1]):
            j = nbr[k]
            dx = periodic_dx(x[j] - x[i], Lx)
            dy = y[j] - y[i]
            r = np.sqrt(dx * dx + dy * dy)
            if r >= re:
                continue
            if lap_mode == LAP_ORIGINAL:
                w = re / r - 1.0
            else:
                w = weight_hl(r, re)
            if kind[j] == FLUID:
                uj = u[j]
                vj = v[j]
            else:
                uj = _wall_value(u[i], y[i], y[j], plane[j], normal[j], wall_mode, l0)
                vj = _wall_value(v[i], y[i], y[j], plane[j], normal[j], wall_mode, l0)
            su += (uj - u[i]) * w
            sv += (vj - v[i]) * w
        lu[i] = coef * su
        lv[i] = coef * sv


@njit(cache=True, parallel=True)
def laplacian_scalar(x, y, phi, kind, start, nbr, re, Lx, coef, lap_mode, out):
    """Laplacian (Eq. 6 or the higher-order form) of a scalar field at non-dummy particles,
    summing over all non-dummy neighbours.  Used by the tests and diagnostics."""
    n = x.shape[0]
    for i in prange(n):
        if kind[i] == DUMMY:
            out[i] = 0.0
            continue
        s = 0.0
        for k in range(start[i], start[i + 1]):
            j = nbr[k]
            if kind[j] == DUMMY:
                continue
            dx = periodic_dx(x[j] - x[i], Lx)
            dy = y[j] - y[i]
            r = np.sqrt(dx * dx + dy * dy)
            if r >= re:
                continue
            w = re / r - 1.0 if lap_mode == LAP_ORIGINAL else weight_hl(r, re)
            s += (phi[j] - phi[i]) * w
        out[i] = coef * s


@njit(cache=True, parallel=True)
def gradient(x, y, phi, kind, start, nbr, re, Lx, d_over_n0, mode, gx, gy):
    """Gradient of a scalar (pressure) at fluid particles, over fluid and wall neighbours.

    mode 0 'pmin':  (d/n0) sum (phi_j - phi_min,i) r_ij w / r^2, phi_min,i the neighbourhood minimum
                    (Koshizuka & Oka 1996; repulsive, the MPS-codes' default).
    mode 1 'paper': Eq. 5 as printed, (phi_j - phi_i).
    mode 2 'corrected': M_i^-1 sum (phi_j - phi_i) r_ij w / r^2 with M_i = sum w r_ij (x) r_ij / r^2,
                    exact for linear fields on any particle arrangement (renormalised gradient,
                    Khayyer & Gotoh 2009 / Randles & Libersky 1996); on a full lattice it is Eq. 5.
    """
    n = x.shape[0]
    for i in prange(n):
        gx[i] = 0.0
        gy[i] = 0.0
        if kind[i] != FLUID:
            continue
        ref = phi[i]
        if mode == GRAD_PMIN:
            for k in range(start[i], start[i + 1]):
                j = nbr[k]
                if kind[j] == DUMMY:
                    continue
                dx = periodic_dx(x[j] - x[i], Lx)
                dy = y[j] - y[i]
                if dx * dx + dy * dy < re * re and phi[j] < ref:
                    ref = phi[j]
        sx = 0.0
        sy = 0.0
        mxx = 0.0
        mxy = 0.0
        myy = 0.0
        for k in range(start[i], start[i + 1]):
            j = nbr[k]
            if kind[j] == DUMMY:
                continue
            dx = periodic_dx(x[j] - x[i], Lx)
            dy = y[j] - y[i]
            r2 = dx * dx + dy * dy
            r = np.sqrt(r2)
            if r >= re:
                continue
            w = re / r - 1.0
            f = (phi[j] - ref) * w / r2
            sx += f * dx
            sy += f * dy
            if mode == GRAD_CORRECTED:
                mxx += w * dx * dx / r2
                mxy += w * dx * dy / r2
                myy += w * dy * dy / r2
        if mode == GRAD_CORRECTED:
            det = mxx * myy - mxy * mxy
            if det > 1e-6 * (mxx + myy) * (mxx + myy):
                gx[i] = (myy * sx - mxy * sy) / det
                gy[i] = (-mxy * sx + mxx * sy) / det
            else:  # degenerate neighbourhood: fall back to Eq. 5
                gx[i] = d_over_n0 * sx
                gy[i] = d_over_n0 * sy
        else:
            gx[i] = d_over_n0 * sx
            gy[i] = d_over_n0 * sy


@njit(cache=True, parallel=True)
def divergence(x, y, u, v, kind, start, nbr, re, Lx, d_over_n0, out):
    """Velocity divergence (d/n0) sum (u_j - u_i).r_ij w / r^2 at non-dummy particles
    (boundary particles at rest); the velocity part of the mixed PPE source."""
    n = x.shape[0]
    for i in prange(n):
        if kind[i] == DUMMY:
            out[i] = 0.0
            continue
        s = 0.0
        for k in range(start[i], start[i + 1]):
            j = nbr[k]
            dx = periodic_dx(x[j] - x[i], Lx)
            dy = y[j] - y[i]
            r2 = dx * dx + dy * dy
            if r2 >= re * re:
                continue
            r = np.sqrt(r2)
            w = re / r - 1.0
            s += ((u[j] - u[i]) * dx + (v[j] - v[i]) * dy) * w / r2
        out[i] = d_over_n0 * s


@njit(cache=True, parallel=True)
def collision(x, y, u, v, kind, start, nbr, Lx, dist, restitution, dt, un, vn):
    """Koshizuka's collision model: approaching pairs closer than ``dist`` exchange the normal
    momentum (1 + e) m/2 (equal masses; walls at rest).  Positions move by the velocity change."""
    n = x.shape[0]
    d2 = dist * dist
    for i in prange(n):
        un[i] = u[i]
        vn[i] = v[i]
        if kind[i] != FLUID:
            continue
        for k in range(start[i], start[i + 1]):
            j = nbr[k]
            if kind[j] == DUMMY:
                continue
            dx = periodic_dx(x[j] - x[i], Lx)
            dy = y[j] - y[i]
            r2 = dx * dx + dy * dy
            if r2 >= d2:
                continue
            r = np.sqrt(r2)
            ex = dx / r
            ey = dy / r
            uj = u[j] if kind[j] == FLUID else 0.0
            vj = v[j] if kind[j] == FLUID else 0.0
            approach = (u[i] - uj) * ex + (v[i] - vj) * ey
            if approach > 0.0:
                imp = 0.5 * (1.0 + restitution) * approach
                un[i] -= imp * ex
                vn[i] -= imp * ey
    for i in prange(n):
        if kind[i] == FLUID:
            x[i] += (un[i] - u[i]) * dt
            y[i] += (vn[i] - v[i]) * dt
            u[i] = un[i]
            v[i] = vn[i]


@njit(cache=True)
def max_displacement(x, y, xref, yref, Lx):
    """Largest distance (minimum image in x) any particle has moved from (xref, yref)."""
    m = 0.0
    for i in range(x.shape[0]):
        dx = periodic_dx(x[i] - xref[i], Lx)
        dy = y[i] - yref[i]
        d = dx * dx + dy * dy
        if d > m:
            m = d
    return np.sqrt(m)
