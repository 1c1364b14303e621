"""O(N) neighbour search: a cell-linked list periodic in x, turned into a Verlet (CSR) list.

Pairs are kept up to ``cutoff = re + skin``; operators test r < re themselves, so the list stays
valid until two particles have moved a skin relative to each other
(``displacement_bounds``).  Each row holds its neighbours in increasing index, so
the pairs an operator takes (those within re) come in the same order whenever the list was
built: every sum over the list is the same for any thread count and any rebuild schedule.
"""
from __future__ import annotations

import numpy as np
from numba import prange

from .jit import kernel
from .kernels import DUMMY


@kernel(inline="always")
def periodic_dx(dx, Lx):
    """Minimum-image x separation in a periodic box of length Lx."""
    if dx > 0.5 * Lx:
        return dx - Lx
    if dx < -0.5 * Lx:
        return dx + Lx
    return dx


def grid_shape(Lx, ymin, ymax, cutoff):
    """Cells of size >= cutoff: ncx along the periodic x (>= 3 so the 3 x-neighbours differ)."""
    ncx = int(np.floor(Lx / cutoff))
    if ncx < 3:
        raise ValueError(
            f"periodic_length={Lx!r} must be at least 3 search cells (3 x {cutoff:.3g} m) long"
        )
    ncy = max(int(np.ceil((ymax - ymin) / cutoff)), 1)
    return ncx, ncy


@kernel()
def cell_index(x, y, Lx, ymin, ncx, ncy, cell_h):
    """Linear cell index (iy * ncx + ix) of each particle; x is assumed wrapped into [0, Lx)."""
    n = x.shape[0]
    cx = Lx / ncx
    out = np.empty(n, dtype=np.int64)
    for i in range(n):
        ix = int(x[i] / cx)
        if ix >= ncx:
            ix = ncx - 1
        elif ix < 0:
            ix = 0
        iy = int((y[i] - ymin) / cell_h)
        if iy >= ncy:
            iy = ncy - 1
        elif iy < 0:
            iy = 0
        out[i] = iy * ncx + ix
    return out


@kernel()
def cell_list(cells, ncell):
    """Counting sort: particles of cell c are order[start[c]:start[c+1]] (stable, O(N))."""
    n = cells.shape[0]
    start = np.zeros(ncell + 1, dtype=np.int64)
    for i in range(n):
        start[cells[i] + 1] += 1
    for c in range(ncell):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    order = np.empty(n, dtype=np.int64)
    for i in range(n):
        c = cells[i]
        order[fill[c]] = i
        fill[c] += 1
    return start, order


@kernel(parallel=True)
def _verlet(x, y, kind, cells, start, order, ncx, ncy, Lx, cutoff):
    """One distance pass into fixed-capacity rows (capacity: the particles of the 3 x 3 cells
    around the fullest cell), then compaction into CSR, each row in increasing index (see the
    docstring of the module)."""
    n = x.shape[0]
    c2 = cutoff * cutoff
    ncell = start.shape[0] - 1
    cmax = 0
    for c in range(ncell):
        if start[c + 1] - start[c] > cmax:
            cmax = start[c + 1] - start[c]
    cap = max(9 * cmax, 1)
    tmp = np.empty(n * cap, dtype=np.int32)
    counts = np.zeros(n + 1, dtype=np.int64)
    for i in prange(n):
        if kind[i] == DUMMY:
            continue  # dummy particles only complete the sums of others (§2.2.1)
        ci = cells[i]
        ix, iy = ci % ncx, ci // ncx
        xi = x[i]
        yi = y[i]
        iu = np.uint64(i)  # compared with the unsigned j below: both unsigned, no float compare
        p = i * cap
        for dyc in range(-1, 2):
            jy = iy + dyc
            if jy < 0 or jy >= ncy:
                continue
            for dxc in range(-1, 2):
                jx = (ix + dxc) % ncx
                c = jy * ncx + jx
                for k in range(start[c], start[c + 1]):
                    # every candidate goes to the next free slot, which only a neighbour keeps
                    # (p advances): no branch to mispredict, about 6 in 10 candidates being
                    # rejected in no order the processor can predict
                    j = np.uint64(order[k])
                    dx = periodic_dx(x[j] - xi, Lx)
                    dy = y[j] - yi
                    tmp[p] = j
                    p += (dx * dx + dy * dy < c2) & (j != iu)
        counts[i + 1] = p - i * cap
    for i in range(n):
        counts[i + 1] += counts[i]
    nbr = np.empty(counts[n], dtype=np.int32)
    for i in prange(n):
        # compaction with an insertion sort into increasing index: the cells are visited in
        # memory order, so a row comes nearly sorted (out of order only across the periodic
        # seam and for particles that changed cell since the last sort by cell)
        a = counts[i]
        q = i * cap
        for p in range(a, counts[i + 1]):
            jv = tmp[q]
            q += 1
            t = p
            while t > a and nbr[t - 1] > jv:
                nbr[t] = nbr[t - 1]
                t -= 1
            nbr[t] = jv
    return counts, nbr


def neighbour_list(x, y, kind, Lx, ymin, ymax, cutoff):
    """CSR neighbour list ``(start, nbr)``: neighbours of i are ``nbr[start[i]:start[i+1]]``.

    Includes every particle j != i with minimum-image distance < cutoff, in increasing j (dummy
    rows are empty).
    Also returns the cell order, used to sort particles so neighbour loops stay in cache.
    """
    ncx, ncy = grid_shape(Lx, ymin, ymax, cutoff)
    cells = cell_index(x, y, Lx, ymin, ncx, ncy, cutoff)
    start, order = cell_list(cells, ncx * ncy)
    counts, nbr = _verlet(x, y, kind, cells, start, order, ncx, ncy, Lx, cutoff)
    return counts, nbr, order


@kernel()
def displacement_bounds(x, y, xref, yref, xsort, ysort, Lx):
    """(b, m) for the neighbour list's upkeep (minimum image in x throughout).

    b bounds the change of every pair separation since the list was built at (xref, yref):
    |d_i - d_j| <= 2 b for the displacements d = r - r_ref of any two particles.  With any
    common vector c, |d_i - d_j| <= |d_i - c| + |d_j - c|; b is the smaller of max |d| (c = 0)
    and the half-diagonal of the displacements' bounding box (c its centre), so a flow that
    carries all particles along (a shear layer over a wall, a film) counts only half the
    spread of its displacements, not the fastest particle's path.  m = max |r - r_sort|: how
    far any particle has moved since the particles were last sorted into cell order.
    """
    d0 = 0.0
    m = 0.0
    xlo = np.inf
    xhi = -np.inf
    ylo = np.inf
    yhi = -np.inf
    for i in range(x.shape[0]):
        dx = periodic_dx(x[i] - xref[i], Lx)
        dy = y[i] - yref[i]
        d0 = max(d0, dx * dx + dy * dy)
        xlo = min(xlo, dx)
        xhi = max(xhi, dx)
        ylo = min(ylo, dy)
        yhi = max(yhi, dy)
        sx = periodic_dx(x[i] - xsort[i], Lx)
        sy = y[i] - ysort[i]
        m = max(m, sx * sx + sy * sy)
    wx = 0.5 * (xhi - xlo)
    wy = 0.5 * (yhi - ylo)
    return min(np.sqrt(d0), np.sqrt(wx * wx + wy * wy)), np.sqrt(m)
