"""The pressure Poisson equation (paper §2.3): its unknowns, matrix, source, initial guess and
the scatter of the solution back to the particles.

The PPE of particle i (fluid or wall, not on the free surface) is

    c sum_j w_ij (P_i - P_j) + (alpha rho / dt^2) P_i = rho * s_i,      c = 2d / (n0 lambda),

i.e. -(1/rho) <lap P>_i + (alpha/dt^2) P_i = s_i, the Laplacian of Eq. 6.  Surface neighbours are
Dirichlet P = 0 (they drop out of the row), dummy neighbours carry no pressure.  alpha is the
compressibility (1/Pa): with it the closed channel's system is non-singular.  The source is

    'pnd'   s_i = gamma (n*_i - n0) / (n0 dt^2)                                   (§2.3)
    'mixed' s_i = -div(u*)_i / dt + gamma' (n*_i - n0) / (n0 dt^2)   (Tanaka & Masunaga 2010)

The matrix is symmetric positive definite; it is assembled in ELL form in numba (each row owned by
one particle, its diagonal first: ``sparse.py``) and solved by conjugate gradient, preconditioned
by Jacobi (``sparse.pcg_ell``) or algebraic multigrid (``linsolve.py``), started from the pressure
extrapolated in time through the last steps (``guess_rows``).
"""
from __future__ import annotations

import numpy as np
from numba import prange

from .jit import kernel
from .kernels import DUMMY
from .scheme import CLIPS
from .sparse import pack_ell


@kernel()
def unknown_rows(kind, surface):
    """Row index of each particle in the PPE (-1: dummy or surface, P = 0)."""
    n = kind.shape[0]
    row = np.full(n, -1, dtype=np.int64)
    m = 0
    for i in range(n):
        if kind[i] != DUMMY and not surface[i]:
            row[i] = m
            m += 1
    return row, m


@kernel()
def row_owner(row, nrow):
    """The particle of each PPE row."""
    owner = np.empty(nrow, dtype=np.int64)
    for i in range(row.shape[0]):
        if row[i] >= 0:
            owner[row[i]] = i
    return owner


@kernel()
def row_keys(row, nrow, ids):
    """``ids`` of the particle of each PPE row (``ids[row_owner(row, nrow)]``)."""
    key = np.empty(nrow, dtype=ids.dtype)
    for i in range(row.shape[0]):
        if row[i] >= 0:
            key[row[i]] = ids[i]
    return key


@kernel(parallel=True)
def assemble_ppe_ell(pstart, pend, pj, w, kind, row, nrow, coef, diag_extra):
    """The PPE matrix in ELL form: (cols, vals, counts), row ri (particle i) = the diagonal
    diag_extra + sum coef w_ij over non-dummy neighbours, then -coef w_ij per neighbour that is
    an unknown, in pair order; rows of the width of the longest, padding pointing at the row
    itself with value 0; ``counts`` the entries of each row.

    The rows are written in one pass into arrays as wide as a row could be (1 + its pairs).
    That is the width of the longest row whenever a row with the most pairs has only unknowns
    for neighbours (41 of 48 checks of the 0.2 and 1 mm runs at 15 deg); otherwise the arrays
    are copied narrower.  A pass that counts the entries first would make the assembly of the
    paper case about 40 % slower."""
    owner = row_owner(row, nrow)
    wmax = 1
    for ri in range(nrow):
        i = owner[ri]
        if 1 + pend[i] - pstart[i] > wmax:
            wmax = 1 + pend[i] - pstart[i]
    cols = np.empty((nrow, wmax), dtype=np.int32)
    vals = np.empty((nrow, wmax), dtype=np.float64)
    counts = np.empty(nrow, dtype=np.int64)
    for ri in prange(nrow):
        i = owner[ri]
        q = 1
        diag = diag_extra
        for k in range(pstart[i], pend[i]):
            j = np.uint64(pj[k])
            if kind[j] == DUMMY:
                continue
            a = coef * w[k]
            diag += a
            if row[j] >= 0:
                cols[ri, q] = row[j]
                vals[ri, q] = -a
                q += 1
        cols[ri, 0] = ri
        vals[ri, 0] = diag
        counts[ri] = q
        for t in range(q, wmax):
            cols[ri, t] = ri
            vals[ri, t] = 0.0
    width = 1
    for ri in range(nrow):
        if counts[ri] > width:
            width = counts[ri]
    if width == wmax:
        return cols, vals, counts
    first = np.arange(nrow) * wmax  # the rows as they stand, repacked at their own width
    narrow_cols, narrow_vals = pack_ell(cols.reshape(-1), vals.reshape(-1), first, counts)
    return narrow_cols, narrow_vals, counts


@kernel(parallel=True)
def ppe_source(pnd, divu, row, nrow, n0, dt, rho, gamma, mixed, mixed_gamma):
    """Right-hand side rho * s_i of the PPE rows (see the module docstring)."""
    b = np.zeros(nrow)
    for i in prange(pnd.shape[0]):
        r = row[i]
        if r < 0:
            continue
        dev = (pnd[i] - n0) / n0
        if mixed:
            b[r] = rho * (-divu[i] / dt + mixed_gamma * dev / (dt * dt))
        else:
            b[r] = rho * gamma * dev / (dt * dt)
    return b


@kernel()
def guess_rows(p, h1, h2, order, row, nrow):
    """The CG start of each PPE row: the pressure extrapolated in time from the last steps,
    then the history shifted (h2 <- h1 <- p, in place).

    ``p`` is P^n, ``h1`` and ``h2`` P^{n-1} and P^{n-2} at the same dt; ``order`` 0 starts from
    P^n, 1 from 2 P^n - P^{n-1}, 2 from 3 P^n - 3 P^{n-1} + P^{n-2} (the polynomial through the
    last order + 1 steps).  Only the start changes: the solve still stops at the same relative
    residual.  The pressure field moves smoothly from step to step (a particle moves some 1e-3
    l0 per step here), so the extrapolation is close: over 4000 steps of the 0.2 mm channel at
    2 deg AMG-CG takes 7.0 iterations per step from P^n, 4.1 from the linear and 2.9 from the
    quadratic extrapolation."""
    out = np.zeros(nrow)
    for i in range(p.shape[0]):
        r = row[i]
        if r >= 0:
            if order == 0:
                out[r] = p[i]
            elif order == 1:
                out[r] = 2.0 * p[i] - h1[i]
            else:
                out[r] = 3.0 * p[i] - 3.0 * h1[i] + h2[i]
        h2[i] = h1[i]
        h1[i] = p[i]
    return out


#: ``Scheme.clip_negative_pressure`` as the kernels see it (``scheme.CODES``)
CLIP_NEVER, CLIP_ALWAYS, CLIP_FREE_SURFACE = (CLIPS[k] for k in ("never", "always",
                                                                 "free_surface"))


@kernel()
def clip_now(mode, surface):
    """Whether this step clips negative pressures: always (``CLIP_ALWAYS``), never
    (``CLIP_NEVER``), or only if some particle is on the free surface, the P = 0 reference
    (``CLIP_FREE_SURFACE``)."""
    if mode == CLIP_ALWAYS:
        return True
    if mode == CLIP_FREE_SURFACE:
        for i in range(surface.shape[0]):
            if surface[i]:
                return True
    return False


@kernel()
def scatter_rows(sol, row, p, clip):
    for i in range(p.shape[0]):
        r = row[i]
        if r < 0:
            p[i] = 0.0
        else:
            val = sol[r]
            p[i] = 0.0 if (clip and val < 0.0) else val
