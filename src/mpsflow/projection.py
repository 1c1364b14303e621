"""The PPE's CG start projected onto the corrections of the last steps (``Scheme.ppe_projection``).

The start of step n, x0 (the pressure extrapolated in time: ``ppe.guess_rows``), misses the
solution by a correction e = A^-1 b - x0.  The corrections of successive steps are alike: they
come from the same particles passing one another, a little further on.  So the start is improved
by its Galerkin projection onto the span of the last k corrections d_1..d_k (the start of least
A-norm error in x0 + span(d)), as P. F. Fischer's projection does for successive right-hand sides
("Projection techniques for iterative solution of Ax = b with successive right-hand sides",
Comput. Methods Appl. Mech. Engrg. 163 (1998) 193-204):

    x0 <- x0 + D c,      (D^T A D) c = D^T (b - A x0).

Here A changes a little from step to step, and A D would cost k matrix products per step.  Each
correction is stored with the residual it removed, r_j = b_j - A_j x0_j = A_j d_j (to the solve's
tolerance), so r_j stands for A d_j: the Gram matrix is the symmetric part of D^T R.  The
projection then costs one matrix product (the residual of x0) and one pass over the rows with
k^2 + k products per row.  Only the start changes; CG still stops at ``ppe_rtol``, and the
paper study's numbers move below their printed digits (``docs/reliability.md``, "Determinism");
the dam break's splashing front moves more, as it does with ``ppe_rtol`` (``docs/cases.md``).

With Jacobi-CG (the 0.8 and 1 mm grids) the gain depends on the flow: in the channel the count
mostly falls, in the film it rises a little although the start's residual falls by one to two
orders of magnitude there too: Jacobi-CG's count follows the slowest modes of the error, which
the projection leaves (``bench_ppe_iterations.py --case falling_film --spacing 0.001``).

``benchmarks/bench_ppe_iterations.py`` measures the iterations it saves, and that the exact
A D would save no more; ``benchmarks/README.md`` quotes it.

The history is per particle (``dhist``, ``rhist``: one column per stored step, a ring; ``state``
= [how many are stored, the column the next one goes to]), so it follows the particles through a
re-sorting and through rows that come and go (a particle without a row stores zeros).  Columns
not yet stored are zeros, and a zero direction is left out of the projection, so the kernels
always sum over all ``dhist.shape[1]`` columns, a constant of the run.
"""
from __future__ import annotations

import numba
import numpy as np

from .jit import cached_kernel, kernel, stack_buffer
from .scheme import PROJECTION_MAX
from .sparse import ell_residual

#: A stored direction whose pivot in the unit-diagonal LDL^T of the Gram matrix falls below this
#: (the squared sine of its angle to the span of the columns before it) adds nothing and is left
#: out.
PIVOT_MIN = 1e-8


@kernel()
def solve_small(H, f):
    """c with H c = f for the small symmetric (semi-)definite H: LDL^T of its unit-diagonal
    scaling, directions with a pivot below ``PIVOT_MIN`` (or a zero diagonal) left out (c = 0
    there).  Written out, so the result is the same on every processor."""
    m = f.shape[0]
    s = np.zeros(m)
    for a in range(m):
        if H[a, a] > 0.0:
            s[a] = np.sqrt(H[a, a])
    Hs = np.zeros((m, m))
    fs = np.zeros(m)
    for a in range(m):
        if s[a] > 0.0:
            fs[a] = f[a] / s[a]
            for q in range(m):
                if s[q] > 0.0:
                    Hs[a, q] = H[a, q] / (s[a] * s[q])
    L = np.zeros((m, m))
    D = np.zeros(m)
    for j in range(m):
        if s[j] == 0.0:
            continue
        dj = Hs[j, j]
        for q in range(j):
            dj -= L[j, q] * L[j, q] * D[q]
        if not dj > PIVOT_MIN:
            continue
        D[j] = dj
        for i in range(j + 1, m):
            t = Hs[i, j]
            for q in range(j):
                t -= L[i, q] * L[j, q] * D[q]
            L[i, j] = t / dj
    y = fs.copy()
    for i in range(m):
        for q in range(i):
            y[i] -= L[i, q] * y[q]
    c = np.zeros(m)
    for i in range(m - 1, -1, -1):
        t = y[i] / D[i] if D[i] > 0.0 else 0.0
        for q in range(i + 1, m):
            t -= L[q, i] * c[q]
        c[i] = t
    for a in range(m):
        c[a] = c[a] / s[a] if s[a] > 0.0 else 0.0
    return c


def _projection_kernel(K):
    """The kernel that moves the rows' start ``x`` by its projection onto K stored corrections,
    given the start's residual ``r0``: over the particles with a PPE row it sums the Gram
    matrix G_aq = sum d_a r_q + d_q r_a (upper triangle: twice the symmetric part of D^T R)
    and f = D^T r0, solves (G / 2) c = f, and adds D c.  K is a constant of the kernel, so its
    loops unroll: about twice as fast as with K read at run time; and G and f are accumulated
    on the stack (``jit.stack_buffer``), so in registers: a call costs a third less than with
    them in heap arrays (paper case, K = 4: ``benchmarks/README.md``)."""
    KK = K * K

    def project(row, dhist, rhist, r0, x):
        G = numba.carray(stack_buffer(KK), (K, K))
        fs = numba.carray(stack_buffer(K), (K,))
        for a in range(K):
            fs[a] = 0.0
            for q in range(K):
                G[a, q] = 0.0
        for i in range(row.shape[0]):
            r = row[i]
            if r >= 0:
                ri = r0[r]
                for a in range(K):
                    da = dhist[i, a]
                    ra = rhist[i, a]
                    fs[a] += da * ri
                    for q in range(a, K):
                        G[a, q] += da * rhist[i, q] + dhist[i, q] * ra
        H = np.empty((K, K))
        for a in range(K):
            for q in range(a, K):
                H[a, q] = 0.5 * G[a, q]
                H[q, a] = H[a, q]
        f = fs.copy()  # returned: off this kernel's stack
        c = solve_small(H, f)
        for i in range(row.shape[0]):
            r = row[i]
            if r >= 0:
                s = 0.0
                for a in range(K):
                    s += c[a] * dhist[i, a]
                x[r] += s
        return H, f

    return cached_kernel(project, f"projection_project_{K}")


_PROJECT1, _PROJECT2, _PROJECT3, _PROJECT4, _PROJECT5, _PROJECT6, _PROJECT7, _PROJECT8 = (
    _projection_kernel(K) for K in range(1, PROJECTION_MAX + 1))


@kernel()
def project(row, dhist, rhist, r0, x):
    """``_projection_kernel`` for the history's column count; returns its (G / 2, f).  Chosen
    by a branch per count: a kernel picked from a table at run time would have to be a
    first-class function, which numba does not cache."""
    K = dhist.shape[1]
    if K == 1:
        return _PROJECT1(row, dhist, rhist, r0, x)
    if K == 2:
        return _PROJECT2(row, dhist, rhist, r0, x)
    if K == 3:
        return _PROJECT3(row, dhist, rhist, r0, x)
    if K == 4:
        return _PROJECT4(row, dhist, rhist, r0, x)
    if K == 5:
        return _PROJECT5(row, dhist, rhist, r0, x)
    if K == 6:
        return _PROJECT6(row, dhist, rhist, r0, x)
    if K == 7:
        return _PROJECT7(row, dhist, rhist, r0, x)
    return _PROJECT8(row, dhist, rhist, r0, x)


@kernel()
def project_start(x, cols, vals, b, row, dhist, rhist, state):
    """Move the CG start ``x`` (PPE rows; ELL matrix ``cols``, ``vals``) by its projection onto
    the stored corrections (see the module docstring), in place.  Returns (x0, r0): the start
    before the move and its residual b - A x0, which ``push_correction`` stores after the
    solve; empty when no history is kept (``dhist`` has no columns), and then ``x`` is left as
    it is."""
    K = dhist.shape[1]
    nrow = x.shape[0]
    if K == 0:
        return np.zeros(0), np.zeros(0)
    x0 = x.copy()
    r0 = np.empty(nrow)
    ell_residual(cols, vals, x, b, r0)
    if state[0] > 0:
        project(row, dhist, rhist, r0, x)
    return x0, r0


@kernel()
def push_correction(x, x0, r0, row, dhist, rhist, state):
    """Store the correction the solve made, x - x0, and the residual it removed, r0, of every
    particle (zeros for one without a row) in the history's column ``state[1]`` (the oldest
    one once all are stored; the projection takes the columns in any order)."""
    K = dhist.shape[1]
    if K == 0:
        return
    j = state[1]
    for i in range(row.shape[0]):
        r = row[i]
        if r >= 0:
            dhist[i, j] = x[r] - x0[r]
            rhist[i, j] = r0[r]
        else:
            dhist[i, j] = 0.0
            rhist[i, j] = 0.0
    state[0] = min(state[0] + 1, K)
    state[1] = (j + 1) % K


@kernel()
def forget(dhist, rhist, state):
    """Drop the stored corrections (a new dt, a rejected step): zeros, which the projection
    leaves out."""
    dhist[:] = 0.0
    rhist[:] = 0.0
    state[0] = 0
    state[1] = 0
