"""One MPS step (paper §2.3) fused into a few compiled calls.

``predict`` does the explicit stage and builds the PPE (viscosity + body force, provisional
positions, particle number density, free surface, matrix and source); ``correct`` applies the
solved pressure (gradient, velocity and position correction, periodic wrap, health check).  With
the Jacobi-CG solver ``step_jacobi`` runs the whole step in one call, so small problems pay no
Python overhead per step.  The numerics are those of the phase-by-phase path in ``solver.py``
(kept for timing each phase); the tests check the two agree bitwise.
"""
from __future__ import annotations

import math

from numba import prange

from . import boundaries, operators, ppe, sparse, viscosity
from .jit import kernel
from .kernels import FLUID


@kernel(parallel=True)
def _move(x, y, u, v, kind, dt):
    for i in prange(x.shape[0]):
        if kind[i] == FLUID:
            x[i] += dt * u[i]
            y[i] += dt * v[i]


@kernel(parallel=True)
def _apply_gradient(x, y, u, v, gx, gy, kind, dt, rho):
    for i in prange(x.shape[0]):
        if kind[i] == FLUID:
            du = -dt / rho * gx[i]
            dv = -dt / rho * gy[i]
            u[i] += du
            v[i] += dv
            x[i] += dt * du
            y[i] += dt * dv


#: The codes of ``health``: all well, a non-finite state, a particle that crossed a wall or left
#: the domain, one that moved faster than the stability bound.
HEALTHY, NOT_FINITE, CROSSED_WALL, TOO_FAST = 0, 1, 2, 3


@kernel()
def health(x, y, u, v, p, kind, y_low, y_high, vmax):
    """(first bad fluid particle, why): ``NOT_FINITE``, ``CROSSED_WALL`` (y outside
    (y_low, y_high)) or ``TOO_FAST`` (|u| > ``vmax``); (-1, ``HEALTHY``) when all is well."""
    for i in range(x.shape[0]):
        if kind[i] != FLUID:
            continue
        if not (math.isfinite(x[i]) and math.isfinite(y[i]) and math.isfinite(u[i])
                and math.isfinite(v[i]) and math.isfinite(p[i])):
            return i, NOT_FINITE
        if y[i] <= y_low or y[i] >= y_high:
            return i, CROSSED_WALL
        if u[i] * u[i] + v[i] * v[i] > vmax * vmax:
            return i, TOO_FAST
    return -1, HEALTHY


@kernel()
def predict(x, y, u, v, kind, plane, normal, start, nbr, re, Lx, lap_coef, lap_mode, wall_mode,
            l0, nu, dt, nsub, fx, fy, implicit, collision, coll_dist, coll_e, n0, d_over_n0,
            count0, beta_pnd, beta_count, pnd, count, surface, rho, gamma, mixed, mixed_gamma,
            ppe_coef, diag_extra, divu, un, vn, vslots, vmeta, vcols, vvals):
    """Explicit stage and PPE assembly; returns the pairs at r*, the rows and the system (the
    matrix in ELL form: ``ppe.assemble_ppe_ell``)."""
    vres, viters = viscosity.viscous_stage(x, y, u, v, kind, plane, normal, start, nbr, re, Lx,
                                           lap_coef, lap_mode, wall_mode, l0, nu, dt, nsub, fx,
                                           fy, implicit, surface, vslots, vmeta, vcols, vvals)
    _move(x, y, u, v, kind, dt)
    ps, pe, pj, dx, dy, r, w, f = operators.pair_geometry(x, y, kind, start, nbr, re, Lx,
                                                         collision, pnd, count)
    if collision:
        operators.collision(ps, pe, pj, dx, dy, r, x, y, u, v, kind, coll_dist, coll_e, dt, un,
                            vn)
        ps, pe, pj, dx, dy, r, w, f = operators.pair_geometry(x, y, kind, start, nbr, re, Lx,
                                                             False, pnd, count)
    boundaries.free_surface(pnd, count, kind, n0, count0, beta_pnd, beta_count, surface)
    row, nrow = ppe.unknown_rows(kind, surface)
    if mixed:
        operators.divergence(ps, pe, pj, dx, dy, f, u, v, d_over_n0, divu)
    rhs = ppe.ppe_source(pnd, divu, row, nrow, n0, dt, rho, gamma, mixed, mixed_gamma)
    cols, vals, counts = ppe.assemble_ppe_ell(ps, pe, pj, w, kind, row, nrow, ppe_coef,
                                                   diag_extra)
    return (ps, pe, pj, dx, dy, f, row, nrow, cols, vals, counts, rhs, vres, viters)


@kernel()
def correct(sol, row, p, clip_mode, surface, ps, pe, pj, dx, dy, f, kind, d_over_n0, grad_mode,
            gx, gy, x, y, u, v, dt, rho, Lx, y_low, y_high, vmax):
    """Pressure to particles (clipped per ``ppe.clip_now``): gradient, corrector, wrap;
    returns the health check."""
    ppe.scatter_rows(sol, row, p, ppe.clip_now(clip_mode, surface))
    operators.gradient(ps, pe, pj, dx, dy, f, p, kind, d_over_n0, grad_mode, gx, gy)
    _apply_gradient(x, y, u, v, gx, gy, kind, dt, rho)
    boundaries.wrap_periodic(x, Lx)
    return health(x, y, u, v, p, kind, y_low, y_high, vmax)


@kernel()
def step_jacobi(x, y, u, v, p, kind, plane, normal, start, nbr, re, Lx, lap_coef, lap_mode,
                wall_mode, l0, nu, dt, nsub, fx, fy, implicit, collision, coll_dist, coll_e, n0,
                d_over_n0, count0, beta_pnd, beta_count, pnd, count, surface, rho, gamma, mixed,
                mixed_gamma, ppe_coef, diag_extra, divu, un, vn, vslots, vmeta, vcols, vvals, rtol,
                maxiter, clip_mode, grad_mode, gx, gy, y_low, y_high, vmax, h1, h2, guess_order):
    """A whole step with the Jacobi-CG pressure solve, started from the extrapolated pressure
    (``ppe.guess_rows``; ``h1``, ``h2`` its history).  Returns (ppe iterations, ppe residual,
    number of PPE rows, viscous residual, viscous iterations, bad particle, health code)."""
    (ps, pe, pj, dx, dy, f, row, nrow, cols, vals, _, rhs, vres,
     viters) = predict(x, y, u, v, kind, plane, normal, start, nbr, re, Lx, lap_coef, lap_mode,
                       wall_mode, l0, nu, dt, nsub, fx, fy, implicit, collision, coll_dist,
                       coll_e, n0, d_over_n0, count0, beta_pnd, beta_count, pnd, count, surface,
                       rho, gamma, mixed, mixed_gamma, ppe_coef, diag_extra, divu, un, vn, vslots,
                       vmeta, vcols, vvals)
    sol = ppe.guess_rows(p, h1, h2, guess_order, row, nrow)
    it, res = sparse.pcg_ell(cols, vals, rhs, sol, rtol, maxiter)
    if not (res <= rtol) and nrow > 0:
        return it, res, nrow, vres, viters, -1, HEALTHY
    bad, code = correct(sol, row, p, clip_mode, surface, ps, pe, pj, dx, dy, f, kind, d_over_n0,
                        grad_mode, gx, gy, x, y, u, v, dt, rho, Lx, y_low, y_high, vmax)
    return it, res, nrow, vres, viters, bad, code
