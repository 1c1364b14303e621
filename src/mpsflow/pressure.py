"""The pressure Poisson equation (paper §2.3) and the linear solver.

The PPE of particle i (fluid or wall, not on the free surface) is

    c sum_j w_ij (P_i - P_j) + (alpha rho / dt^2) P_i = rho * s_i,      c = 2d / (n0 lambda),

i.e. -(1/rho) <lap P>_i + (alpha/dt^2) P_i = s_i, the Laplacian of Eq. 6.  Surface neighbours are
Dirichlet P = 0 (they drop out of the row), dummy neighbours carry no pressure.  alpha is the
compressibility (1/Pa): with it the closed channel's system is non-singular.  The source is

    'pnd'   s_i = gamma (n*_i - n0) / (n0 dt^2)                                   (§2.3)
    'mixed' s_i = -div(u*)_i / dt + gamma' (n*_i - n0) / (n0 dt^2)   (Tanaka & Masunaga 2010)

The matrix is symmetric positive definite; it is assembled as CSR arrays in numba (each row owned
by one particle) and solved by a Jacobi-preconditioned conjugate gradient in numba, warm-started
from the previous pressure, with reductions in a fixed block order (same result on any number of
threads).
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from .kernels import DUMMY, FLUID, weight_hl
from .neighbours import periodic_dx

_BLOCK = 2048


@njit(cache=True)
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


@njit(cache=True, parallel=True)
def assemble_ppe(x, y, kind, row, nrow, start, nbr, re, Lx, coef, diag_extra):
    """CSR arrays (indptr, indices, data) of the PPE matrix; the diagonal is stored first."""
    n = x.shape[0]
    rowlen = np.zeros(nrow + 1, dtype=np.int64)
    for i in prange(n):
        ri = row[i]
        if ri < 0:
            continue
        c = 1
        for k in range(start[i], start[i + 1]):
            j = nbr[k]
            if row[j] < 0:
                continue
            dx = periodic_dx(x[j] - x[i], Lx)
            dy = y[j] - y[i]
            if dx * dx + dy * dy < re * re:
                c += 1
        rowlen[ri + 1] = c
    for r in range(nrow):
        rowlen[r + 1] += rowlen[r]
    nnz = rowlen[nrow]
    indices = np.empty(nnz, dtype=np.int64)
    data = np.empty(nnz, dtype=np.float64)
    for i in prange(n):
        ri = row[i]
        if ri < 0:
            continue
        p = rowlen[ri]
        q = p + 1
        diag = diag_extra
        for k in range(start[i], start[i + 1]):
            j = nbr[k]
            if kind[j] == DUMMY:
                continue
            dx = periodic_dx(x[j] - x[i], Lx)
            dy = y[j] - y[i]
            r = np.sqrt(dx * dx + dy * dy)
            if r >= re:
                continue
            a = coef * (re / r - 1.0)
            diag += a
            if row[j] >= 0:
                indices[q] = row[j]
                data[q] = -a
                q += 1
        indices[p] = ri
        data[p] = diag
    return rowlen, indices, data


@njit(cache=True, parallel=True)
def assemble_viscous(x, y, kind, plane, normal, start, nbr, re, Lx, coef, lap_mode, wall_mode,
                     l0, nu, dt):
    """CSR matrix of implicit viscosity, (1 - dt nu <lap>) u = u^n + dt F, on fluid particles.

    Rows are fluid particles in index order.  Wall/dummy neighbours ('zero': u = 0; 'mirror':
    u_j = -(h_j/h_i) u_i) only add to the diagonal, so the matrix stays symmetric positive definite.
    """
    n = x.shape[0]
    row = np.full(n, -1, dtype=np.int64)
    m = 0
    for i in range(n):
        if kind[i] == FLUID:
            row[i] = m
            m += 1
    rowlen = np.zeros(m + 1, dtype=np.int64)
    for i in prange(n):
        ri = row[i]
        if ri < 0:
            continue
        c = 1
        for k in range(start[i], start[i + 1]):
            j = nbr[k]
            if row[j] < 0:
                continue
            dx = periodic_dx(x[j] - x[i], Lx)
            dy = y[j] - y[i]
            if dx * dx + dy * dy < re * re:
                c += 1
        rowlen[ri + 1] = c
    for r in range(m):
        rowlen[r + 1] += rowlen[r]
    indices = np.empty(rowlen[m], dtype=np.int64)
    data = np.empty(rowlen[m], dtype=np.float64)
    s = dt * nu * coef
    for i in prange(n):
        ri = row[i]
        if ri < 0:
            continue
        p = rowlen[ri]
        q = p + 1
        diag = 1.0
        for k in range(start[i], start[i + 1]):
            j = nbr[k]
            dx = periodic_dx(x[j] - x[i], Lx)
            dy = y[j] - y[i]
            r = np.sqrt(dx * dx + dy * dy)
            if r >= re:
                continue
            w = (re / r - 1.0) if lap_mode == 0 else weight_hl(r, re)
            if kind[j] == FLUID:
                diag += s * w
                indices[q] = row[j]
                data[q] = -s * w
                q += 1
            else:
                factor = 1.0
                if wall_mode == 1:
                    hj = (plane[j] - y[j]) * normal[j]
                    hi = (y[i] - plane[j]) * normal[j]
                    if hi < 0.5 * l0:
                        hi = 0.5 * l0
                    if hj < 0.0:
                        hj = 0.0
                    factor += hj / hi
                diag += s * w * factor
        indices[p] = ri
        data[p] = diag
    return row, m, rowlen, indices, data


@njit(cache=True, parallel=True)
def _spmv(indptr, indices, data, xv, out):
    for r in prange(indptr.shape[0] - 1):
        s = 0.0
        for k in range(indptr[r], indptr[r + 1]):
            s += data[k] * xv[indices[k]]
        out[r] = s


@njit(cache=True, parallel=True)
def _dot(a, b):
    n = a.shape[0]
    nb = (n + _BLOCK - 1) // _BLOCK
    part = np.zeros(nb)
    for blk in prange(nb):
        s = 0.0
        for k in range(blk * _BLOCK, min(n, (blk + 1) * _BLOCK)):
            s += a[k] * b[k]
        part[blk] = s
    t = 0.0
    for blk in range(nb):
        t += part[blk]
    return t


@njit(cache=True)
def pcg(indptr, indices, data, b, x, rtol, maxiter):
    """Jacobi-preconditioned CG for the SPD CSR system A x = b, starting from ``x`` (in place).

    Stops when ||r|| <= rtol ||b||.  Returns (iterations, relative residual); iterations ==
    maxiter with a residual above rtol means no convergence (the caller decides).
    """
    n = b.shape[0]
    bnorm = np.sqrt(_dot(b, b))
    if bnorm == 0.0:
        x[:] = 0.0
        return 0, 0.0
    inv_diag = np.empty(n)
    for r in range(n):
        inv_diag[r] = 1.0 / data[indptr[r]]
    r_ = np.empty(n)
    _spmv(indptr, indices, data, x, r_)
    for k in range(n):
        r_[k] = b[k] - r_[k]
    rnorm = np.sqrt(_dot(r_, r_))
    if rnorm <= rtol * bnorm:
        return 0, rnorm / bnorm
    z = r_ * inv_diag
    p = z.copy()
    q = np.empty(n)
    rz = _dot(r_, z)
    it = 0
    while it < maxiter:
        it += 1
        _spmv(indptr, indices, data, p, q)
        alpha = rz / _dot(p, q)
        for k in range(n):
            x[k] += alpha * p[k]
            r_[k] -= alpha * q[k]
        rnorm = np.sqrt(_dot(r_, r_))
        if rnorm <= rtol * bnorm:
            break
        for k in range(n):
            z[k] = r_[k] * inv_diag[k]
        rz_new = _dot(r_, z)
        beta = rz_new / rz
        rz = rz_new
        for k in range(n):
            p[k] = z[k] + beta * p[k]
    return it, rnorm / bnorm


@njit(cache=True, parallel=True)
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


@njit(cache=True)
def gather_rows(p, row, nrow):
    out = np.zeros(nrow)
    for i in range(p.shape[0]):
        if row[i] >= 0:
            out[row[i]] = p[i]
    return out


@njit(cache=True)
def scatter_rows(sol, row, p, clip):
    for i in range(p.shape[0]):
        r = row[i]
        if r < 0:
            p[i] = 0.0
        else:
            val = sol[r]
            p[i] = 0.0 if (clip and val < 0.0) else val
