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
from the previous pressure.  The solver kernels are serial (same result on any number of threads;
at these sizes a parallel launch costs more than it saves), and ``linsolve.py`` adds an algebraic
multigrid preconditioner.
"""
from __future__ import annotations

import numpy as np
from numba import prange

from .jit import kernel, madd_pair
from .kernels import DUMMY, FLUID
from .neighbours import periodic_dx
from .operators import WALLV_ZERO, wall_image_heights

#: Gathered indices (a neighbour's column, ``x[cols[k]]``) are cast to unsigned in the hot
#: loops: numba wraps a signed index around (x[-1] is the last element), which costs three
#: instructions per gathered element, and the compiler cannot prove a loaded index is >= 0.
#: Indices here are never negative, so the cast changes no result: the viscous sub-steps ran
#: 11.5 -> 9.0 ns per row of 16 in a microbenchmark (``benchmarks/README.md``).
_ONE = np.uint64(1)
_TWO = np.uint64(2)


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


@kernel()
def assemble_ppe(pstart, pend, pj, w, kind, row, nrow, coef, diag_extra):
    """CSR arrays (indptr, indices, data) of the PPE matrix; the diagonal is stored first
    (``ell_to_csr`` of ``assemble_ppe_ell``: tests, AMG setups)."""
    return ell_to_csr(*assemble_ppe_ell(pstart, pend, pj, w, kind, row, nrow, coef, diag_extra))


@kernel(parallel=True)
def assemble_ppe_ell(pstart, pend, pj, w, kind, row, nrow, coef, diag_extra):
    """The PPE matrix in ELL form: (cols, vals, counts), row ri (particle i) = the diagonal
    diag_extra + sum coef w_ij over non-dummy neighbours, then -coef w_ij per neighbour that is
    an unknown, in pair order; rows of the width of the longest, padding pointing at the row
    itself with value 0; ``counts`` the entries of each row.

    The rows are written in one pass into arrays as wide as a row could be (1 + its pairs).
    That is the width of the longest row whenever a row with the most pairs has only unknowns
    for neighbours (41 of 48 checks of the 0.2 and 1 mm runs at 15 deg); otherwise the arrays
    are copied narrower.  A pass that counted the entries first cost 15 of the 53 ns per
    particle of the assembly (the paper case)."""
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
    narrow_cols, narrow_vals = _pack_ell(cols.reshape(-1), vals.reshape(-1), first, counts)
    return narrow_cols, narrow_vals, counts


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


@kernel(inline="always")
def _wall_diag(wk, yi, yj, plane, normal, wall_mode, l0):
    """A wall/dummy neighbour's part of diag: 0 for 'zero' (u_j = 0), else the mirrored image
    u_j = -(h_j/h_i) u_i (``operators._wall_value``) folded in."""
    if wall_mode == WALLV_ZERO:
        return 0.0
    hj, hi = wall_image_heights(yi, yj, plane, normal, l0)
    return wk * hj / hi


@kernel()
def _fluid_rows(kind):
    n = kind.shape[0]
    row = np.full(n, -1, dtype=np.int64)
    m = 0
    for i in range(n):
        if kind[i] == FLUID:
            row[i] = m
            m += 1
    fidx = np.empty(m, dtype=np.int64)
    for i in range(n):
        if row[i] >= 0:
            fidx[row[i]] = i
    return row, fidx


@kernel(parallel=True)
def viscous_operator(pstart, pend, pj, c, scale, y, kind, plane, normal, wall_mode, l0):
    """The velocity Laplacian at fluid particles as a sparse operator on the fluid velocities,

        <lap u>_r = sum_k a[k] u[indices[k]] - diag[r] u[r]     (rows and columns: fluid rows),

    with a = scale * c_ij (the pair weights of ``operators.laplacian_weights`` with scale 1: Eq. 6,
    the higher-order or the least-squares Laplacian) over fluid neighbours, and the wall and dummy
    neighbours folded into ``diag`` ('zero': u = 0; 'mirror': u_j = -(h_j/h_i) u_i).
    Returns (fidx, indptr, indices, a, diag); ``fidx[r]`` is the particle of row r.  Built once
    per step and reused by every viscous sub-step (positions do not move between them).
    ``viscous_operator_eq6`` builds the Eq. 6 operator straight from the Verlet list.
    """
    row, fidx = _fluid_rows(kind)
    m = fidx.shape[0]
    rowlen = np.zeros(m + 1, dtype=np.int64)
    for rr in prange(m):
        i = fidx[rr]
        cnt = 0
        for k in range(pstart[i], pend[i]):
            if row[np.uint64(pj[k])] >= 0:
                cnt += 1
        rowlen[rr + 1] = cnt
    for rr in range(m):
        rowlen[rr + 1] += rowlen[rr]
    indices = np.empty(rowlen[m], dtype=np.int32)
    a = np.empty(rowlen[m], dtype=np.float64)
    diag = np.empty(m, dtype=np.float64)
    for rr in prange(m):
        i = fidx[rr]
        q = rowlen[rr]
        d = 0.0
        for k in range(pstart[i], pend[i]):
            j = np.uint64(pj[k])
            wk = scale * c[k]
            d += wk
            if kind[j] == FLUID:
                indices[q] = row[j]
                a[q] = wk
                q += 1
            else:
                d += _wall_diag(wk, y[i], y[j], plane[j], normal[j], wall_mode, l0)
        diag[rr] = d
    return fidx, rowlen, indices, a, diag


@kernel()
def longest_row(start):
    """Entries of the longest row of the CSR neighbour list with row starts ``start``."""
    longest = 0
    for i in range(start.shape[0] - 1):
        if start[i + 1] - start[i] > longest:
            longest = start[i + 1] - start[i]
    return longest


@kernel(inline="always", error_model="numpy")
def _eq6_row(i, x, y, kind, start, nbr, re, re2, Lx, scale, plane, normal, wall_mode, l0, row,
             cols, vals, b):
    """Fluid particle i's row of the Eq. 6 operator from the Verlet list: its fluid neighbours
    r < re (row index, weight) into ``cols`` / ``vals`` from ``b`` on, in list order; returns
    (their number, diag)."""
    xi = x[i]
    yi = y[i]
    q = 0
    d = 0.0
    for k in range(start[i], start[i + 1]):
        j = np.uint64(nbr[k])
        ddx = periodic_dx(x[j] - xi, Lx)
        ddy = y[j] - yi
        d2 = ddx * ddx + ddy * ddy
        if d2 < re2:
            wk = scale * (re / np.sqrt(d2) - 1.0)
            d += wk
            if kind[j] == FLUID:
                cols[b + q] = row[j]
                vals[b + q] = wk
                q += 1
            else:
                d += _wall_diag(wk, yi, y[j], plane[j], normal[j], wall_mode, l0)
    return q, d


@kernel(parallel=True, error_model="numpy")
def _eq6_rows(x, y, kind, start, nbr, re, Lx, scale, plane, normal, wall_mode, l0):
    """The pass shared by ``viscous_operator_eq6`` and ``viscous_groups_eq6``: each fluid row's
    pairs r < re from the Verlet list, in a row of fixed capacity ``cap`` (tcol, tval, count),
    and diag.  ``error_model="numpy"`` as in ``operators.pair_geometry`` (13 % of this pass)."""
    row, fidx = _fluid_rows(kind)
    m = fidx.shape[0]
    re2 = re * re
    cap = max(longest_row(start), 1)
    tcol = np.empty(m * cap, dtype=np.int32)
    tval = np.empty(m * cap, dtype=np.float64)
    cnt = np.zeros(m, dtype=np.int64)
    diag = np.empty(m, dtype=np.float64)
    for rr in prange(m):
        cnt[rr], diag[rr] = _eq6_row(fidx[rr], x, y, kind, start, nbr, re, re2, Lx, scale,
                                     plane, normal, wall_mode, l0, row, tcol, tval, rr * cap)
    return fidx, tcol, tval, cnt, cap, diag


@kernel()
def viscous_operator_eq6(x, y, kind, start, nbr, re, Lx, scale, plane, normal, wall_mode, l0):
    """``viscous_operator`` for Eq. 6 (a = scale * w(r_ij), scale = 2d / (n0 lambda)) straight
    from the Verlet list (``start``, ``nbr``: pairs up to re + skin): one pass keeps each fluid
    row's pairs r < re in a row of fixed capacity, then the rows are packed, so no pair arrays
    are built.  Same pairs in the same order as ``operators.active_pairs``, so the same sums to
    the last bit."""
    fidx, tcol, tval, cnt, cap, diag = _eq6_rows(x, y, kind, start, nbr, re, Lx, scale, plane,
                                                 normal, wall_mode, l0)
    m = fidx.shape[0]
    rowlen = np.zeros(m + 1, dtype=np.int64)
    for rr in range(m):
        rowlen[rr + 1] = rowlen[rr] + cnt[rr]
    indices = np.empty(rowlen[m], dtype=np.int32)
    a = np.empty(rowlen[m], dtype=np.float64)
    for rr in range(m):
        q = rr * cap
        for p in range(rowlen[rr], rowlen[rr + 1]):
            indices[p] = tcol[q]
            a[p] = tval[q]
            q += 1
    return fidx, rowlen, indices, a, diag


@kernel()
def viscous_groups_eq6(x, y, kind, start, nbr, re, Lx, scale, plane, normal, wall_mode, l0):
    """``viscous_operator_eq6`` as ``width_groups`` of its rows, for the explicit sub-steps:
    (fidx, groups, diag) (no CSR in between)."""
    fidx, tcol, tval, cnt, cap, diag = _eq6_rows(x, y, kind, start, nbr, re, Lx, scale, plane,
                                                 normal, wall_mode, l0)
    first = np.arange(fidx.shape[0]) * cap
    return fidx, width_groups(tcol, tval, first, cnt), diag


def viscous_group_buffers(m, cap):
    """Buffers in which ``viscous_groups_eq6_kept`` keeps the width groups of ``m`` fluid rows of
    at most ``cap`` entries from one step to the next: ``(slots, meta, cols, vals)``.

    ``slots``: the place (entry offset) of each row in the groups held, its width there (-1:
    none), and the row at each place, m each.  ``meta``: row_start, width and entry_start of
    the groups, ``cap + 2`` places each, then the number of groups (-1: none held) and which
    third of ``cols`` / ``vals`` holds their entries: the first two thirds take turns, and the
    last holds a place of ``cap`` entries for each row that changed width.  Each group's
    entries are followed by ``cap`` free places (see ``_eq6_rows_kept``)."""
    slots = np.zeros(3 * m, dtype=np.int64)
    slots[m:2 * m] = -1
    meta = np.zeros(3 * (cap + 2) + 2, dtype=np.int64)
    meta[-2] = -1
    third = m * cap + (cap + 2) * cap
    return (slots, meta, np.empty(3 * third, dtype=np.int32),
            np.empty(3 * third, dtype=np.float64))


@kernel(error_model="numpy")
def _eq6_rows_kept(x, y, kind, start, nbr, re, Lx, scale, plane, normal, wall_mode, l0, slots,
                   meta, cols, vals):
    """``_eq6_rows`` (its entries, their order, diag), each row written straight into its place
    in the groups held.  A row is written there whether or not it has as many entries as it
    had: one with more runs on into the places of the later rows of its group (rows are placed
    in increasing order, so those are written afterwards) or into the free places after the
    group; one whose count changed is then copied to its own place in the last third.  That
    order is what makes this serial.  Returns (fidx, count, diag, rows that changed width)."""
    row, fidx = _fluid_rows(kind)
    m = fidx.shape[0]
    G = (meta.shape[0] - 2) // 3
    cap = G - 2
    if longest_row(start) > cap or slots.shape[0] != 3 * m:
        raise ValueError("viscous_group_buffers made for fewer entries or other fluid rows")
    third = cols.shape[0] // 3
    held = meta[-1] * third
    spare = 2 * third
    re2 = re * re
    cnt = np.zeros(m, dtype=np.int64)
    diag = np.empty(m, dtype=np.float64)
    changed = 0
    for rr in range(m):
        w = slots[m + rr]
        b = held + slots[rr] if w >= 0 else spare + rr * cap
        q, diag[rr] = _eq6_row(fidx[rr], x, y, kind, start, nbr, re, re2, Lx, scale, plane,
                               normal, wall_mode, l0, row, cols, vals, b)
        if q != w:
            changed += 1
            if w >= 0:  # to its own place, before a later row of the group overwrites it
                a = spare + rr * cap
                for t in range(q):
                    cols[a + t] = cols[b + t]
                    vals[a + t] = vals[b + t]
        cnt[rr] = q
    return fidx, cnt, diag, changed


@kernel()
def _group_layout(count, slack):
    """The layout of ``width_groups`` for rows of ``count`` entries, each group's entries
    followed by ``slack`` free places: (groups, width, row_start, entry_start, group of each
    width)."""
    wmax = 0
    for i in range(count.shape[0]):
        if count[i] > wmax:
            wmax = count[i]
    rows_of = np.zeros(wmax + 1, dtype=np.int64)
    for i in range(count.shape[0]):
        rows_of[count[i]] += 1
    ng = 0
    for w in range(wmax + 1):
        if rows_of[w] > 0:
            ng += 1
    width = np.empty(ng, dtype=np.int64)
    row_start = np.zeros(ng + 1, dtype=np.int64)
    entry_start = np.zeros(ng + 1, dtype=np.int64)
    group_of = np.full(wmax + 1, -1, dtype=np.int64)
    g = 0
    for w in range(wmax + 1):
        if rows_of[w] > 0:
            width[g] = w
            group_of[w] = g
            row_start[g + 1] = row_start[g] + rows_of[w]
            entry_start[g + 1] = entry_start[g] + rows_of[w] * w + slack
            g += 1
    return ng, width, row_start, entry_start, group_of


@kernel()
def _regroup(cnt, slots, meta, cols, vals):
    """The rows grouped anew by their entry counts ``cnt``, in the layout of ``width_groups``
    (plus the free places after each group), into the other of the first two thirds of
    ``cols`` / ``vals``: each row's entries from its place in the groups held if it kept its
    width, else from its own place in the last third (``_eq6_rows_kept``)."""
    m = cnt.shape[0]
    G = (meta.shape[0] - 2) // 3
    cap = G - 2
    third = cols.shape[0] // 3
    src = meta[-1] * third
    dst = (1 - meta[-1]) * third
    g, width, row_start, entry_start, group_of = _group_layout(cnt, cap)
    # element by element: a slice assignment compiles numba's shape-mismatch error message
    # (2.4 s of a cold cache's ~46 s here, for copies whose shapes always agree)
    for k in range(g + 1):
        meta[k] = row_start[k]
        meta[2 * G + k] = entry_start[k]
    for k in range(g):
        meta[G + k] = width[k]
    fill = row_start[:g].copy()
    for r in range(m):
        c = cnt[r]
        k = group_of[c]
        t = fill[k]
        fill[k] += 1
        slots[2 * m + t] = r
        e = dst + meta[2 * G + k] + (t - meta[k]) * c
        a = src + slots[r] if slots[m + r] == c else 2 * third + r * cap
        for q in range(c):
            cols[e + q] = cols[a + q]
            vals[e + q] = vals[a + q]
        slots[r] = e - dst
        slots[m + r] = c
    meta[-2] = g
    meta[-1] = 1 - meta[-1]


@kernel()
def viscous_groups_eq6_kept(x, y, kind, start, nbr, re, Lx, scale, plane, normal, wall_mode, l0,
                            slots, meta, cols, vals):
    """``viscous_groups_eq6`` with the groups kept from one call to the next in
    ``viscous_group_buffers``: the rows' entry counts stay the same from step to step far more
    often than not (the counts of some rows change in 6-38 % of the steps of the 0.2 mm runs),
    and while they do, each row is written straight into its place and the grouping copy of
    ``width_groups`` (a quarter of the cost) is skipped.  Returns (fidx, groups, diag) as
    ``viscous_groups_eq6``: the same rows in the same groups with the same entries (the layout
    follows from the counts alone), each group's entries followed by free places that the
    sub-steps do not read."""
    m = slots.shape[0] // 3
    G = (meta.shape[0] - 2) // 3
    fidx, cnt, diag, changed = _eq6_rows_kept(x, y, kind, start, nbr, re, Lx, scale, plane,
                                              normal, wall_mode, l0, slots, meta, cols, vals)
    if changed > 0 or meta[-2] < 0:
        _regroup(cnt, slots, meta, cols, vals)
    ng = meta[-2]
    b = meta[-1] * (cols.shape[0] // 3)
    e = meta[2 * G + ng]
    groups = (slots[2 * m:3 * m], meta[0:ng + 1], meta[G:G + ng], cols[b:b + e], vals[b:b + e],
              meta[2 * G:2 * G + ng + 1])
    return fidx, groups, diag


@kernel()
def csr_to_ell(indptr, indices, data):
    """ELL (padded rows) copy of a diagonal-first CSR matrix: ``(cols, vals)``, both (n, W) with W
    the longest row; padding points at the row itself with a zero value.  Fixed-width rows need
    no row pointers and let the compiler unroll the row sums."""
    return _pack_ell(indices, data, indptr[:-1], indptr[1:] - indptr[:-1])


@kernel()
def _pack_ell(col_src, val_src, first, count):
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
def monotone_substeps(dt, nu, indptr, a, diag):
    """Fewest forward-Euler sub-steps of dt for which every sub-step is a convex combination of
    neighbour velocities (1 - dts nu diag_r >= 0 in every row): the discrete maximum principle,
    which also bounds the sub-step below the stability limit 2 / (nu lambda_max).  Where some
    off-diagonal weights a are negative (the least-squares Laplacian on a disordered
    neighbourhood) and sum |a| > diag, the Gershgorin bound dts nu (diag_r + sum |a|) <= 2
    decides instead."""
    need = 0.0
    for r in range(diag.shape[0]):
        off = 0.0
        for k in range(indptr[r], indptr[r + 1]):
            off += abs(a[k])
        d = max(diag[r], 0.5 * (diag[r] + off))
        if d > need:
            need = d
    return max(1, int(np.ceil(dt * nu * need * (1.0 - 1e-12))))


@kernel()
def width_groups(col_src, val_src, first, count):
    """The rows of a sparse operator grouped by their number of entries, for the explicit
    sub-steps: ``(rows, row_start, width, cols, vals, entry_start)``.  Group g holds the rows
    ``rows[row_start[g]:row_start[g + 1]]`` (in increasing order), each of exactly ``width[g]``
    entries, stored one row after the other in ``cols`` / ``vals`` from ``entry_start[g]`` on;
    row i's entries are the ``count[i]`` from ``first[i]`` on, in their order.  Unlike the
    padded ELL form (``_pack_ell``) no row carries padding: in the paper's runs rows hold 9-16
    fluid neighbours, 13.8 on average against the 16 of the longest."""
    n = count.shape[0]
    ng, width, row_start, entry_start, slot = _group_layout(count, 0)
    rows = np.empty(n, dtype=np.int64)
    cols = np.empty(entry_start[ng], dtype=np.int32)
    vals = np.empty(entry_start[ng], dtype=np.float64)
    fill = row_start[:ng].copy()
    for i in range(n):
        g = slot[count[i]]
        t = fill[g]
        fill[g] += 1
        rows[t] = i
        e = entry_start[g] + (t - row_start[g]) * width[g]
        k0 = first[i]
        for k in range(count[i]):
            cols[e + k] = col_src[k0 + k]
            vals[e + k] = val_src[k0 + k]
    return rows, row_start, width, cols, vals, entry_start


@kernel()
def explicit_viscous_substeps_grouped(groups, diag, uf, vf, nu, dts, nsub, fx, fy):
    """nsub explicit Euler sub-steps of du/dt = nu <lap u> + F (both components, in place) with
    the operator as ``width_groups`` of its rows and its diag.  Each group runs the kernel
    compiled for its width (``SUBSTEP_WIDTHS``; the row loop fully unrolled, some 15 % faster
    than a loop of run-time length), other widths the generic one; the sums are those of the
    CSR operator, term by term in the same order."""
    fidx = np.arange(diag.shape[0])
    explicit_viscous_substeps_at(groups, diag, uf, vf, fidx, nu, dts, nsub, fx, fy)


@kernel()
def explicit_viscous_substeps_at(groups, diag, u, v, fidx, nu, dts, nsub, fx, fy):
    """``explicit_viscous_substeps_grouped`` on the particles ``fidx`` of u, v (row r is
    particle fidx[r]), read into the sub-steps' interleaved state and written back in place."""
    rows, row_start, width, cols, vals, entry_start = groups
    m = diag.shape[0]
    cur = np.empty(2 * m)
    nxt = np.empty(2 * m)
    for r in range(m):
        cur[2 * r] = u[fidx[r]]
        cur[2 * r + 1] = v[fidx[r]]
    for _ in range(nsub):
        for g in range(width.shape[0]):
            _viscous_substep(cols[entry_start[g]:entry_start[g + 1]],
                             vals[entry_start[g]:entry_start[g + 1]],
                             rows[row_start[g]:row_start[g + 1]], diag, cur, nxt, nu, dts, fx,
                             fy, width[g])
        cur, nxt = nxt, cur
    for r in range(m):
        u[fidx[r]] = cur[2 * r]
        v[fidx[r]] = cur[2 * r + 1]


@kernel()
def explicit_viscous_substeps(cols, vals, diag, uf, vf, nu, dts, nsub, fx, fy):
    """``explicit_viscous_substeps_grouped`` with the operator in padded ELL form (cols, vals:
    ``csr_to_ell`` of ``viscous_operator``'s arrays): every row at the full width, the padding
    adding zeros."""
    m, w = cols.shape
    first = np.arange(m) * w
    count = np.full(m, w, dtype=np.int64)
    groups = width_groups(cols.reshape(-1), vals.reshape(-1), first, count)
    explicit_viscous_substeps_grouped(groups, diag, uf, vf, nu, dts, nsub, fx, fy)


def cached_kernel(py_func, name, **flags):
    """``jit.kernel`` of a factory-made function, renamed ``name`` first.

    numba names a kernel's cache index file by qualname and line, so kernels made by one
    factory would share an index.  That is unsafe: two processes compiling on a cold cache
    (``snakemake -j2``) can each give a different kernel the same entry number, and the index
    then maps a kernel to another's machine code (a segfault in CI: the viscous sub-steps of
    one row width running another width's code).  A name of its own gives each kernel an index
    of its own (``tests/test_pressure.py::test_every_cached_kernel_has_a_cache_index_of_its_own``).
    """
    return kernel(name=name, **flags)(py_func)


def _make_viscous_substep(width):
    """One forward-Euler sub-step of the rows ``rows`` (``width`` entries each, stored one row
    after the other in ``cols`` / ``vals``: a group of ``width_groups``), the two velocity
    components interleaved in ``cur`` so each neighbour's pair is one load (``jit.madd_pair``:
    the sub-steps 15-18 % faster than the scalar form, same sums).  ``width`` None: the
    row width is the last argument (generic kernel); an int: a compile-time constant (the
    factory's closure), which lets the compiler unroll the row.  Each width's kernel has a
    name, so a cache index, of its own (``cached_kernel``)."""
    fixed = width

    def substep(cols, vals, rows, diag, cur, nxt, nu, dts, fx, fy, width_arg):
        w = width_arg if fixed is None else fixed
        for t in range(rows.shape[0]):
            r = np.uint64(rows[t])
            su = 0.0
            sv = 0.0
            b = t * w
            for k in range(w):
                su, sv = madd_pair(su, sv, vals[b + k], cur, _TWO * np.uint64(cols[b + k]))
            iu = _TWO * r
            ui = cur[iu]
            vi = cur[iu + _ONE]
            nxt[iu] = ui + dts * (nu * (su - diag[r] * ui) + fx)
            nxt[iu + _ONE] = vi + dts * (nu * (sv - diag[r] * vi) + fy)

    return cached_kernel(substep, "viscous_substep_generic" if width is None
                         else f"viscous_substep_width{width}")


#: Row widths of the viscous operator with a kernel of their own: 2D, re = 2.1 l0 gives 12
#: lattice neighbours and rows of 9-16 in the paper's runs (fewer at a free surface); other
#: widths use the generic kernel.
SUBSTEP_WIDTHS = (8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20)
_sub_generic = _make_viscous_substep(None)
(_sub8, _sub9, _sub10, _sub11, _sub12, _sub13, _sub14, _sub15, _sub16, _sub17, _sub18, _sub19,
 _sub20) = (_make_viscous_substep(w) for w in SUBSTEP_WIDTHS)


@kernel()
def _viscous_substep(cols, vals, rows, diag, cur, nxt, nu, dts, fx, fy, width):
    """The sub-step kernel for this row width (``SUBSTEP_WIDTHS``) or the generic one."""
    a = (cols, vals, rows, diag, cur, nxt, nu, dts, fx, fy, width)
    if width == 12:
        _sub12(*a)
    elif width == 16:
        _sub16(*a)
    elif width == 14:
        _sub14(*a)
    elif width == 15:
        _sub15(*a)
    elif width == 13:
        _sub13(*a)
    elif width == 11:
        _sub11(*a)
    elif width == 10:
        _sub10(*a)
    elif width == 9:
        _sub9(*a)
    elif width == 8:
        _sub8(*a)
    elif width == 17:
        _sub17(*a)
    elif width == 18:
        _sub18(*a)
    elif width == 19:
        _sub19(*a)
    elif width == 20:
        _sub20(*a)
    else:
        _sub_generic(*a)


@kernel()
def implicit_viscous_matrix(indptr, indices, a, diag, s):
    """CSR (diagonal first) of I - s <lap>, s = nu dt: symmetric positive definite."""
    m = diag.shape[0]
    ip = np.empty(m + 1, dtype=np.int64)
    ip[0] = 0
    for r in range(m):
        ip[r + 1] = ip[r] + 1 + indptr[r + 1] - indptr[r]
    ind = np.empty(ip[m], dtype=np.int32)
    dat = np.empty(ip[m], dtype=np.float64)
    for r in range(m):
        p = ip[r]
        ind[p] = r
        dat[p] = 1.0 + s * diag[r]
        for k in range(indptr[r], indptr[r + 1]):
            p += 1
            ind[p] = indices[k]
            dat[p] = -s * a[k]
    return ip, ind, dat


@kernel()
def _spmv(indptr, indices, data, xv, out):
    for r in range(indptr.shape[0] - 1):
        s = 0.0
        for k in range(indptr[r], indptr[r + 1]):
            s += data[k] * xv[np.uint64(indices[k])]
        out[r] = s


@kernel()
def _spmv_ell(cols, vals, xv, out):
    """out = A xv on ELL rows, each row summed in its stored order (the CSR order, then the
    padding's zeros): the CSR product to the last bit, some 30 % faster (no row pointers)."""
    n, width = cols.shape
    for r in range(n):
        s = 0.0
        for k in range(width):
            s += vals[r, k] * xv[np.uint64(cols[r, k])]
        out[r] = s


@kernel()
def _dot(a, b):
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
    bnorm = np.sqrt(_dot(b, b))
    if bnorm == 0.0:
        x[:] = 0.0
        return 0, 0.0
    inv_diag = np.empty(n)
    for r in range(n):
        inv_diag[r] = 1.0 / vals[r, 0]
    r_ = np.empty(n)
    _spmv_ell(cols, vals, x, r_)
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
        _spmv_ell(cols, vals, p, q)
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


#: ``Scheme.ppe_initial_guess`` -> the degree of the extrapolation in time
GUESS_ORDER = {"previous": 0, "linear": 1, "quadratic": 2}


@kernel()
def guess_rows(p, h1, h2, order, row, nrow):
    """The CG start of each PPE row: the pressure extrapolated in time from the last steps,
    then the history shifted (h2 <- h1 <- p, in place).

    ``p`` is P^n, ``h1`` and ``h2`` P^{n-1} and P^{n-2} at the same dt; ``order`` 0 starts from
    P^n, 1 from 2 P^n - P^{n-1}, 2 from 3 P^n - 3 P^{n-1} + P^{n-2} (the polynomial through the
    last order + 1 steps).  Only the start changes: the solve still stops at the same relative
    residual.  The pressure field moves smoothly from step to step (a particle moves some 1e-3
    l0 per step here), so the extrapolation is close: measured over 4000 steps of the 0.2 mm
    channel at 2 deg, AMG-CG iterations per step 7.0 -> 4.1 (linear) -> 2.9 (quadratic)."""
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


@kernel()
def clip_now(mode, surface):
    """Whether this step clips negative pressures: mode 1 'always', 0 'never', 2 'free_surface'
    (only if some particle is on the free surface, the P = 0 reference)."""
    if mode == 1:
        return True
    if mode == 2:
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
