"""Sparse matrices in the two forms the solver uses, and the conjugate gradient on them.

CSR (``indptr``, ``indices``, ``data``) is the exchange form (pyamg's setup, the tests); ELL
(``cols``, ``vals``: every row padded to one width, the padding pointing at the row itself with
value 0) is the form the kernels sum over: fixed-width rows let the compiler vectorise the row
sums.  Matrices whose rows store their diagonal first (the PPE, the implicit viscous matrix) give
the Jacobi preconditioner of ``pcg_ell`` as ``vals[:, 0]``.  ``linsolve`` builds the multigrid
preconditioner on the same forms.

Gathered indices (a neighbour's column, ``x[cols[k]]``) are cast to unsigned in the hot loops:
numba wraps a signed index around (x[-1] is the last element), which costs three instructions
per gathered element, and the compiler cannot prove a loaded index is >= 0.  Indices here are
never negative, so the cast changes no result.
"""
from __future__ import annotations

import numpy as np

from .jit import cached_kernel, kernel


@kernel()
def csr_to_ell(indptr, indices, data):
    """ELL (padded rows) copy of a diagonal-first CSR matrix: ``(cols, vals)``, both (n, W) with W
    the longest row; padding points at the row itself with a zero value.  Fixed-width rows let
    the compiler vectorise the row sums (about 2x faster than CSR here)."""
    return pack_ell(indices, data, indptr[:-1], indptr[1:] - indptr[:-1])


@kernel()
def pack_ell(col_src, val_src, first, count):
    """ELL arrays (n, W) of rows i = the ``count[i]`` entries from ``first[i]`` on, W the longest
    row; padding points at the row itself with a zero value."""
    n = first.shape[0]
    width = 1
    for i in range(n):
        if count[i] > width:
            width = count[i]
    cols = np.empty((n, width), dtype=np.int32)
    vals = np.zeros((n, width))
    for i in range(n):
        k0 = first[i]
        m = count[i]
        for k in range(width):
            if k < m:
                cols[i, k] = col_src[k0 + k]
                vals[i, k] = val_src[k0 + k]
            else:
                cols[i, k] = i
    return cols, vals


@kernel()
def csr_to_ell_rect(indptr, indices, data):
    """ELL (cols, vals) copy of any CSR matrix (a prolongator, a restriction: not square, no
    diagonal): rows in their CSR order, padded to the longest with column 0 and value 0, so a
    row sum over the padding adds zeros after the CSR entries (``ell_product_exact`` gives the
    CSR product's bits).  1.2-1.6x faster than the CSR product on rows of 1-11 entries
    (the V-cycle's transfers on the paper case: ``benchmarks/README.md``)."""
    n = indptr.shape[0] - 1
    cols, vals = pack_ell(indices, data, indptr[:-1], indptr[1:] - indptr[:-1])
    for i in range(n):
        for k in range(indptr[i + 1] - indptr[i], cols.shape[1]):
            cols[i, k] = 0
    return cols, vals


@kernel()
def ell_to_csr(cols, vals, counts):
    """CSR (indptr, indices, data) of ELL rows holding ``counts`` entries each (the inverse of
    ``csr_to_ell``)."""
    n = counts.shape[0]
    indptr = np.zeros(n + 1, dtype=np.int64)
    for r in range(n):
        indptr[r + 1] = indptr[r] + counts[r]
    indices = np.empty(indptr[n], dtype=np.int32)
    data = np.empty(indptr[n], dtype=np.float64)
    for r in range(n):
        for k in range(counts[r]):
            indices[indptr[r] + k] = cols[r, k]
            data[indptr[r] + k] = vals[r, k]
    return indptr, indices, data


@kernel()
def longest_row(start):
    """Entries of the longest row of a CSR structure with row starts ``start`` (the neighbour
    list)."""
    longest = 0
    for i in range(start.shape[0] - 1):
        if start[i + 1] - start[i] > longest:
            longest = start[i + 1] - start[i]
    return longest


@kernel()
def csr_product(indptr, indices, data, xv, out):
    """out = A xv, A in CSR form, each row summed in stored order."""
    for r in range(indptr.shape[0] - 1):
        s = 0.0
        for k in range(indptr[r], indptr[r + 1]):
            s += data[k] * xv[np.uint64(indices[k])]
        out[r] = s


@kernel(inline="always")
def row_sum(cols, vals, xv, r):
    """sum_k vals[r, k] xv[cols[r, k]] of ELL row r, in its stored order, padding included:
    the row sum of every ELL kernel here."""
    s = 0.0
    for k in range(cols.shape[1]):
        s += vals[r, k] * xv[np.uint64(cols[r, k])]
    return s


@kernel()
def ell_product_exact(cols, vals, xv, out):
    """out = A xv on ELL rows, each row summed in its stored order (the CSR order, then the
    padding's zeros): the CSR product to the last bit, some 30 % faster (no row pointers)."""
    for r in range(cols.shape[0]):
        out[r] = row_sum(cols, vals, xv, r)


@kernel()
def ell_product_add(cols, vals, xv, out):
    """out += A xv on ELL rows, each row's sum in its stored order (``ell_product_exact``), then
    added: the product and the addition to the last bit, in one pass."""
    for r in range(cols.shape[0]):
        out[r] += row_sum(cols, vals, xv, r)


@kernel()
def ell_product_dot(cols, vals, xv, out):
    """out = A xv (``ell_product_exact``) and returns xv . out summed in index order
    (``dot(xv, out)`` to the last bit): CG's product and its step length's denominator in
    one pass, the dot product's chain of additions hidden behind the rows."""
    d = 0.0
    for r in range(cols.shape[0]):
        s = row_sum(cols, vals, xv, r)
        out[r] = s
        d += xv[r] * s
    return d


@kernel()
def ell_residual(cols, vals, x, b, out):
    """out = b - A x on ELL rows, each row's sum in its stored order (``ell_product_exact``)."""
    for i in range(cols.shape[0]):
        out[i] = b[i] - row_sum(cols, vals, x, i)


@kernel()
def dot(a, b):
    """a . b summed in index order (the same bits on any machine and thread count)."""
    s = 0.0
    for k in range(a.shape[0]):
        s += a[k] * b[k]
    return s


@kernel()
def pcg_ell(cols, vals, b, x, rtol, maxiter):
    """Jacobi-preconditioned CG for the SPD system A x = b in ELL form (``assemble_ppe_ell``,
    diagonal first), starting from ``x`` (in place).

    Stops when ||r|| <= rtol ||b||.  Returns (iterations, relative residual); iterations ==
    maxiter with a residual above rtol means no convergence (the caller decides).
    """
    n = b.shape[0]
    bnorm = np.sqrt(dot(b, b))
    if bnorm == 0.0:
        x[:] = 0.0
        return 0, 0.0
    inv_diag = np.empty(n)
    for r in range(n):
        inv_diag[r] = 1.0 / vals[r, 0]
    r_ = np.empty(n)
    ell_product_exact(cols, vals, x, r_)
    for k in range(n):
        r_[k] = b[k] - r_[k]
    rnorm = np.sqrt(dot(r_, r_))
    if rnorm <= rtol * bnorm:
        return 0, rnorm / bnorm
    z = r_ * inv_diag
    p = z.copy()
    q = np.empty(n)
    rz = dot(r_, z)
    it = 0
    while it < maxiter:
        it += 1
        alpha = rz / ell_product_dot(cols, vals, p, q)
        for k in range(n):
            x[k] += alpha * p[k]
            r_[k] -= alpha * q[k]
        rnorm = np.sqrt(dot(r_, r_))
        if rnorm <= rtol * bnorm:
            break
        for k in range(n):
            z[k] = r_[k] * inv_diag[k]
        rz_new = dot(r_, z)
        beta = rz_new / rz
        rz = rz_new
        for k in range(n):
            p[k] = z[k] + beta * p[k]
    return it, rnorm / bnorm
