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


class _Hierarchy:
    """One multigrid hierarchy and the particles (key) of its finest level, in row order."""

    def __init__(self, key, indptr, indices, data, method, max_coarse):
        import pyamg
        import scipy.sparse as sp

        n = indptr.size - 1
        A = sp.csr_matrix((data.copy(), indices.copy(), indptr.copy()), shape=(n, n))
        A.sort_indices()  # pyamg needs canonical CSR (ours stores the diagonal first)
        if method == "rs":
            ml = pyamg.ruge_stuben_solver(A, max_coarse=max_coarse, keep=False)
        else:  # smoothed aggregation; 'local' weighting is a deterministic Gershgorin bound
            ml = pyamg.smoothed_aggregation_solver(
                A, max_coarse=max_coarse, keep=False,
                smooth=("jacobi", {"omega": 4.0 / 3.0, "weighting": "local"}))
        lv = ml.levels
        self.A_c = [diag_first(lv[i].A) for i in range(1, len(lv))]
        Ps = [lv[i].P.tocsr() for i in range(len(lv) - 1)]
        coarse = lv[-1].A.toarray()
        self.coarse_inv = np.linalg.pinv(coarse)
        self.P_p, self.P_i, self.P_d = List(), List(), List()
        self.R_p, self.R_i, self.R_d = List(), List(), List()
        for P in Ps:
            self._append(P)
        sizes = [n] + [a[0].size - 1 for a in self.A_c]
        self.xs = _typed([np.zeros(m) for m in sizes], np.float64)
        self.bs = _typed([np.zeros(m) for m in sizes], np.float64)
        self.rs = _typed([np.zeros(m) for m in sizes], np.float64)
        self.levels = len(sizes)
        # operator lists: slot 0 takes the current matrix at each solve, the rest are fixed
        self.A_p = _typed([indptr] + [a[0] for a in self.A_c], np.int64)
        self.A_i = _typed([indices] + [a[1] for a in self.A_c], np.int32)
        self.A_d = _typed([data] + [a[2] for a in self.A_c], np.float64)
        self.key = key.copy()
        self.base_iters = None
        self.stale = False

    def _append(self, P, index=None):
        R = P.T.tocsr()
        parts = ((self.P_p, P.indptr, np.int64), (self.P_i, P.indices, np.int32),
                 (self.P_d, P.data, np.float64), (self.R_p, R.indptr, np.int64),
                 (self.R_i, R.indices, np.int32), (self.R_d, R.data, np.float64))
        for lst, arr, dt in parts:
            arr = np.ascontiguousarray(arr, dtype=dt)
            if index is None:
                lst.append(arr)
            else:
                lst[index] = arr
        if index == 0 or (index is None and len(self.P_p) == 1):
            self.P0 = P

    def adopt(self, key):
        """True if ``key`` holds this hierarchy's particles (permuting P_0 if reordered)."""
        if key.size != self.key.size:
            return False
        if np.array_equal(key, self.key):
            return True
        order_new, order_old = np.argsort(key, kind="stable"), np.argsort(self.key, kind="stable")
        if not np.array_equal(key[order_new], self.key[order_old]):
            return False
        perm = np.empty(key.size, dtype=np.int64)
        perm[order_new] = order_old  # row r of the new order is row perm[r] of the old one
        self._append(self.P0[perm].tocsr(), index=0)
        self.key = key.copy()
        return True

    def run(self, indptr, indices, data, b, x, rtol, maxiter):
        self.A_p[0] = np.ascontiguousarray(indptr, dtype=np.int64)
        self.A_i[0] = np.ascontiguousarray(indices, dtype=np.int32)
        self.A_d[0] = np.ascontiguousarray(data, dtype=np.float64)
        return _amg_pcg(self.A_p, self.A_i, self.A_d, self.P_p, self.P_i, self.P_d, self.R_p,
                        self.R_i, self.R_d, self.coarse_inv, self.xs, self.bs, self.rs, b, x, rtol,
                        maxiter)


class AMGSolver:
    """Reusable AMG-preconditioned CG (see the module docstring).

    Keeps the last ``cache`` hierarchies, so a set of unknowns that alternates between a few
    states (a layer whose free-surface flag flips from step to step) does not pay a setup each
    time.  ``key`` names the particle of each unknown, in row order.
    """

    def __init__(self, method: str = "rs", max_coarse: int = 100, cache: int = 4):
        self.method = method
        self.max_coarse = max_coarse
        self.cache = cache
        self.hierarchies: list[_Hierarchy] = []
        self.setups = 0

    def _setup(self, key, indptr, indices, data):
        h = _Hierarchy(key, indptr, indices, data, self.method, self.max_coarse)
        self.hierarchies = [h] + self.hierarchies[: self.cache - 1]
        self.setups += 1
        return h

    def _find(self, key):
        for k, h in enumerate(self.hierarchies):
            if not h.stale and h.adopt(key):
                self.hierarchies.insert(0, self.hierarchies.pop(k))
                return h
        return None

    @property
    def levels(self):
        return self.hierarchies[0].levels if self.hierarchies else 0

    def solve(self, key, indptr, indices, data, b, x, rtol, maxiter):
        """Solve A x = b in place from the initial ``x``; returns (iterations, relative residual)."""
        if b.size < 2 * self.max_coarse:
            from .pressure import pcg  # too small for multigrid to pay

            return pcg(indptr, indices, data, b, x, rtol, maxiter)
        h = self._find(key) or self._setup(key, indptr, indices, data)
        x0 = x.copy()
        it, res = h.run(indptr, indices, data, b, x, rtol, maxiter)
        if not res <= rtol:  # a stale hierarchy may be too poor: rebuild once and retry
            h = self._setup(key, indptr, indices, data)
            x[:] = x0
            it2, res = h.run(indptr, indices, data, b, x, rtol, maxiter)
            it += it2
        if h.base_iters is None:
            h.base_iters = max(it, 1)
        h.stale = it > max(2 * h.base_iters, h.base_iters + 6)
        return it, res
