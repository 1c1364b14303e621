"""One MPS step (paper §2.3) as a sequence of compiled stages.

The stages, in order:

1. ``viscosity.viscous_stage``: u* = u^n + dt (nu <lap u> + F) at fixed positions;
2. ``provisional_pairs``: r* = r^n + dt u*, the pairs at r* with the particle number density
   (and the collision model, if on);
3. ``boundaries.free_surface``: the free-surface flags (§2.2.2);
4. ``ppe_system``: the PPE's unknowns, source and matrix at r*;
5. the PPE solve (Jacobi-CG here, or ``linsolve.AMGSolver``), started from the pressure
   extrapolated in time (``ppe.guess_rows``);
6. ``correct``: the pressure to the particles, gradient, velocity and position correction,
   periodic wrap, health check.

``predict`` runs stages 1-4 in one compiled call, ``step_jacobi`` the whole step (so small
problems pay no Python per step); ``solver.Simulation`` calls ``predict``, the AMG solve and
``correct`` for larger ones, and with ``profile_phases`` each stage on its own, timing it.

The kernels take their arguments in the named groups below (plain tuples: numba's dispatcher
types a tuple of arrays in C, a namedtuple in Python, some 2 us per group and call).  Every
kernel unpacks a group in the order of its fields; ``solver.Simulation`` builds them.
"""
from __future__ import annotations

import math
from collections import namedtuple

from numba import prange

from . import boundaries, operators, ppe, projection, sparse, viscosity
from .jit import kernel
from .kernels import FLUID

#: The particles' state and kinds, with the wall plane and normal of boundary particles.
Particles = namedtuple("Particles", "x y u v p kind plane normal")
#: The Verlet list (``neighbours.neighbour_list``).
NeighbourList = namedtuple("NeighbourList", "start nbr")
#: Lengths: effective radius, periodic length, spacing, the fluid's bounds in x (+-inf where
#: periodic) and y.
Geometry = namedtuple("Geometry", "re Lx l0 x_low x_high y_low y_high")
#: Lattice constants (Eqs. 4, 7, 9) and the prefactors of the PPE's and the viscous Laplacian.
Lattice = namedtuple("Lattice", "n0 count0 d_over_n0 ppe_coef lap_coef")
#: The scheme's options as the kernels take them (codes of ``scheme.CODES``, flags, numbers).
Options = namedtuple("Options", "lap_mode wall_mode grad_mode clip_mode implicit collision "
                                "coll_dist coll_e beta_pnd beta_count mixed nu rho gamma rtol "
                                "maxiter")
#: What changes with dt: sub-steps, body force, the mixed source's PND weight, the PPE's
#: compressibility term alpha rho / dt^2, the speed bound l0 / dt, the initial guess's degree.
Stepping = namedtuple("Stepping", "dt nsub fx fy mixed_gamma diag_extra vmax guess_order")
#: Per-particle work arrays the step writes: PND, neighbour count, free-surface flags,
#: divergence, collision velocities, pressure gradient, the pressure history of the guess, the
#: past corrections of the start's projection and their state (``projection.py``).
Scratch = namedtuple("Scratch", "pnd count surface divu un vn gx gy h1 h2 dhist rhist pstate")
#: The pairs at r* (``operators.pair_geometry``).
Pairs = namedtuple("Pairs", "ps pe pj dx dy r w f")

#: The codes of ``health``: all well, a non-finite state, a particle that crossed a wall or left
#: the domain, one that moved faster than the stability bound.
HEALTHY, NOT_FINITE, CROSSED_WALL, TOO_FAST = 0, 1, 2, 3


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


@kernel()
def health(x, y, u, v, p, kind, x_low, x_high, y_low, y_high, vmax):
    """(first bad fluid particle, why): ``NOT_FINITE``, ``CROSSED_WALL`` (outside
    (x_low, x_high) x (y_low, y_high)) or ``TOO_FAST`` (|u| > ``vmax``); (-1, ``HEALTHY``) when
    all is well."""
    for i in range(x.shape[0]):
        if kind[i] != FLUID:
            continue
        if not (math.isfinite(x[i]) and math.isfinite(y[i]) and math.isfinite(u[i])
                and math.isfinite(v[i]) and math.isfinite(p[i])):
            return i, NOT_FINITE
        if y[i] <= y_low or y[i] >= y_high or x[i] <= x_low or x[i] >= x_high:
            return i, CROSSED_WALL
        if u[i] * u[i] + v[i] * v[i] > vmax * vmax:
            return i, TOO_FAST
    return -1, HEALTHY


@kernel()
def provisional_pairs(particles, nlist, geometry, options, stepping, scratch):
    """Stage 2: the provisional positions r* = r^n + dt u* and their pairs (``Pairs``), with
    the PND and neighbour count into ``scratch`` (summed in the pair pass); with the collision
    model on, the collisions move the particles and the pairs are taken anew."""
    x, y, u, v, p, kind, plane, normal = particles
    start, nbr = nlist
    re, Lx, l0, x_low, x_high, y_low, y_high = geometry
    (lap_mode, wall_mode, grad_mode, clip_mode, implicit, collision, coll_dist, coll_e,
     beta_pnd, beta_count, mixed, nu, rho, gamma, rtol, maxiter) = options
    dt, nsub, fx, fy, mixed_gamma, diag_extra, vmax, guess_order = stepping
    pnd, count, surface, divu, un, vn, gx, gy, h1, h2, dhist, rhist, pstate = scratch
    _move(x, y, u, v, kind, dt)
    pairs = operators.pair_geometry(x, y, kind, start, nbr, re, Lx, collision, pnd, count)
    if collision:
        operators.collision(pairs, x, y, u, v, kind, coll_dist, coll_e, dt, un, vn)
        pairs = operators.pair_geometry(x, y, kind, start, nbr, re, Lx, False, pnd, count)
    return pairs


@kernel()
def free_surface(particles, lattice, options, scratch):
    """Stage 3: the free-surface flags into ``scratch`` (``boundaries.free_surface``)."""
    x, y, u, v, p, kind, plane, normal = particles
    n0, count0, d_over_n0, ppe_coef, lap_coef = lattice
    (lap_mode, wall_mode, grad_mode, clip_mode, implicit, collision, coll_dist, coll_e,
     beta_pnd, beta_count, mixed, nu, rho, gamma, rtol, maxiter) = options
    pnd, count, surface, divu, un, vn, gx, gy, h1, h2, dhist, rhist, pstate = scratch
    boundaries.free_surface(pnd, count, kind, n0, count0, beta_pnd, beta_count, surface)


@kernel()
def ppe_system(pairs, particles, lattice, options, stepping, scratch):
    """Stage 4: the PPE at r*: (row, nrow, cols, vals, counts, rhs), the matrix in ELL form
    (``ppe.assemble_ppe_ell``) and the source (``ppe.ppe_source``; the mixed source's
    divergence into ``scratch``)."""
    ps, pe, pj, dx, dy, r, w, f = pairs
    x, y, u, v, p, kind, plane, normal = particles
    n0, count0, d_over_n0, ppe_coef, lap_coef = lattice
    (lap_mode, wall_mode, grad_mode, clip_mode, implicit, collision, coll_dist, coll_e,
     beta_pnd, beta_count, mixed, nu, rho, gamma, rtol, maxiter) = options
    dt, nsub, fx, fy, mixed_gamma, diag_extra, vmax, guess_order = stepping
    pnd, count, surface, divu, un, vn, gx, gy, h1, h2, dhist, rhist, pstate = scratch
    row, nrow = ppe.unknown_rows(kind, surface)
    if mixed:
        operators.divergence(ps, pe, pj, dx, dy, f, u, v, d_over_n0, divu)
    rhs = ppe.ppe_source(pnd, divu, row, nrow, n0, dt, rho, gamma, mixed, mixed_gamma)
    cols, vals, counts = ppe.assemble_ppe_ell(ps, pe, pj, w, kind, row, nrow, ppe_coef,
                                              diag_extra)
    return row, nrow, cols, vals, counts, rhs


@kernel()
def predict(particles, nlist, geometry, lattice, options, stepping, scratch, vgroups):
    """Stages 1-4: returns (pairs, row, nrow, cols, vals, counts, rhs, viscous residual,
    viscous iterations)."""
    pnd, count, surface, divu, un, vn, gx, gy, h1, h2, dhist, rhist, pstate = scratch
    vres, viters = viscosity.viscous_stage(particles, nlist, geometry, lattice, options,
                                           stepping, surface, vgroups)
    pairs = provisional_pairs(particles, nlist, geometry, options, stepping, scratch)
    free_surface(particles, lattice, options, scratch)
    row, nrow, cols, vals, counts, rhs = ppe_system(pairs, particles, lattice, options,
                                                    stepping, scratch)
    return pairs, row, nrow, cols, vals, counts, rhs, vres, viters


@kernel()
def correct(sol, row, pairs, particles, geometry, lattice, options, stepping, scratch):
    """Stage 6: the solution ``sol`` of the PPE rows ``row`` to the particles (negative values
    clipped per ``ppe.clip_now``), the gradient, the corrector, the periodic wrap; returns the
    health check (bad particle, code)."""
    ps, pe, pj, dx, dy, r, w, f = pairs
    x, y, u, v, p, kind, plane, normal = particles
    re, Lx, l0, x_low, x_high, y_low, y_high = geometry
    n0, count0, d_over_n0, ppe_coef, lap_coef = lattice
    (lap_mode, wall_mode, grad_mode, clip_mode, implicit, collision, coll_dist, coll_e,
     beta_pnd, beta_count, mixed, nu, rho, gamma, rtol, maxiter) = options
    dt, nsub, fx, fy, mixed_gamma, diag_extra, vmax, guess_order = stepping
    pnd, count, surface, divu, un, vn, gx, gy, h1, h2, dhist, rhist, pstate = scratch
    ppe.scatter_rows(sol, row, p, ppe.clip_now(clip_mode, surface))
    operators.gradient(ps, pe, pj, dx, dy, f, p, kind, d_over_n0, grad_mode, gx, gy)
    _apply_gradient(x, y, u, v, gx, gy, kind, dt, rho)
    boundaries.wrap_periodic(x, Lx)
    return health(x, y, u, v, p, kind, x_low, x_high, y_low, y_high, vmax)


@kernel()
def step_jacobi(particles, nlist, geometry, lattice, options, stepping, scratch, vgroups):
    """A whole step with the Jacobi-CG pressure solve.  Returns (ppe iterations, ppe residual,
    number of PPE rows, viscous residual, viscous iterations, bad particle, health code)."""
    (lap_mode, wall_mode, grad_mode, clip_mode, implicit, collision, coll_dist, coll_e,
     beta_pnd, beta_count, mixed, nu, rho, gamma, rtol, maxiter) = options
    (pairs, row, nrow, cols, vals, _, rhs, vres,
     viters) = predict(particles, nlist, geometry, lattice, options, stepping, scratch, vgroups)
    x, y, u, v, p, kind, plane, normal = particles
    dt, nsub, fx, fy, mixed_gamma, diag_extra, vmax, guess_order = stepping
    pnd, count, surface, divu, un, vn, gx, gy, h1, h2, dhist, rhist, pstate = scratch
    sol = ppe.guess_rows(p, h1, h2, guess_order, row, nrow)
    x0, r0 = projection.project_start(sol, cols, vals, rhs, row, dhist, rhist, pstate)
    it, res = sparse.pcg_ell(cols, vals, rhs, sol, rtol, maxiter)
    if not (res <= rtol) and nrow > 0:
        return it, res, nrow, vres, viters, -1, HEALTHY
    projection.push_correction(sol, x0, r0, row, dhist, rhist, pstate)
    bad, code = correct(sol, row, pairs, particles, geometry, lattice, options, stepping,
                        scratch)
    return it, res, nrow, vres, viters, bad, code
