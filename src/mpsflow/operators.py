"""MPS differential operators (paper §2.1, Eqs. 4-7) on a list of interacting pairs.

``active_pairs`` turns the Verlet list into the pairs that interact (r < re) with their geometry
(dx, dy, r, w), computed once per stage; every operator is then one streaming pass over them.
Each particle's pairs are summed in list order and each particle writes only its own slots, so
results do not depend on the number of threads.  ``kind`` selects who takes part: dummy
particles complete the particle number density and the viscous term; they carry no pressure.
"""
from __future__ import annotations

import numpy as np
from numba import prange

from .jit import kernel
from .kernels import DUMMY, FLUID, weight_hl
from .neighbours import periodic_dx
from .scheme import GRADIENTS, LAPLACIANS

#: ``Scheme.laplacian`` and ``Scheme.gradient`` as the kernels see them (``scheme.CODES``)
LAP_ORIGINAL, LAP_HL, LAP_LS = (LAPLACIANS[k] for k in ("original", "khayyer_gotoh",
                                                        "least_squares"))
GRAD_PMIN, GRAD_PAPER, GRAD_CORRECTED = (GRADIENTS[k] for k in ("pmin", "paper", "corrected"))
@kernel()
def active_pairs(x, y, kind, start, nbr, re, Lx):
    """Pairs (i, j) of the Verlet list with r < re, for i not a dummy particle, in one pass.

    Returns (pstart, pend, pj, dx, dy, r, w, f): the pairs of i are pstart[i]:pend[i] (the Verlet
    rows, partly filled); dx, dy is r_j - r_i (minimum image in x), r its length, w the kernel of
    Eq. 3 and f = w / r^2 (the gradient and divergence weight).
    """
    n = x.shape[0]
    return pair_geometry(x, y, kind, start, nbr, re, Lx, True, np.empty(n), np.empty(n))


@kernel(parallel=True, error_model="numpy")
def pair_geometry(x, y, kind, start, nbr, re, Lx, with_r, pnd, count):
    """``active_pairs``, with r only if ``with_r`` (else an empty array), and the particle
    number density and neighbour count of each particle into ``pnd``, ``count``
    (``particle_number_density`` of the pairs, to the last bit: the same sums in the same
    order, without a pass of their own).  The paper's scheme needs no r after the pass (only
    the collision model and the higher-order Laplacian do), and not writing it saves 8 bytes
    per Verlet slot of memory traffic in every step.  ``error_model="numpy"``: no
    zero-division check before each of the two divisions (7 % of the pass).  Two coincident
    particles then give w = inf, and the step's health check names the step and the particle
    (``tests/test_solver.py::test_two_coincident_particles_stop_the_run_with_the_step_and_the_particle``)."""
    n = x.shape[0]
    re2 = re * re
    m = nbr.shape[0]
    pj = np.empty(m, dtype=np.int32)
    dx = np.empty(m)
    dy = np.empty(m)
    r = np.empty(m if with_r else 0)
    w = np.empty(m)
    f = np.empty(m)
    pend = np.empty(n, dtype=np.int64)
    for i in prange(n):
        p = start[i]
        sw = 0.0
        if kind[i] != DUMMY:
            xi = x[i]
            yi = y[i]
            for k in range(start[i], start[i + 1]):
                # unsigned: numba adds no negative-index wraparound to each gather (sparse.py)
                j = np.uint64(nbr[k])
                ddx = periodic_dx(x[j] - xi, Lx)
                ddy = y[j] - yi
                d2 = ddx * ddx + ddy * ddy
                if d2 < re2:
                    rr = np.sqrt(d2)
                    pj[p] = j
                    dx[p] = ddx
                    dy[p] = ddy
                    if with_r:
                        r[p] = rr
                    wk = re / rr - 1.0
                    w[p] = wk
                    f[p] = wk / d2
                    sw += wk
                    p += 1
        pend[i] = p
        pnd[i] = sw
        count[i] = p - start[i]
    return start, pend, pj, dx, dy, r, w, f


@kernel()
def _ls_laplacian_row(k0, k1, pj, kind, with_dummy, dx, dy, w, l0, out, ws):
    """Least-squares (LSMPS) Laplacian weights of one particle (Tamai & Koshizuka 2014): fit
    phi_j - phi_i = g.r_ij + (1/2) r_ij.H.r_ij by weighted least squares over the pairs k0:k1
    (dummy neighbours only if ``with_dummy``), then lap = tr(H) = sum_k c_k (phi_j - phi_i), exact for quadratic fields on any
    arrangement.  With p_k = (x, y, x^2, xy, y^2) / l0 powers and M = sum w p p^T:
    c_k = w_k p_k . M^-1 (0, 0, 2, 0, 2) / l0^2.  Returns False (out untouched) if M is singular
    (a one-sided or sparse neighbourhood).  ``ws``: scratch of >= 65 floats (no allocation
    per particle)."""
    m = ws[0:25].reshape((5, 5))
    lo = ws[25:50].reshape((5, 5))
    p = ws[50:55]
    z = ws[55:60]
    q5 = ws[60:65]
    m[:, :] = 0.0
    lo[:, :] = 0.0
    for k in range(k0, k1):
        if not with_dummy and kind[pj[k]] == DUMMY:
            continue
        a = dx[k] / l0
        b = dy[k] / l0
        p[0] = a
        p[1] = b
        p[2] = a * a
        p[3] = a * b
        p[4] = b * b
        for s in range(5):
            for t in range(s, 5):
                m[s, t] += w[k] * p[s] * p[t]
    # Cholesky M = L L^T (upper triangle holds M)
    tr = m[0, 0] + m[1, 1] + m[2, 2] + m[3, 3] + m[4, 4]
    for s in range(5):
        acc = m[s, s]
        for t in range(s):
            acc -= lo[s, t] * lo[s, t]
        if acc <= 1e-10 * tr:
            return False
        lo[s, s] = np.sqrt(acc)
        for q in range(s + 1, 5):
            acc2 = m[s, q]
            for t in range(s):
                acc2 -= lo[q, t] * lo[s, t]
            lo[q, s] = acc2 / lo[s, s]
    for s in range(5):
        acc = 2.0 if (s == 2 or s == 4) else 0.0  # M q = (0, 0, 2, 0, 2)
        for t in range(s):
            acc -= lo[s, t] * z[t]
        z[s] = acc / lo[s, s]
    for s in range(4, -1, -1):
        acc = z[s]
        for t in range(s + 1, 5):
            acc -= lo[t, s] * q5[t]
        q5[s] = acc / lo[s, s]
    for k in range(k0, k1):
        if not with_dummy and kind[pj[k]] == DUMMY:
            out[k] = 0.0
            continue
        a = dx[k] / l0
        b = dy[k] / l0
        out[k] = w[k] * (q5[0] * a + q5[1] * b + q5[2] * a * a + q5[3] * a * b
                         + q5[4] * b * b) / (l0 * l0)
    return True


@kernel(parallel=True)
def laplacian_weights(pairs, kind, surface, re, coef, lap_mode, l0, with_dummy):
    """Per-pair Laplacian weights c_k: <lap phi>_i = sum_k c_k (phi_j - phi_i) over the pairs of
    i (dummy neighbours only if ``with_dummy``); ``pairs`` as ``active_pairs`` returns them.

    lap_mode 0: Eq. 6, c = coef w with coef = 2d / (n0 lambda).
    lap_mode 1: Khayyer & Gotoh (2010) higher-order Laplacian, c = coef 3 re / r^3 (coef
                calibrated on the lattice).
    lap_mode 2: least squares (``_ls_laplacian_row``), exact for quadratics on any arrangement;
                free-surface particles (``surface``) and degenerate neighbourhoods keep Eq. 6,
                whose missing neighbours act as the zero-flux condition at the surface (a
                one-sided fit would leave the surface slope undetermined).
    """
    ps, pe, pj, dx, dy, r, w, f = pairs
    c = np.zeros(pj.shape[0])
    ws = np.empty((kind.shape[0] if lap_mode == LAP_LS else 1, 65))
    for i in prange(kind.shape[0]):
        if kind[i] == DUMMY:
            continue
        k0 = ps[i]
        k1 = pe[i]
        if lap_mode == LAP_LS and not surface[i]:
            if _ls_laplacian_row(k0, k1, pj, kind, with_dummy, dx, dy, w, l0, c, ws[i]):
                continue
        for k in range(k0, k1):
            if not with_dummy and kind[pj[k]] == DUMMY:
                continue
            c[k] = coef * (w[k] if lap_mode != LAP_HL else weight_hl(r[k], re))
    return c


@kernel(parallel=True)
def gradient(pstart, pend, pj, dx, dy, f, phi, kind, d_over_n0, mode, gx, gy):
    """Gradient of a scalar (pressure) at fluid particles, over fluid and wall neighbours.

    mode 0 'pmin':  (d/n0) sum (phi_j - phi_min,i) r_ij w / r^2, phi_min,i the neighbourhood minimum
                    (Koshizuka & Oka 1996; repulsive, the MPS codes' default).
    mode 1 'paper': Eq. 5 as printed, (phi_j - phi_i).
    mode 2 'corrected': M_i^-1 sum (phi_j - phi_i) r_ij w / r^2 with M_i = sum w r_ij (x) r_ij / r^2,
                    exact for linear fields on any particle arrangement (renormalised gradient,
                    Randles & Libersky 1996; Khayyer & Gotoh 2009); on a full lattice it is Eq. 5.
    """
    for i in prange(phi.shape[0]):
        gx[i] = 0.0
        gy[i] = 0.0
        if kind[i] != FLUID:
            continue
        ref = phi[i]
        if mode == GRAD_PMIN:
            for k in range(pstart[i], pend[i]):
                j = np.uint64(pj[k])
                if kind[j] != DUMMY and phi[j] < ref:
                    ref = phi[j]
        sx = 0.0
        sy = 0.0
        mxx = 0.0
        mxy = 0.0
        myy = 0.0
        for k in range(pstart[i], pend[i]):
            j = np.uint64(pj[k])
            if kind[j] == DUMMY:
                continue
            fk = f[k]
            sx += (phi[j] - ref) * fk * dx[k]
            sy += (phi[j] - ref) * fk * dy[k]
            if mode == GRAD_CORRECTED:
                mxx += fk * dx[k] * dx[k]
                mxy += fk * dx[k] * dy[k]
                myy += fk * dy[k] * dy[k]
        if mode == GRAD_CORRECTED:
            det = mxx * myy - mxy * mxy
            if det > 1e-6 * (mxx + myy) * (mxx + myy):
                gx[i] = (myy * sx - mxy * sy) / det
                gy[i] = (-mxy * sx + mxx * sy) / det
                continue
        # Eq. 5 (also the fallback of a degenerate corrected neighbourhood)
        gx[i] = d_over_n0 * sx
        gy[i] = d_over_n0 * sy


@kernel(parallel=True)
def divergence(pstart, pend, pj, dx, dy, f, u, v, d_over_n0, out):
    """Velocity divergence (d/n0) sum (u_j - u_i).r_ij w / r^2 at non-dummy particles (boundary
    particles at rest); the velocity part of the mixed PPE source."""
    for i in prange(u.shape[0]):
        s = 0.0
        for k in range(pstart[i], pend[i]):
            j = np.uint64(pj[k])
            s += ((u[j] - u[i]) * dx[k] + (v[j] - v[i]) * dy[k]) * f[k]
        out[i] = d_over_n0 * s


@kernel(parallel=True)
def collision(pairs, x, y, u, v, kind, dist, restitution, dt, un, vn):
    """Koshizuka's collision model: approaching pairs (``active_pairs``) closer than ``dist``
    exchange the normal momentum (1 + e) m/2 (equal masses; walls at rest).  Positions move by
    the velocity change."""
    ps, pe, pj, dx, dy, r, w, f = pairs
    n = x.shape[0]
    for i in prange(n):
        un[i] = u[i]
        vn[i] = v[i]
        if kind[i] != FLUID:
            continue
        for k in range(ps[i], pe[i]):
            j = pj[k]
            if kind[j] == DUMMY or r[k] >= dist:
                continue
            ex = dx[k] / r[k]
            ey = dy[k] / r[k]
            uj = u[j] if kind[j] == FLUID else 0.0
            vj = v[j] if kind[j] == FLUID else 0.0
            approach = (u[i] - uj) * ex + (v[i] - vj) * ey
            if approach > 0.0:
                imp = 0.5 * (1.0 + restitution) * approach
                un[i] -= imp * ex
                vn[i] -= imp * ey
    for i in prange(n):
        if kind[i] == FLUID:
            x[i] += (un[i] - u[i]) * dt
            y[i] += (vn[i] - v[i]) * dt
            u[i] = un[i]
            v[i] = vn[i]
