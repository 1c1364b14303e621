"""Conjugate gradient preconditioned by algebraic multigrid, for the PPE.

The multigrid hierarchy (C/F splitting or aggregates, prolongators, coarse matrices) comes from
pyamg's classical Ruge-Stueben setup (default; or smoothed aggregation); the V-cycle and the CG iteration run in numba, so an iteration costs a few
sparse passes and no Python.  The PPE matrix changes a little every step while its unknowns stay
the same particles, so the hierarchy is kept and reused as a preconditioner: the finest level
always uses the current matrix, the coarse levels a recent one.  It is rebuilt when the set of
unknowns changes (free-surface flags, particle re-sorting) or when the iteration count has grown
to twice what it was after the last setup.  The V-cycle is symmetric (forward Gauss-Seidel
before, backward after, R = P^T) so the preconditioned operator stays SPD for CG.
"""
from __future__ import annotations

import numpy as np
from numba import njit
from numba.typed import List

from .pressure import _dot, _spmv


@njit(cache=True)
def _gs(indptr, indices, data, x, b, forward):
    """One Gauss-Seidel sweep; every row stores its diagonal first (``diag_first``)."""
    n = indptr.shape[0] - 1
    for t in range(n):
        i = t if forward else n - 1 - t
        s = 0.0
        for k in range(indptr[i] + 1, indptr[i + 1]):
            s += data[k] * x[indices[k]]
        x[i] = (b[i] - s) / data[indptr[i]]


def diag_first(A):
    """Copy of CSR matrix A with each row's diagonal entry moved to the front."""
    A = A.tocsr(copy=True)
    A.sort_indices()
    ip, ind, dat = A.indptr, A.indices.copy(), A.data.copy()
    for i in range(A.shape[0]):
        a, b = ip[i], ip[i + 1]
        k = a + int(np.nonzero(ind[a:b] == i)[0][0])
        ind[a], ind[k] = ind[k], ind[a]
        dat[a], dat[k] = dat[k], dat[a]
    return ip, ind, dat


@njit(cache=True)
def _vcycle(A_p, A_i, A_d, P_p, P_i, P_d, R_p, R_i, R_d, coarse_inv, xs, bs, rs, r, z):
    """z = M^-1 r with one symmetric V(1,1) cycle; level 0 matrix is A_*[0]."""
    nlev = len(A_p)
    bs[0][:] = r
    for l in range(nlev - 1):
        x = xs[l]
        x[:] = 0.0
        _gs(A_p[l], A_i[l], A_d[l], x, bs[l], True)
        _spmv(A_p[l], A_i[l], A_d[l], x, rs[l])
        res = rs[l]
        b = bs[l]
        for k in range(res.shape[0]):
            res[k] = b[k] - res[k]
        _spmv(R_p[l], R_i[l], R_d[l], res, bs[l + 1])
    bl = bs[nlev - 1]
    xl = xs[nlev - 1]
    nc = bl.shape[0]
    for a in range(nc):
        s = 0.0
        for c in range(nc):
            s += coarse_inv[a, c] * bl[c]
        xl[a] = s
    for l in range(nlev - 2, -1, -1):
        _spmv(P_p[l], P_i[l], P_d[l], xs[l + 1], rs[l])
        x = xs[l]
        corr = rs[l]
        for k in range(x.shape[0]):
            x[k] += corr[k]
        _gs(A_p[l], A_i[l], A_d[l], x, bs[l], False)
    z[:] = xs[0]


@njit(cache=True)
def _amg_pcg(A_p, A_i, A_d, P_p, P_i, P_d, R_p, R_i, R_d, coarse_inv, xs, bs, rs, b, x, rtol,
             maxiter):
    n = b.shape[0]
    bnorm = np.sqrt(_dot(b, b))
    if bnorm == 0.0:
        x[:] = 0.0
        return 0, 0.0
    r = np.empty(n)
    _spmv(A_p[0], A_i[0], A_d[0], x, r)
    for k in range(n):
        r[k] = b[k] - r[k]
    rnorm = np.sqrt(_dot(r, r))
    if rnorm <= rtol * bnorm:
        return 0, rnorm / bnorm
    z = np.empty(n)
    _vcycle(A_p, A_i, A_d, P_p, P_i, P_d, R_p, R_i, R_d, coarse_inv, xs, bs, rs, r, z)
    p = z.copy()
    q = np.empty(n)
    rz = _dot(r, z)
    it = 0
    while it < maxiter:
        it += 1
        _spmv(A_p[0], A_i[0], A_d[0], p, q)
        alpha = rz / _dot(p, q)
        for k in range(n):
            x[k] += alpha * p[k]
            r[k] -= alpha * q[k]
        rnorm = np.sqrt(_dot(r, r))
        if rnorm <= rtol * bnorm:
            break
        _vcycle(A_p, A_i, A_d, P_p, P_i, P_d, R_p, R_i, R_d, coarse_inv, xs, bs, rs, r, z)
        rz_new = _dot(r, z)
        beta = rz_new / rz
        rz = rz_new
        for k in range(n):
            p[k] = z[k] + beta * p[k]
    return it, rnorm / bnorm


def _typed(arrays, dtype):
    out = List()
    for a in arrays:
        out.append(np.ascontiguousarray(a, dtype=dtype))
    return out


class AMGSolver:
    """Reusable AMG-preconditioned CG (see the module docstring)."""

    def __init__(self, method: str = "rs", max_coarse: int = 100):
        self.method = method
        self.max_coarse = max_coarse
        self.key = None
        self.setups = 0
        self.base_iters = None
        self.stale = False

    def _setup(self, indptr, indices, data):
        import pyamg
        import scipy.sparse as sp

        n = indptr.size - 1
        A = sp.csr_matrix((data.copy(), indices.copy(), indptr.copy()), shape=(n, n))
        A.sort_indices()  # pyamg needs canonical CSR (ours stores the diagonal first)
        if self.method == "rs":
            ml = pyamg.ruge_stuben_solver(A, max_coarse=self.max_coarse, keep=False)
        else:  # smoothed aggregation; 'local' weighting is a deterministic Gershgorin bound
            ml = pyamg.smoothed_aggregation_solver(
                A, max_coarse=self.max_coarse, keep=False,
                smooth=("jacobi", {"omega": 4.0 / 3.0, "weighting": "local"}))
        lv = ml.levels
        As = [diag_first(lv[i].A) for i in range(1, len(lv))]
        Ps = [lv[i].P.tocsr() for i in range(len(lv) - 1)]
        Rs = [lv[i].P.T.tocsr() for i in range(len(lv) - 1)]
        coarse = lv[-1].A.toarray()
        self.coarse_inv = np.linalg.pinv(coarse) if coarse.size else np.zeros((0, 0))
        self.A_c = As
        self.P_p = _typed([P.indptr for P in Ps], np.int64)
        self.P_i = _typed([P.indices for P in Ps], np.int32)
        self.P_d = _typed([P.data for P in Ps], np.float64)
        self.R_p = _typed([R.indptr for R in Rs], np.int64)
        self.R_i = _typed([R.indices for R in Rs], np.int32)
        self.R_d = _typed([R.data for R in Rs], np.float64)
        self._P0 = Ps[0]
        sizes = [n] + [a[0].size - 1 for a in As]
        self.xs = _typed([np.zeros(s) for s in sizes], np.float64)
        self.bs = _typed([np.zeros(s) for s in sizes], np.float64)
        self.rs = _typed([np.zeros(s) for s in sizes], np.float64)
        self.levels = len(sizes)
        self.setups += 1
        self.base_iters = None

    def solve(self, key, indptr, indices, data, b, x, rtol, maxiter):
        """Solve A x = b in place from the initial ``x``.  ``key`` names the particle of each
        unknown (row order): the same particles in another order reuse the hierarchy with its
        finest prolongator permuted; other particles force a new setup.
        Returns (iterations, relative residual)."""
        if b.size < 2 * self.max_coarse:
            from .pressure import pcg  # too small for multigrid to pay

            return pcg(indptr, indices, data, b, x, rtol, maxiter)
        if self.key is None or self.stale or not self._adopt(key):
            self._setup(indptr, indices, data)
            self.key = key.copy()
        x0 = x.copy()
        it, res = self._run(indptr, indices, data, b, x, rtol, maxiter)
        if not res <= rtol:  # a stale hierarchy may be too poor: rebuild once and retry
            self._setup(indptr, indices, data)
            self.key = key.copy()
            x[:] = x0
            it2, res = self._run(indptr, indices, data, b, x, rtol, maxiter)
            it += it2
        if self.base_iters is None:
            self.base_iters = max(it, 1)
        self.stale = it > max(2 * self.base_iters, self.base_iters + 6)
        return it, res

    def _adopt(self, key):
        """True if ``key`` holds the hierarchy's particles (permuting P_0 if reordered)."""
        if key.size != self.key.size:
            return False
        if np.array_equal(key, self.key):
            return True
        order_new, order_old = np.argsort(key, kind="stable"), np.argsort(self.key, kind="stable")
        if not np.array_equal(key[order_new], self.key[order_old]):
            return False
        perm = np.empty(key.size, dtype=np.int64)
        perm[order_new] = order_old  # row r of the new order is row perm[r] of the old one
        P0 = self._P0[perm]
        self._set_finest(P0)
        self.key = key.copy()
        return True

    def _set_finest(self, P0):
        P0 = P0.tocsr()
        R0 = P0.T.tocsr()
        self._P0 = P0
        self.P_p[0] = np.ascontiguousarray(P0.indptr, dtype=np.int64)
        self.P_i[0] = np.ascontiguousarray(P0.indices, dtype=np.int32)
        self.P_d[0] = np.ascontiguousarray(P0.data, dtype=np.float64)
        self.R_p[0] = np.ascontiguousarray(R0.indptr, dtype=np.int64)
        self.R_i[0] = np.ascontiguousarray(R0.indices, dtype=np.int32)
        self.R_d[0] = np.ascontiguousarray(R0.data, dtype=np.float64)

    def _run(self, indptr, indices, data, b, x, rtol, maxiter):
        A_p = _typed([indptr] + [a[0] for a in self.A_c], np.int64)
        A_i = _typed([indices] + [a[1] for a in self.A_c], np.int32)
        A_d = _typed([data] + [a[2] for a in self.A_c], np.float64)
        return _amg_pcg(A_p, A_i, A_d, self.P_p, self.P_i, self.P_d, self.R_p, self.R_i,
                        self.R_d, self.coarse_inv, self.xs, self.bs, self.rs, b, x, rtol, maxiter)
