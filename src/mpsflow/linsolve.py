"""Conjugate gradient preconditioned by algebraic multigrid, for the PPE.

The multigrid hierarchy (C/F splitting or aggregates, prolongators, coarse matrices) comes from
pyamg's classical Ruge-Stueben setup (default, with ``RS_THETA`` and ``RS_SECOND_PASS``; or
smoothed aggregation); the V-cycle and the CG iteration run in numba, so an iteration costs a few
sparse passes and no Python; the level matrices and the transfers between them are held in ELL
form (fixed-width rows: no row pointers, and the transfers' rows of 1-11 entries cost a third
less than in CSR), and CG's product sums its step length's denominator in the same pass.
Every row sum runs in its stored order with IEEE rounding (no ``fastmath``: ``jit.kernel``), so
the loops compile to the same scalar code, and give the same bits, on every x86 processor.  The
PPE matrix changes a little every step while its unknowns stay the same particles, so the
hierarchy is kept and reused as a preconditioner: the finest level always uses the current
matrix, the coarse levels a recent one.  A re-sorting of the particles
permutes the prolongator's rows; a few particles joining or leaving the unknowns (free-surface
flags flickering) give it empty / dropped rows; it is rebuilt when more than ``adopt_fraction``
of the unknowns changed since the setup, or when a solve takes ``rebuild_after`` CG
iterations more than the first solve after the setup did.  The particles shear past each
other, so the C/F splitting and the prolongators age, not only the coarse operators (on
the 0.2 mm channel at 5 deg: 6 iterations after a setup, 12-15 some 4000 steps later;
recomputing the Galerkin products R A P from the current matrix with the setup's P restores
fresh levels at first and not at all after 0.6 s; a new setup always does).  A setup costs
some 20 solves; with ``rebuild_after`` = 2 that channel sets up about once per 1000 steps and
averages 7.5 iterations, against 9.5 when it rebuilds only at twice the first count.  The
V-cycle is symmetric (forward Gauss-Seidel before, backward after, R = P^T) so the
preconditioned operator stays SPD for CG.  The coarse
levels above the coarsest are smoothed with their Galerkin matrices thinned of their smallest
entries (``COARSE_DROP``, ``thinned``): a cheaper cycle for the same iteration count.  Thinned,
a level's matrix stays symmetric, so the cycle does; each dropped entry moves the matrix by
a_ij (e_i - e_j)(e_i - e_j)^T, which leaves smooth vectors (the ones the coarse levels are for)
nearly as they were, and the thinned levels of the PPE stay positive definite
(``tests/test_linsolve.py``).  A solve that misses the tolerance is retried once on a new
hierarchy whose levels are not thinned.
"""
from __future__ import annotations

import numpy as np
from scipy.sparse import diags as sp_diags

from .jit import kernel
from .sparse import (csr_to_ell, csr_to_ell_rect, dot, ell_product_add, ell_product_dot,
                     ell_product_exact, ell_residual, ell_to_csr, pcg_ell)


@kernel(inline="always")
def _gs_row(cols, vals, inv, x, b, i):
    width = cols.shape[1]
    s = 0.0
    for k in range(1, width):
        s += vals[i, k] * x[np.uint64(cols[i, k])]
    x[i] = (b[i] - s) * inv[i]


@kernel()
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


@kernel()
def _same(a, b):
    """a == b, elementwise and in size (np.array_equal without its temporaries)."""
    if a.shape[0] != b.shape[0]:
        return False
    for i in range(a.shape[0]):
        if a[i] != b[i]:
            return False
    return True


@kernel()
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


@kernel(inline="always")
def _packed(cols, vals, off, width, l):
    """The ELL (cols, vals) views of the l-th matrix packed in the flat ``cols``, ``vals``
    (entries ``off[l]:off[l + 1]``, rows of ``width[l]``)."""
    w = width[l]
    n = (off[l + 1] - off[l]) // w
    return (cols[off[l]:off[l + 1]].reshape((n, w)), vals[off[l]:off[l + 1]].reshape((n, w)))


@kernel()
def _vcycle(fine, lv, coarse_inv, r, z):
    """z = M^-1 r with one symmetric V(1,1) cycle.

    ``fine`` = (cols, vals, inv, P_c, P_v, R_c, R_v, res): the finest level's ELL matrix and
    inverse diagonal, its prolongator and restriction (ELL: ``sparse.csr_to_ell_rect``) and
    residual buffer.  ``lv`` = the coarse levels and the transfers between them packed in flat
    arrays (``_pack_levels``), so the whole cycle takes plain arrays (no typed lists: those
    compile at run time and cost a Python call per use)."""
    (cols0, vals0, inv0, P0c, P0v, R0c, R0v, res0) = fine
    (ecols, evals, einv, eoff, ewidth, voff, xs, bs, rs,
     Pc, Pv, poff, pwidth, Rc, Rv, roff, rwidth) = lv
    nc = voff.shape[0] - 1  # coarse levels
    # level 0 (fine): pre-smooth from zero, residual, restrict
    z[:] = 0.0
    if nc == 0:
        for a in range(r.shape[0]):
            s = 0.0
            for c in range(r.shape[0]):
                s += coarse_inv[a, c] * r[c]
            z[a] = s
        return
    _gs(cols0, vals0, inv0, z, r, True)
    ell_residual(cols0, vals0, z, r, res0)
    ell_product_exact(R0c, R0v, res0, bs[voff[0]:voff[1]])
    for l in range(nc - 1):  # coarse levels above the coarsest
        cols, vals = _packed(ecols, evals, eoff, ewidth, l)
        x = xs[voff[l]:voff[l + 1]]
        b = bs[voff[l]:voff[l + 1]]
        rr = rs[voff[l]:voff[l + 1]]
        x[:] = 0.0
        _gs(cols, vals, einv[voff[l]:voff[l + 1]], x, b, True)
        ell_residual(cols, vals, x, b, rr)
        Rl_c, Rl_v = _packed(Rc, Rv, roff, rwidth, l)
        ell_product_exact(Rl_c, Rl_v, rr, bs[voff[l + 1]:voff[l + 2]])
    b = bs[voff[nc - 1]:voff[nc]]
    xl = xs[voff[nc - 1]:voff[nc]]
    m = b.shape[0]
    for a in range(m):
        s = 0.0
        for c in range(m):
            s += coarse_inv[a, c] * b[c]
        xl[a] = s
    for l in range(nc - 2, -1, -1):  # back up: prolongate and correct, post-smooth
        cols, vals = _packed(ecols, evals, eoff, ewidth, l)
        x = xs[voff[l]:voff[l + 1]]
        Pl_c, Pl_v = _packed(Pc, Pv, poff, pwidth, l)
        ell_product_add(Pl_c, Pl_v, xs[voff[l + 1]:voff[l + 2]], x)
        _gs(cols, vals, einv[voff[l]:voff[l + 1]], x, bs[voff[l]:voff[l + 1]], False)
    ell_product_add(P0c, P0v, xs[voff[0]:voff[1]], z)
    _gs(cols0, vals0, inv0, z, r, False)


@kernel()
def _amg_pcg(fine, lv, coarse_inv, b, x, rtol, maxiter):
    n = b.shape[0]
    bnorm = np.sqrt(dot(b, b))
    if bnorm == 0.0:
        x[:] = 0.0
        return 0, 0.0
    cols, vals = fine[0], fine[1]
    r = np.empty(n)
    ell_residual(cols, vals, x, b, r)
    rnorm = np.sqrt(dot(r, r))
    if rnorm <= rtol * bnorm:
        return 0, rnorm / bnorm
    z = np.empty(n)
    _vcycle(fine, lv, coarse_inv, r, z)
    p = z.copy()
    q = np.empty(n)
    rz = dot(r, z)
    it = 0
    while it < maxiter:
        it += 1
        alpha = rz / ell_product_dot(cols, vals, p, q)
        for k in range(n):
            x[k] += alpha * p[k]
            r[k] -= alpha * q[k]
        rnorm = np.sqrt(dot(r, r))
        if rnorm <= rtol * bnorm:
            break
        _vcycle(fine, lv, coarse_inv, r, z)
        rz_new = dot(r, z)
        beta = rz_new / rz
        rz = rz_new
        for k in range(n):
            p[k] = z[k] + beta * p[k]
    return it, rnorm / bnorm


@kernel()
def _amg_pcg_fine(cols0, vals0, transfer0, lv, coarse_inv, b, x, rtol, maxiter):
    """``_amg_pcg`` with the finest level given as its matrix (ELL, diagonal first: its inverse
    diagonal is taken from ``vals0`` here) and ``transfer0`` = (P0 cols, vals, R0 cols, vals,
    residual buffer)."""
    P0c, P0v, R0c, R0v, res0 = transfer0
    inv0 = 1.0 / vals0[:, 0]
    fine = (cols0, vals0, inv0, P0c, P0v, R0c, R0v, res0)
    return _amg_pcg(fine, lv, coarse_inv, b, x, rtol, maxiter)


#: Ruge-Stueben setup: strength threshold and the second pass of the C/F splitting (which makes
#: every strong F-F connection share a C point).  pyamg's defaults are 0.25 and no second pass;
#: measured over 3000 steps of the 0.2 mm runs at 10 deg (CG iterations per step, operator
#: complexity): channel 6.76 (1.41) with the defaults, theta 0.1 5.87 (1.44), second pass alone
#: 5.44 (1.62), both 5.27 (1.46); film 8.00 -> 6.08 with both; the 2 deg channel 2.73 -> 2.74.
RS_THETA = 0.1
RS_SECOND_PASS = True

#: The coarse levels above the coarsest (which is solved exactly) are smoothed, and their
#: residuals taken, with their Galerkin matrix thinned: an off-diagonal entry
#: with |a_ij| < COARSE_DROP sqrt(m_i m_j) (m_i: the largest off-diagonal magnitude of row i) is
#: left out and added to the diagonal (``thinned``).  The next level down stays the Galerkin
#: product of the full matrix.  Half the entries of these coarse rows are below 5 % of their
#: row's largest.  On the 0.2 mm channel at 2 / 5 / 15 deg a hierarchy set up on every step takes
#: 2.25 / 2.59 / 4.60 CG iterations thinned, 2.27 / 2.63 / 4.65 not
#: (``benchmarks/bench_ppe_iterations.py``, "hierarchy" rows), and its V-cycle costs 0.88-0.94 of
#: the one not thinned (``benchmarks/bench_components.py``).  The idea of thinning coarse
#: operators by lumping is that of R. D. Falgout and J. B. Schroder, "Non-Galerkin coarse grids
#: for algebraic multigrid", SIAM J. Sci. Comput. 36 (2014).
COARSE_DROP = 0.02


@kernel()
def _thin_rows(indptr, indices, data, theta):
    """``thinned`` on CSR arrays (no duplicates; the columns in any order, as pyamg's Galerkin
    products leave them): (indptr, indices, data) of the result, each row's kept entries in
    their stored order, its dropped ones summed in their stored order and added to its
    diagonal; entries that come out exactly zero are left out."""
    n = indptr.shape[0] - 1
    m = np.zeros(n)
    for i in range(n):
        for k in range(indptr[i], indptr[i + 1]):
            if indices[k] != i and abs(data[k]) > m[i]:
                m[i] = abs(data[k])
    lump = np.zeros(n)
    keep = np.zeros(data.shape[0], dtype=np.bool_)
    for i in range(n):
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            if j != i and abs(data[k]) < theta * np.sqrt(m[i] * m[j]):
                lump[i] += data[k]
            else:
                keep[k] = True
    out_ptr = np.zeros(n + 1, dtype=np.int64)
    out_ind = np.empty(data.shape[0], dtype=np.int32)
    out_dat = np.empty(data.shape[0])
    q = 0
    for i in range(n):
        for k in range(indptr[i], indptr[i + 1]):
            if keep[k]:
                v = data[k] + lump[i] if indices[k] == i else data[k]
                if v != 0.0:
                    out_ind[q] = indices[k]
                    out_dat[q] = v
                    q += 1
        out_ptr[i + 1] = q
    return out_ptr, out_ind[:q].copy(), out_dat[:q].copy()


def thinned(A, theta):
    """Symmetric CSR matrix A without its off-diagonal entries |a_ij| < theta sqrt(m_i m_j)
    (m_i: row i's largest off-diagonal magnitude), each added to its row's diagonal.  The test is
    symmetric in i and j, so the result stays symmetric; the row sums stay (A 1 = A' 1), so the
    near-null space of the pressure (the constant) stays; and a row's diagonal dominance
    a_ii - sum |a_ij| never falls, since a dropped negative entry takes as much from the diagonal
    as from the off-diagonal sum and a positive one adds to the diagonal.  Every row of A must
    hold its diagonal (those of the Galerkin levels of an SPD matrix do)."""
    import scipy.sparse as sp

    if theta <= 0.0:
        return A.tocsr()
    indptr, indices, data = _thin_rows(*_csr_arrays(A), float(theta))
    return sp.csr_matrix((data, indices, indptr), shape=A.shape)


def coarse_inverse(A):
    """The pseudo-inverse of the coarsest level's matrix (dense, at most ``max_coarse`` rows),
    computed on one BLAS thread.  OpenBLAS splits LAPACK's work by its thread count, and on some
    processors (for matrices of some 60 rows and more) the bits of the result then depend on
    it: a run with ``OMP_NUM_THREADS=2`` can differ from one with 1 in the 16th digit.  One thread here keeps every run's results independent of the thread settings
    (``tests/test_reliability.py``); at this size threads buy nothing."""
    global _BLAS_CONTROL
    if _BLAS_CONTROL is None:  # finding the loaded BLAS libraries costs 1.6 ms: once per process
        from threadpoolctl import ThreadpoolController

        _BLAS_CONTROL = ThreadpoolController()
    with _BLAS_CONTROL.limit(limits=1, user_api="blas"):
        return np.linalg.pinv(A.toarray())


_BLAS_CONTROL = None  # coarse_inverse's threadpoolctl controller


def _concat(arrays, dtype):
    """One flat array of ``arrays`` and the offsets of each (len(arrays) + 1)."""
    arrays = [np.ascontiguousarray(a, dtype=dtype).ravel() for a in arrays]
    off = np.zeros(len(arrays) + 1, dtype=np.int64)
    off[1:] = np.cumsum([a.size for a in arrays])
    flat = np.concatenate(arrays) if arrays else np.zeros(0, dtype=dtype)
    return flat, off


def _csr_arrays(M):
    M = M.tocsr()
    return (np.ascontiguousarray(M.indptr, dtype=np.int64),
            np.ascontiguousarray(M.indices, dtype=np.int32),
            np.ascontiguousarray(M.data, dtype=np.float64))


@kernel()
def _permuted_transfer(Pc, Pv, counts, perm, ncoarse):
    """``_transfer`` of P_0 with its rows permuted (row r = setup row ``perm[r]``; ``counts``:
    the setup rows' entries) straight from the setup's ELL arrays: the rows copied, R = P^T
    built with each row's fine indices ascending, as from CSR (the same arrays, bit for bit)."""
    n, w = perm.shape[0], Pc.shape[1]
    cols = np.empty((n, w), dtype=np.int32)
    vals = np.empty((n, w))
    rptr = np.zeros(ncoarse + 1, dtype=np.int64)
    for r in range(n):
        src = perm[r]
        for k in range(w):
            cols[r, k] = Pc[src, k]
            vals[r, k] = Pv[src, k]
        for k in range(counts[src]):
            rptr[Pc[src, k] + 1] += 1
    for c in range(ncoarse):
        rptr[c + 1] += rptr[c]
    rind = np.empty(rptr[ncoarse], dtype=np.int32)
    rdat = np.empty(rptr[ncoarse])
    fill = rptr[:-1].copy()
    for r in range(n):  # R's rows: the fine rows in ascending order
        src = perm[r]
        for k in range(counts[src]):
            c = Pc[src, k]
            rind[fill[c]] = r
            rdat[fill[c]] = Pv[src, k]
            fill[c] += 1
    rcols, rvals = csr_to_ell_rect(rptr, rind, rdat)
    return cols, vals, rcols, rvals


def _transfer(P):
    """(P cols, vals, R cols, vals): prolongator P and restriction R = P^T in ELL form."""
    return (*csr_to_ell_rect(*_csr_arrays(P)), *csr_to_ell_rect(*_csr_arrays(P.T)))


def _pack_levels(coarse_A, Ps):
    """The coarse levels 1..L-1 (ELL matrices from diagonal-first CSR ``coarse_A``) and the
    prolongators / restrictions between levels 1..L-1 (``Ps`` = P_1 .. P_{L-2}, in ELL form:
    ``_transfer``) as the flat tuple ``_vcycle`` takes."""
    ells = [csr_to_ell(*a) for a in coarse_A]
    ecols, eoff = _concat([e[0] for e in ells], np.int32)
    evals, _ = _concat([e[1] for e in ells], np.float64)
    ewidth = np.array([e[0].shape[1] for e in ells], dtype=np.int64)
    einv, voff = _concat([1.0 / e[1][:, 0] for e in ells], np.float64)
    transfers = [_transfer(P) for P in Ps]
    packed = []
    for j in range(0, 4, 2):  # the prolongators, then the restrictions
        c, off = _concat([t[j] for t in transfers], np.int32)
        v, _ = _concat([t[j + 1] for t in transfers], np.float64)
        width = np.array([t[j].shape[1] for t in transfers], dtype=np.int64)
        packed += [c, v, off, width]
    size = int(voff[-1])
    return (ecols, evals, einv, eoff, ewidth, voff, np.zeros(size), np.zeros(size),
            np.zeros(size), *packed)


class _Hierarchy:
    """One multigrid hierarchy and the particles (key) of its finest level, in row order."""

    def __init__(self, key, indptr, indices, data, method, max_coarse, coarse_drop=COARSE_DROP):
        import pyamg
        import scipy.sparse as sp

        n = indptr.size - 1
        A = sp.csr_matrix((data.copy(), indices.copy(), indptr.copy()), shape=(n, n))
        A.sort_indices()  # pyamg needs canonical CSR (ours stores the diagonal first)
        if method == "rs":
            ml = pyamg.ruge_stuben_solver(A, max_coarse=max_coarse, keep=False,
                                          strength=("classical", {"theta": RS_THETA}),
                                          CF=("RS", {"second_pass": RS_SECOND_PASS}))
        else:  # smoothed aggregation; 'local' weighting is a deterministic Gershgorin bound
            ml = pyamg.smoothed_aggregation_solver(
                A, max_coarse=max_coarse, keep=False,
                smooth=("jacobi", {"omega": 4.0 / 3.0, "weighting": "local"}))
        lv = ml.levels
        Ps = [lv[i].P.tocsr() for i in range(len(lv) - 1)]
        self.coarse_inv = coarse_inverse(lv[-1].A if len(lv) > 1 else A)
        self.levels = len(lv)
        coarse = [lv[i].A for i in range(1, len(lv))]
        # the levels that are smoothed are thinned; the coarsest is solved exactly (coarse_inv)
        coarse = [thinned(a, coarse_drop) for a in coarse[:-1]] + coarse[-1:]
        self.lv = _pack_levels([diag_first(a) for a in coarse], Ps[1:])
        self.key = key.copy()
        self._setup_order = np.argsort(key, kind="stable")
        self._setup_sorted = key[self._setup_order]
        self._setup_P0 = Ps[0] if Ps else None  # adopt() derives the current P_0 from it
        self._set_P0(self._setup_P0)
        self._setup_transfer0 = self._transfer0  # and a re-sorting, from these
        self._setup_counts = np.diff(Ps[0].indptr).astype(np.int64) if Ps else None
        self.changed = 0  # particles that differ from the setup's unknowns
        self.near_uses = 0
        self.near_limit = 3
        self.base_iters = None
        self.stale = False

    def _set_P0(self, P):
        if P is None:
            self._transfer0 = (np.zeros((0, 1), np.int32), np.zeros((0, 1))) * 2
        else:
            self._transfer0 = _transfer(P)

    def adopt(self, key, max_new=0):
        """True if this hierarchy can precondition the unknowns ``key`` (particle of each row).

        P_0 for ``key`` is derived from the P_0 of the setup: rows follow the particles (a
        re-sorting permutes them); when at most ``max_new`` particles differ from the setup's
        (rows flagged free surface for a step or two), rows of particles that left are dropped
        and particles not in the setup get an empty row, so the coarse levels ignore them and
        the fine-level smoother alone treats them.  The V-cycle stays symmetric, so CG stays
        valid; the setup's own P_0 comes back when its particles do.
        """
        if _same(key, self.key):
            return self._count_use()
        if self._setup_P0 is None:
            return False
        pos = np.minimum(np.searchsorted(self._setup_sorted, key), self._setup_sorted.size - 1)
        found = self._setup_sorted[pos] == key
        nfound = int(found.sum())
        changed = (key.size - nfound) + (self._setup_sorted.size - nfound)
        if changed > max_new:
            return False
        perm = np.where(found, self._setup_order[pos], 0)  # setup row of each new row
        if changed:  # a near set: rows of particles not in the setup left empty
            P = (sp_diags(found.astype(np.float64)) @ self._setup_P0[perm]).tocsr()
            P.eliminate_zeros()
            self._set_P0(P)
        else:  # a re-sorting: the setup's rows of P_0 permuted (and R_0's columns)
            Pc, Pv, Rc, _ = self._setup_transfer0
            self._transfer0 = _permuted_transfer(Pc, Pv, self._setup_counts, perm, Rc.shape[0])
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

    def fine_level(self, cols, vals):
        """The ``fine`` tuple ``_vcycle`` takes for the current matrix (ELL, diagonal first)."""
        return (cols, vals, 1.0 / vals[:, 0], *self._transfer0, np.empty(cols.shape[0]))

    def run(self, cols, vals, b, x, rtol, maxiter):
        """CG on the current matrix (ELL, diagonal first; the finest level always takes it) with
        this hierarchy."""
        return _amg_pcg_fine(cols, vals, (*self._transfer0, np.empty(b.size)), self.lv,
                             self.coarse_inv, b, x, rtol, maxiter)


class AMGSolver:
    """Reusable AMG-preconditioned CG (see the module docstring).

    Keeps the last ``cache`` hierarchies, so a set of unknowns that alternates between a few
    states (a layer whose free-surface flag flips from step to step) does not pay a setup each
    time, and adapts one to a set that differs by a few particles (``_Hierarchy.adopt``).  ``key`` names the particle of each unknown, in row order.
    """

    def __init__(self, method: str = "rs", max_coarse: int = 100, cache: int = 8,
                 adopt_fraction: float = 0.05, rebuild_after: int = 2,
                 coarse_drop: float = COARSE_DROP):
        self.coarse_drop = coarse_drop
        self.adopt_fraction = adopt_fraction
        self.rebuild_after = rebuild_after
        self.method = method
        self.max_coarse = max_coarse
        self.cache = cache
        self.hierarchies: list[_Hierarchy] = []
        self.setups = 0

    def _setup(self, key, indptr, indices, data, coarse_drop=None):
        h = _Hierarchy(key, indptr, indices, data, self.method, self.max_coarse,
                       self.coarse_drop if coarse_drop is None else coarse_drop)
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
        """Solve A x = b in place from the initial ``x``, A in CSR form with the diagonal first
        in each row; returns (iterations, relative residual).  See ``solve_ell``."""
        cols, vals = csr_to_ell(indptr, indices, data)
        return self.solve_ell(key, cols, vals, np.diff(indptr), b, x, rtol, maxiter,
                              csr=(indptr, indices, data))

    def solve_ell(self, key, cols, vals, counts, b, x, rtol, maxiter, csr=None):
        """Solve A x = b in place from the initial ``x``, A in ELL form (``cols``, ``vals``,
        ``counts`` entries per row: ``ppe.assemble_ppe_ell``); returns (iterations,
        relative residual).  ``csr``: the same matrix in CSR form, if at hand (a setup needs
        it; otherwise it is derived when one is due)."""
        if b.size < 2 * self.max_coarse:
            return pcg_ell(cols, vals, b, x, rtol, maxiter)  # too small for multigrid to pay
        h = self._find(key) or self._setup(key, *(csr or ell_to_csr(cols, vals, counts)))
        x0 = x.copy()
        it, res = h.run(cols, vals, b, x, rtol, maxiter)
        if not res <= rtol:  # a stale (or thinned) hierarchy may be too poor: retry once on a
            # new one with the Galerkin coarse levels as they are
            h = self._setup(key, *(csr or ell_to_csr(cols, vals, counts)), coarse_drop=0.0)
            x[:] = x0
            it2, res = h.run(cols, vals, b, x, rtol, maxiter)
            it += it2
        if h.base_iters is None:
            h.base_iters = max(it, 1)
        if not h.changed:  # its own particles: an aged hierarchy (a near set costs more anyway)
            h.stale = it >= h.base_iters + self.rebuild_after
        return it, res
