"""Conjugate gradient preconditioned by algebraic multigrid, for the PPE.

The multigrid hierarchy (C/F splitting or aggregates, prolongators, coarse matrices) comes from
pyamg's classical Ruge-Stueben setup (default; or smoothed aggregation); the V-cycle and the CG iteration run in numba, so an iteration costs a few
sparse passes and no Python; the level matrices are held in ELL form (fixed-width rows, which
vectorise) for the smoother and the residuals.  The PPE matrix changes a little every step while its unknowns stay
the same particles, so the hierarchy is kept and reused as a preconditioner: the finest level
always uses the current matrix, the coarse levels a recent one.  A re-sorting of the particles
permutes the prolongator's rows; a few particles joining or leaving the unknowns (free-surface
flags flickering) give it empty / dropped rows; it is rebuilt when more than ``adopt_fraction``
of the unknowns changed since the setup, or when a solve takes ``rebuild_after`` CG
iterations more than the first solve after the setup did.  The particles shear past each
other, so the C/F splitting and the prolongators age, not only the coarse operators (measured
on the 0.2 mm channel at 5 deg: 6 iterations after a setup, 12-15 some 4000 steps later;
recomputing the Galerkin products R A P from the current matrix with the old P brought that
back to fresh levels at first and not at all after 0.6 s; a new setup always does).  A setup
costs some 20 solves; with ``rebuild_after`` = 2 that channel sets up about once per 1000
steps and averages 7.5 iterations, against 9.5 with the older rule (rebuild at twice the
count).  The V-cycle is symmetric (forward Gauss-Seidel
before, backward after, R = P^T) so the preconditioned operator stays SPD for CG.
"""
from __future__ import annotations

import numpy as np
from numba import njit
from numba.typed import List
from scipy.sparse import diags as sp_diags

from .pressure import _dot, _spmv, csr_to_ell


@njit(cache=True, fastmath=True)
def _ell_spmv(cols, vals, x, out):
    n, width = cols.shape
    for i in range(n):
        s = 0.0
        for k in range(width):
            s += vals[i, k] * x[cols[i, k]]
        out[i] = s


@njit(cache=True, fastmath=True)
def _ell_residual(cols, vals, x, b, out):
    n, width = cols.shape
    for i in range(n):
        s = 0.0
        for k in range(width):
            s += vals[i, k] * x[cols[i, k]]
        out[i] = b[i] - s


@njit(cache=True, fastmath=True, inline="always")
def _gs_row(cols, vals, inv, x, b, i):
    width = cols.shape[1]
    s = 0.0
    for k in range(1, width):
        s += vals[i, k] * x[cols[i, k]]
    x[i] = (b[i] - s) * inv[i]


@njit(cache=True, fastmath=True)
def _gs(cols, vals, inv, x, b, forward):
    """One Gauss-Seidel sweep on an ELL matrix whose rows store their diagonal first (``inv``:
    the inverse diagonal).  Rows are visited in the interleaved order 0, h, 1, h+1, ..., h-1,
    2h-1 (, 2h) with h = n // 2, and backward in exactly the reverse order, so the forward /
    backward pair stays a symmetric smoother.  Two halves of the domain form two independent
    dependency chains, which the processor overlaps: a sweep in plain order waits on x[i-1]
    at every row (measured about 1.5-2x slower here)."""
    n = cols.shape[0]
    h = n // 2
    if forward:
        for t in range(h):
            _gs_row(cols, vals, inv, x, b, t)
            _gs_row(cols, vals, inv, x, b, t + h)
        if n % 2 == 1:
            _gs_row(cols, vals, inv, x, b, n - 1)
    else:
        if n % 2 == 1:
            _gs_row(cols, vals, inv, x, b, n - 1)
        for t in range(h):
            _gs_row(cols, vals, inv, x, b, 2 * h - 1 - t)
            _gs_row(cols, vals, inv, x, b, h - 1 - t)


@njit(cache=True)
def _inverse_diagonal(vals, out):
    for i in range(vals.shape[0]):
        out[i] = 1.0 / vals[i, 0]


@njit(cache=True)
def _diag_to_front(indptr, indices, data):
    for i in range(indptr.shape[0] - 1):
        for k in range(indptr[i], indptr[i + 1]):
            if indices[k] == i:
                a = indptr[i]
                indices[a], indices[k] = indices[k], indices[a]
                data[a], data[k] = data[k], data[a]
                break


def diag_first(A):
    """Copy of CSR matrix A with each row's diagonal entry moved to the front."""
    A = A.tocsr(copy=True)
    A.sort_indices()
    ip = np.ascontiguousarray(A.indptr, dtype=np.int64)
    ind = np.ascontiguousarray(A.indices, dtype=np.int32).copy()
    dat = np.ascontiguousarray(A.data, dtype=np.float64).copy()
    _diag_to_front(ip, ind, dat)
    return ip, ind, dat


@njit(cache=True)
def _vcycle(A_c, A_v, A_inv, P_p, P_i, P_d, R_p, R_i, R_d, coarse_inv, xs, bs, rs, r, z):
    """z = M^-1 r with one symmetric V(1,1) cycle; the level-l matrix is (A_c[l], A_v[l]) (ELL)."""
    nlev = len(A_c)
    b = r
    for l in range(nlev - 1):
        x = z if l == 0 else xs[l]
        x[:] = 0.0
        _gs(A_c[l], A_v[l], A_inv[l], x, b, True)
        _ell_residual(A_c[l], A_v[l], x, b, rs[l])
        _spmv(R_p[l], R_i[l], R_d[l], rs[l], bs[l + 1])
        b = bs[l + 1]
    xl = xs[nlev - 1]
    nc = b.shape[0]
    for a in range(nc):
        s = 0.0
        for c in range(nc):
            s += coarse_inv[a, c] * b[c]
        xl[a] = s
    if nlev == 1:
        z[:] = xl
    for l in range(nlev - 2, -1, -1):
        x = z if l == 0 else xs[l]
        _spmv(P_p[l], P_i[l], P_d[l], xs[l + 1], rs[l])
        corr = rs[l]
        for k in range(x.shape[0]):
            x[k] += corr[k]
        _gs(A_c[l], A_v[l], A_inv[l], x, r if l == 0 else bs[l], False)


@njit(cache=True)
def _amg_pcg(A_c, A_v, A_inv, P_p, P_i, P_d, R_p, R_i, R_d, coarse_inv, xs, bs, rs, b, x, rtol,
             maxiter):
    n = b.shape[0]
    bnorm = np.sqrt(_dot(b, b))
    if bnorm == 0.0:
        x[:] = 0.0
        return 0, 0.0
    cols, vals = A_c[0], A_v[0]
    r = np.empty(n)
    _ell_residual(cols, vals, x, b, r)
    rnorm = np.sqrt(_dot(r, r))
    if rnorm <= rtol * bnorm:
        return 0, rnorm / bnorm
    z = np.empty(n)
    _vcycle(A_c, A_v, A_inv, P_p, P_i, P_d, R_p, R_i, R_d, coarse_inv, xs, bs, rs, r, z)
    p = z.copy()
    q = np.empty(n)
    rz = _dot(r, z)
    it = 0
    while it < maxiter:
        it += 1
        _ell_spmv(cols, vals, p, q)
        alpha = rz / _dot(p, q)
        for k in range(n):
            x[k] += alpha * p[k]
            r[k] -= alpha * q[k]
        rnorm = np.sqrt(_dot(r, r))
        if rnorm <= rtol * bnorm:
            break
        _vcycle(A_c, A_v, A_inv, P_p, P_i, P_d, R_p, R_i, R_d, coarse_inv, xs, bs, rs, r, z)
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
        # operator lists (ELL): slot 0 takes the current matrix at each solve, the rest are fixed
        ells = [csr_to_ell(np.asarray(indptr, np.int64), np.asarray(indices, np.int32),
                           np.asarray(data, np.float64))]
        ells += [csr_to_ell(np.asarray(a[0], np.int64), np.asarray(a[1], np.int32),
                            np.asarray(a[2], np.float64)) for a in self.A_c]
        self.A_cols = List([e[0] for e in ells])
        self.A_vals = List([e[1] for e in ells])
        self.A_inv = List([1.0 / e[1][:, 0] for e in ells])  # slot 0: refreshed at each solve
        self.key = key.copy()
        self._setup_order = np.argsort(key, kind="stable")
        self._setup_sorted = key[self._setup_order]
        self._setup_P0 = Ps[0]  # adopt() derives the current level-0 prolongator from it
        self.changed = 0  # particles that differ from the setup's unknowns
        self.near_uses = 0
        self.near_limit = 3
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

    def adopt(self, key, max_new=0):
        """True if this hierarchy can precondition the unknowns ``key`` (particle of each row).

        P_0 for ``key`` is derived from the P_0 of the setup: rows follow the particles (a
        re-sorting permutes them); when at most ``max_new`` particles differ from the setup's
        (rows flagged free surface for a step or two), rows of particles that left are dropped
        and particles not in the setup get an empty row, so the coarse levels ignore them and
        the fine-level smoother alone treats them.  The V-cycle stays symmetric, so CG stays
        valid; the setup's own P_0 comes back when its particles do.
        """
        if key.size == self.key.size and np.array_equal(key, self.key):
            return self._count_use()
        pos = np.minimum(np.searchsorted(self._setup_sorted, key), self._setup_sorted.size - 1)
        found = self._setup_sorted[pos] == key
        nfound = int(found.sum())
        changed = (key.size - nfound) + (self._setup_sorted.size - nfound)
        if changed > max_new:
            return False
        perm = np.where(found, self._setup_order[pos], 0)  # setup row of each new row
        P = self._setup_P0[perm].tocsr()
        if changed:
            P = (sp_diags(found.astype(np.float64)) @ P).tocsr()
            P.eliminate_zeros()
        self._append(P, index=0)
        if key.size != self.key.size:
            for lst in (self.xs, self.bs, self.rs):
                lst[0] = np.zeros(key.size)
        self.changed = changed
        self.key = key.copy()
        return self._count_use()

    def _count_use(self):
        """Near sets are for transients: a near set still in use after ``near_limit`` solves
        gets a setup of its own (False here)."""
        if not self.changed:
            self.near_uses = 0
            return True
        if self.near_uses >= self.near_limit:
            return False
        self.near_uses += 1
        return True

    def run(self, indptr, indices, data, b, x, rtol, maxiter):
        cols, vals = csr_to_ell(indptr, indices, data)
        self.A_cols[0] = cols
        self.A_vals[0] = vals
        inv = self.A_inv[0]
        if inv.shape[0] != vals.shape[0]:
            inv = np.empty(vals.shape[0])
        _inverse_diagonal(vals, inv)
        self.A_inv[0] = inv
        return _amg_pcg(self.A_cols, self.A_vals, self.A_inv, self.P_p, self.P_i, self.P_d, self.R_p,
                        self.R_i, self.R_d, self.coarse_inv, self.xs, self.bs, self.rs, b, x, rtol,
                        maxiter)


class AMGSolver:
    """Reusable AMG-preconditioned CG (see the module docstring).

    Keeps the last ``cache`` hierarchies, so a set of unknowns that alternates between a few
    states (a layer whose free-surface flag flips from step to step) does not pay a setup each
    time, and adapts one to a set that differs by a few particles (``_Hierarchy.adopt``).  ``key`` names the particle of each unknown, in row order.
    """

    def __init__(self, method: str = "rs", max_coarse: int = 100, cache: int = 8,
                 adopt_fraction: float = 0.05, rebuild_after: int = 2):
        self.adopt_fraction = adopt_fraction
        self.rebuild_after = rebuild_after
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
        budget = max(1, int(self.adopt_fraction * key.size))
        for max_new in (0, budget):  # the same particles first, then a near set
            for k, h in enumerate(self.hierarchies):
                if not h.stale and h.adopt(key, max_new):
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
        if not h.changed:  # its own particles: an aged hierarchy (a near set costs more anyway)
            h.stale = it >= h.base_iters + self.rebuild_after
        return it, res
