"""The semi-implicit MPS time loop (paper §2.3) with time-step control and health checks.

One step from (r^n, u^n):

1. explicit stage: u* = u^n + dt (nu <lap u> + F), the viscous term sub-stepped when the diffusion
   limit is below dt (or solved implicitly); r* = r^n + dt u*;
2. particle number density n* at r*, free-surface detection (mixed criterion, §2.2.2);
3. implicit stage: the pressure Poisson equation with the PND-deviation source (``ppe.py``);
4. correction: u^{n+1} = u* - (dt/rho) <grad P>, r^{n+1} = r* - (dt^2/rho) <grad P>;
5. periodic wrap (§2.2.3) and the health checks.

dt is fixed within each output interval (so outputs fall on exact times) and chosen at its start
from the Courant, body-force and dt_max limits.
"""
from __future__ import annotations

import contextlib
import gc
import math
import sys
import time as _time

import numpy as np

from . import boundaries, moving_wall, operators, ppe, projection, sparse, stepper, viscosity
from .compile_lock import compile_lock
from .jit import PARALLEL, kernel
from .kernels import DUMMY, FLUID, LatticeConstants
from .linsolve import AMGSolver
from .neighbours import displacement_bounds, neighbour_list
from .scheme import RunParams, Scheme


@contextlib.contextmanager
def long_lived_frozen():
    """Yield ``freeze``, which moves every object the cyclic garbage collector tracks into its
    permanent generation (``gc.freeze``), so a collection in the time loop scans only what the
    loop made, not the ~160 000 objects of the imports, the numba dispatchers and the set-up.
    Undone on exit; nothing is done if something else froze objects already."""
    froze = []

    def freeze():
        if not froze and gc.get_freeze_count() == 0:
            gc.freeze()
            froze.append(True)

    try:
        yield freeze
    finally:
        if froze:
            gc.unfreeze()


class SimulationError(RuntimeError):
    """A run that went wrong: NaN, a particle escaping, a PPE that does not converge."""


class StepRejected(SimulationError):
    """A step whose result failed the speed or wall check; the state before it is restored, so
    the caller may retry with a shorter dt (``Simulation.run`` does)."""


# ppe_solver='auto': below this many unknowns the fused Jacobi-CG step (one compiled call, no
# Python per step) is used instead of AMG-CG.  Measured with the quadratic initial guess (1 s of
# each run, dt = 1e-4 s, wall time Jacobi vs AMG, CG iterations per step): 0.5 mm (~600
# unknowns) channel 2 deg 6.2 vs 4.2 s (35 vs 2.2 its), 10 deg 7.7 vs 6.0 s; film 2 deg 5.7 vs
# 5.1 s, 10 deg 6.5 vs 7.8 s; 0.8 mm (~240) channel 2 deg 1.9 vs 1.6 s, film 2 deg 1.8 vs 2.0 s.
AUTO_JACOBI_ROWS = 400

#: The particles are sorted by cell again (with a list rebuild, forced then) once one has moved
#: this many spacings since the last sort: ten times half the default skin, so a sort is rare
#: next to the list's rebuilds.
RESORT_AFTER = 1.5

#: Seconds between two progress lines of a run with ``progress`` (and one at its end).
PROGRESS_EVERY = 10.0

#: Timers of a run (``profile_phases``: one per phase).  'viscosity' holds the viscous stage and
#: the pair pass at r*, which also sums the PND (``operators.pair_geometry``); 'pnd_surface' the
#: free-surface flags.
PHASES = ("neighbours", "viscosity", "pnd_surface", "ppe_assembly", "ppe_solve", "correction",
          "output", "step_fused")


@kernel()
def _fluid_speed_max(u, v, kind):
    m = 0.0
    for i in range(u.shape[0]):
        if kind[i] == FLUID:
            s = u[i] * u[i] + v[i] * v[i]
            if s > m:
                m = s
    return math.sqrt(m)


class Simulation:
    """An MPS run of one case: ``Simulation(params, scheme).run()`` returns the recorded profiles."""

    def __init__(self, params: RunParams, scheme: Scheme | None = None, progress: bool = False,
                 profile_phases: bool = False):
        with compile_lock():  # the set-up's kernels compile or load here (compile_lock.py)
            self._setup(params, scheme, progress, profile_phases)

    def _setup(self, params, scheme, progress, profile_phases):
        self.params = params
        self.scheme = scheme or Scheme()
        self.progress = progress
        self.profile_phases = profile_phases
        s, l0 = self.scheme, params.spacing
        self.l0 = l0
        self.lc = LatticeConstants(l0, s.re_factor)
        self.re = self.lc.re
        self.cutoff = self.re + s.skin * l0
        from .cases import build  # the flow's layout (not numerics: no kernel reaches it)

        lay = build(params)
        self.layout = lay
        self.Lx = lay.Lx
        self.x, self.y = lay.x.copy(), lay.y.copy()
        self.kind = lay.kind.copy()
        self.plane, self.normal = lay.plane.copy(), lay.normal.copy()
        self.ids = np.arange(self.x.size)
        self._wall_u0 = lay.wall_u  # moving walls (by particle id), None: every wall at rest
        n = self.x.size
        self.u = np.zeros(n)
        self.v = np.zeros(n)
        self.p = np.zeros(n)
        self.pnd = np.zeros(n)
        self.count = np.zeros(n)
        self.surface = np.zeros(n, dtype=np.bool_)
        self._buf = {k: np.zeros(n) for k in ("lu", "lv", "gx", "gy", "divu", "un", "vn")}
        # P^{n-1}, P^{n-2} for the PPE's start (ppe.guess_rows), valid for _guess_avail steps
        self._h1, self._h2 = np.zeros(n), np.zeros(n)
        self._guess_order = s.code("ppe_initial_guess")
        self._guess_avail = 0
        self._guess_dt = 0.0
        # the corrections of the last solves and the residuals they removed, per particle, that
        # the start is projected onto (projection.py); _proj_state: [how many are stored, the
        # column the next goes to]
        k = s.ppe_projection
        self._dhist, self._rhist = np.zeros((n, k)), np.zeros((n, k))
        self._proj_state = np.zeros(2, dtype=np.int64)
        self.fx, self.fy = params.force
        self.lap_mode = s.code("laplacian")
        self.clip_mode = s.code("clip_negative_pressure")
        self.lap_coef = self.lc.viscous_coef(s.laplacian)
        self.grad_mode = s.code("gradient")
        self.wall_mode = s.code("wall_velocity")
        self.d_over_n0 = self.lc.gradient_coef
        self.time = 0.0
        self.step_count = 0
        self.timers = dict.fromkeys(PHASES, 0.0)
        self.ppe_iters: list[int] = []
        self.visc_iters: list[int] = []
        self.substeps_max = 0  # explicit viscous sub-steps actually taken (largest per step)
        self.steps_rejected = 0  # steps redone with a shorter dt (see run)
        self.rebuilds = 0
        self.resorts = 0
        self.dt_used: list[float] = []
        self.nsub_used: list[int] = []
        self._xref = None
        self._groups_key = None
        self._amg = AMGSolver()
        self._vgroups = None  # the explicit viscous rows' groups, kept from step to step
        n_rows_max = int((self.kind != DUMMY).sum())
        solver = self.scheme.ppe_solver
        self._use_jacobi = (solver == "jacobi" or n_rows_max < 2 * self._amg.max_coarse
                            or (solver == "auto" and n_rows_max < AUTO_JACOBI_ROWS))
        self._rebuild(resort=True)
        self._snap = {k: np.empty_like(getattr(self, k))  # step(): the state before a step
                      for k in ("x", "y", "u", "v", "p", "surface")}
        self.timers["neighbours"] = 0.0  # the first build also loads the compiled code
        self.snapshots = None  # a snapshots.SnapshotRecorder, attached before run()

    # -- neighbour list -------------------------------------------------------------------------
    def _rebuild(self, resort=False):
        """New Verlet list at the current positions; with ``resort``, first sort the particles
        by cell so the neighbour loops stay in cache."""
        t0 = _time.perf_counter()
        boundaries.wrap_periodic(self.x, self.Lx)
        start, nbr, order = neighbour_list(self.x, self.y, self.kind, self.Lx, self.layout.ymin,
                                           self.layout.ymax, self.cutoff)
        if resort:
            if not np.array_equal(order, np.arange(order.size)):
                for name in ("x", "y", "u", "v", "p", "kind", "plane", "normal", "ids", "pnd",
                             "count", "surface", "_h1", "_h2", "_dhist", "_rhist"):
                    setattr(self, name, np.ascontiguousarray(getattr(self, name)[order]))
                start, nbr, _ = neighbour_list(self.x, self.y, self.kind, self.Lx,
                                               self.layout.ymin, self.layout.ymax, self.cutoff)
            self._xsort, self._ysort = self.x.copy(), self.y.copy()
            self.resorts += 1
        self.start, self.nbr = start, nbr
        # the buffers of the serial explicit Eq. 6 sub-steps (viscosity.viscous_stage), with room
        # for the longest row; other steps never read them and get empty ones
        cap = int(sparse.longest_row(start))
        kept = (not PARALLEL and self.lap_mode == operators.LAP_ORIGINAL
                and self.scheme.viscosity == "explicit")
        if self._vgroups is None or (kept and cap > self._vgroups_cap):
            self._vgroups_cap = cap + 4 if kept else 0
            m = int((self.kind == FLUID).sum()) if kept else 0
            self._vgroups = viscosity.viscous_group_buffers(m, self._vgroups_cap)
        self._xref, self._yref = self.x.copy(), self.y.copy()
        self.rebuilds += 1
        self.timers["neighbours"] += _time.perf_counter() - t0

    def _list_upkeep(self):
        """(rebuild, resort) before a step.  The list is rebuilt when two particles may have
        moved half a skin each relative to one another (``neighbours.displacement_bounds``),
        and the particles are sorted again once one has moved ``RESORT_AFTER`` spacings since
        the last sort.  Both follow from the particles' paths alone, and the rows are in index
        order (``neighbours``), so no result depends on when the list is rebuilt."""
        b, moved = displacement_bounds(self.x, self.y, self._xref, self._yref,
                                                 self._xsort, self._ysort, self.Lx)
        resort = moved > RESORT_AFTER * self.l0
        return resort or b > 0.5 * self.scheme.skin * self.l0, resort

    # -- time-step control ----------------------------------------------------------------------
    def choose_dt(self, interval: float):
        """(dt, steps, viscous sub-steps) for the next output interval."""
        s, l0 = self.scheme, self.l0
        limits = [s.dt_max]
        umax = _fluid_speed_max(self.u, self.v, self.kind)
        if umax > 0:
            limits.append(s.courant * l0 / umax)
        fmag = math.hypot(self.fx, self.fy)
        if fmag > 0:
            limits.append(s.body_force_factor * math.sqrt(l0 / fmag))
        dt = min(limits)
        steps = max(1, math.ceil(interval / dt * (1 - 1e-12)))
        dt = interval / steps
        nsub = 1
        if s.viscosity == "explicit":
            dt_visc = s.diffusion_factor * l0 * l0 / self.params.nu
            nsub = max(1, math.ceil(dt / dt_visc * (1 - 1e-12)))
            nsub = max(nsub, self._monotone_substeps(dt))
        return dt, steps, nsub

    def _monotone_substeps(self, dt):
        """Sub-steps that keep every forward-Euler sub-step monotone for the particles as they
        are now, with a 10 % margin for their motion within the interval
        (``viscosity.monotone_substeps``)."""
        _, ip, _, a, diag = self.viscous_operator()
        return viscosity.monotone_substeps(1.1 * dt, self.params.nu, ip, a, diag)

    def viscous_operator(self):
        """The viscous operator at the current positions (``viscosity.viscous_matrix``)."""
        return viscosity.viscous_matrix(self._particles(), (self.start, self.nbr),
                                        self._geometry(), self.lap_coef, self.lap_mode,
                                        self.wall_mode, self.surface)

    # -- one step ---------------------------------------------------------------------------------
    def _particles(self):
        return tuple(stepper.Particles(x=self.x, y=self.y, u=self.u, v=self.v, p=self.p,
                                       kind=self.kind, plane=self.plane, normal=self.normal))

    def _geometry(self):
        lay = self.layout
        return tuple(stepper.Geometry(re=self.re, Lx=self.Lx, l0=self.l0, x_low=lay.x_low,
                                      x_high=lay.x_high, y_low=lay.y_low, y_high=lay.y_high))

    def _groups(self, dt, nsub):
        """The step kernels' argument groups (``stepper.py``): particles, neighbour list,
        geometry, lattice, options, stepping, scratch and the kept viscous groups, as plain
        tuples; kept while dt, nsub, the body force, the neighbour list (a rebuild may re-sort
        the particle arrays) and the degree of the PPE's initial guess stay the same."""
        key = (dt, nsub, self.rebuilds, self.fx, self.fy, self._guess_order_now())
        if self._groups_key != key:
            self._groups_now = self._make_groups(dt, nsub)
            self._groups_key = key
        return self._groups_now

    def _make_groups(self, dt, nsub):
        s, prm, b, lc = self.scheme, self.params, self._buf, self.lc
        lattice = stepper.Lattice(n0=lc.n0, count0=lc.count0, d_over_n0=self.d_over_n0,
                                  ppe_coef=lc.laplacian_coef, lap_coef=self.lap_coef)
        options = stepper.Options(
            lap_mode=self.lap_mode, wall_mode=self.wall_mode, grad_mode=self.grad_mode,
            clip_mode=self.clip_mode, implicit=s.viscosity == "implicit", collision=s.collision,
            coll_dist=s.collision_distance * self.l0, coll_e=s.collision_restitution,
            beta_pnd=s.surface_beta_pnd, beta_count=s.surface_beta_count,
            mixed=s.source == "mixed", nu=prm.nu, rho=prm.rho, gamma=s.relaxation,
            rtol=s.ppe_rtol, maxiter=s.ppe_maxiter)
        stepping = stepper.Stepping(
            dt=dt, nsub=nsub, fx=self.fx, fy=self.fy, mixed_gamma=self.mixed_pnd_weight(dt),
            diag_extra=s.compressibility * prm.rho / (dt * dt), vmax=self.l0 / dt,
            guess_order=self._guess_order_now())
        scratch = stepper.Scratch(pnd=self.pnd, count=self.count, surface=self.surface,
                                  divu=b["divu"], un=b["un"], vn=b["vn"], gx=b["gx"],
                                  gy=b["gy"], h1=self._h1, h2=self._h2, dhist=self._dhist,
                                  rhist=self._rhist, pstate=self._proj_state)
        return (self._particles(), (self.start, self.nbr), self._geometry(), tuple(lattice),
                tuple(options), tuple(stepping), tuple(scratch), self._vgroups)

    def step(self, dt: float, nsub: int = 1):
        """Advance one time step of length dt with nsub explicit viscous sub-steps."""
        s = self.scheme
        rebuild, resort = self._list_upkeep()
        if rebuild:
            self._rebuild(resort)
        saved = ("x", "y", "u", "v", "p", "surface")
        if s.step_retries > 0:  # the state a rejected step goes back to
            for name in saved:
                np.copyto(self._snap[name], getattr(self, name))
            clock = (self.time, self.step_count)
        if dt != self._guess_dt:  # the extrapolation needs past steps of this dt
            self._guess_avail, self._guess_dt = 0, dt
            # and so do the corrections the start is projected onto
            projection.forget(self._dhist, self._rhist, self._proj_state)
        try:
            self._step(dt, nsub)
        except StepRejected:
            self._guess_avail = 0  # the history has moved on with the rejected step
            projection.forget(self._dhist, self._rhist, self._proj_state)
            if s.step_retries == 0:
                raise
            for name in saved:
                np.copyto(getattr(self, name), self._snap[name])
            self.time, self.step_count = clock
            raise
        self._guess_avail = min(self._guess_avail + 1, 2)

    def _guess_order_now(self):
        return min(self._guess_order, self._guess_avail)

    def mixed_pnd_weight(self, dt):
        """gamma' of the mixed PPE source at this dt (Scheme.mixed_pnd_time)."""
        s = self.scheme
        return dt / s.mixed_pnd_time if s.mixed_pnd_time > 0 else s.mixed_pnd_weight

    def _step(self, dt, nsub):
        """One step: ``stepper.step_jacobi`` in one call, or ``stepper.predict``, the AMG solve
        and ``stepper.correct``; with ``profile_phases``, ``_step_phased``."""
        if self.profile_phases:
            return self._step_phased(dt, nsub)
        if self._wall_u0 is not None:  # a moving wall's source enters the viscous sub-steps
            return self._step_phased(dt, nsub)
        T = self.timers
        t0 = _time.perf_counter()
        groups = self._groups(dt, nsub)
        if self._use_jacobi:
            it, res, nrow, vres, viters, bad, code = stepper.step_jacobi(*groups)
            self._after_ppe(dt, it, res, nrow, vres, viters)
            T["step_fused"] += _time.perf_counter() - t0
        else:
            P, N, G, L, O, S, W, V = groups
            pairs, row, nrow, cols, vals, counts, rhs, vres, viters = stepper.predict(*groups)
            t1 = _time.perf_counter()
            it, res, sol = self._solve_ppe(row, nrow, cols, vals, counts, rhs)
            self._after_ppe(dt, it, res, nrow, vres, viters)
            t2 = _time.perf_counter()
            bad, code = stepper.correct(sol, row, pairs, P, G, L, O, S, W)
            T["step_fused"] += t1 - t0 + _time.perf_counter() - t2
            T["ppe_solve"] += t2 - t1
        self.time += dt
        self.step_count += 1
        self._raise_health(bad, code, dt)

    def _solve_ppe(self, row, nrow, cols, vals, counts, rhs):
        """Stage 5: the PPE solved from the extrapolated pressure (``ppe.guess_rows``), moved by
        its projection onto the last corrections (``projection.py``), by Jacobi-CG or AMG-CG;
        returns (iterations, relative residual, solution)."""
        s = self.scheme
        sol = ppe.guess_rows(self.p, self._h1, self._h2, self._guess_order_now(), row, nrow)
        x0, r0 = projection.project_start(sol, cols, vals, rhs, row, self._dhist, self._rhist,
                                          self._proj_state)
        if self._use_jacobi:
            it, res = sparse.pcg_ell(cols, vals, rhs, sol, s.ppe_rtol, s.ppe_maxiter)
        else:
            key = ppe.row_keys(row, nrow, self.ids)
            it, res = self._amg.solve_ell(key, cols, vals, counts, rhs, sol, s.ppe_rtol,
                                          s.ppe_maxiter)
        if res <= s.ppe_rtol or nrow == 0:
            projection.push_correction(sol, x0, r0, row, self._dhist, self._rhist,
                                       self._proj_state)
        return it, res, sol

    def _after_ppe(self, dt, it, res, nrow, vres, viters):
        s = self.scheme
        if s.viscosity == "explicit":
            self.substeps_max = max(self.substeps_max, viters)
        else:
            self.visc_iters.append(viters)
            if not vres <= 1e-12:
                raise SimulationError(
                    f"step {self.step_count + 1} (t = {self.time + dt:.6g} s): the implicit "
                    f"viscosity solve did not converge (relative residual {vres:.3e})")
        if not (res <= s.ppe_rtol) and nrow > 0:
            raise SimulationError(
                f"step {self.step_count + 1} (t = {self.time + dt:.6g} s): the pressure Poisson "
                f"equation did not converge: relative residual {res:.3e} > ppe_rtol = "
                f"{s.ppe_rtol:g} after {it} iterations (ppe_maxiter = {s.ppe_maxiter})")
        self.ppe_iters.append(it)

    def _step_phased(self, dt, nsub):
        """The step of ``_step`` stage by stage (the stage kernels ``predict`` and
        ``step_jacobi`` run in one call), timing each phase (benchmarks).  'viscosity' holds
        stages 1-2, 'pnd_surface' 3, 'ppe_assembly' 4, 'ppe_solve' 5, 'correction' 6."""
        T = self.timers
        groups = self._groups(dt, nsub)
        P, N, G, L, O, S, W, V = groups
        t0 = _time.perf_counter()
        vres, viters = self._viscous_stage(dt, nsub, P, N, G, L, O, S, V)
        pairs = stepper.provisional_pairs(P, N, G, O, S, W)
        t1 = _time.perf_counter()
        stepper.free_surface(P, L, O, W)
        t2 = _time.perf_counter()
        row, nrow, cols, vals, counts, rhs = stepper.ppe_system(pairs, P, L, O, S, W)
        t3 = _time.perf_counter()
        it, res, sol = self._solve_ppe(row, nrow, cols, vals, counts, rhs)
        self._after_ppe(dt, it, res, nrow, vres, viters)
        t4 = _time.perf_counter()
        bad, code = stepper.correct(sol, row, pairs, P, G, L, O, S, W)
        t5 = _time.perf_counter()
        for name, t in (("viscosity", t1 - t0), ("pnd_surface", t2 - t1),
                        ("ppe_assembly", t3 - t2), ("ppe_solve", t4 - t3),
                        ("correction", t5 - t4)):
            T[name] += t
        self.time += dt
        self.step_count += 1
        self._raise_health(bad, code, dt)

    def _viscous_stage(self, dt, nsub, P, N, G, L, O, S, V):
        """``viscosity.viscous_stage`` on the step's groups; with a moving wall
        (``moving_wall``) its source is added after each explicit sub-step of the viscous
        operator (``viscous_operator``, built once for the step) or before the implicit solve."""
        prm = self.params
        if self._wall_u0 is None:
            return viscosity.viscous_stage(P, N, G, L, O, S, self.surface, V)
        src = moving_wall.source_at(self.x, self.y, self.kind, self.plane, self.normal,
                                    self.start, self.nbr, self.re, self.Lx, self.lap_coef,
                                    self.lap_mode, self.wall_mode, self.l0, self.surface,
                                    self._wall_u0[self.ids])
        if self.scheme.viscosity == "implicit":
            moving_wall.add_source(self.u, src, dt * prm.nu)
            return viscosity.viscous_stage(P, N, G, L, O, S, self.surface, V)
        fidx, ip, ind, a, d = self.viscous_operator()  # built once: positions stay put
        groups = viscosity.width_groups(ind, a, ip[:-1], ip[1:] - ip[:-1])
        h = dt / nsub
        for _ in range(nsub):
            viscosity.explicit_viscous_substeps_at(groups, d, self.u, self.v, fidx, prm.nu, h,
                                                   1, self.fx, self.fy)
            moving_wall.add_source(self.u, src, h * prm.nu)
        return 0.0, nsub

    def _raise_health(self, i, code, dt):
        if code == stepper.HEALTHY:
            return
        where = (f"step {self.step_count} (t = {self.time:.6g} s), particle {int(self.ids[i])} "
                 f"at (x, y) = ({self.x[i]:.6g}, {self.y[i]:.6g}) m")
        if code == stepper.NOT_FINITE:
            why = "its position, velocity or pressure is not finite (NaN or inf)"
        elif code == stepper.CROSSED_WALL:
            lay = self.layout
            box = f"{lay.y_low:g} < y < {lay.y_high:g} m"
            if math.isfinite(lay.x_low) or math.isfinite(lay.x_high):
                box = f"{lay.x_low:g} < x < {lay.x_high:g} m, " + box
            why = f"it crossed a wall or left the domain (fluid must stay within {box})"
        else:
            speed = math.hypot(self.u[i], self.v[i])
            why = (f"its speed {speed:.3g} m/s moves it more than one spacing per step "
                   f"(dt = {dt:.3g} s): the run is unstable; lower dt_max or courant")
        raise (SimulationError if code == stepper.NOT_FINITE else StepRejected)(f"{where}: {why}")

    # -- run --------------------------------------------------------------------------------------
    def run(self, t_end: float | None = None, output_interval: float | None = None,
            max_steps: int | None = None, recorder=None, checkpoint=None):
        """Advance to t_end, recording profiles every output_interval; returns a ProfileRecorder.

        ``recorder``: the profiles of a run restored from a checkpoint (``checkpoint.restore``),
        which continues after its last output; ``checkpoint``: called as ``checkpoint(self,
        rec, k, n_out)`` after output k is recorded (``checkpoint.Checkpointer``)."""
        from .profiles import ProfileRecorder

        prm = self.params
        t_end = prm.t_end if t_end is None else t_end
        interval = prm.output_interval if output_interval is None else output_interval
        n_out = int(round(t_end / interval))
        self._checkpoint = checkpoint
        # the step's kernels compile or load in the initial record and the first step: one
        # process at a time (compile_lock.py); released after the first step, or on an error.
        # Then the objects made so far are frozen out of the cyclic garbage collector's scans
        # (long_lived_frozen) for the time loop.
        with long_lived_frozen() as freeze, contextlib.ExitStack() as first_step:
            first_step.callback(freeze)
            first_step.enter_context(compile_lock())
            rec = recorder
            if rec is None:
                rec = ProfileRecorder(self)
                rec.record(self, ppe_mean=0.0, dt=0.0)
            wall0 = self._wall0 = _time.perf_counter()
            self._first_step_end = None  # (wall clock, step count) after this run's first step
            self._advance(rec, t_end, interval, n_out, max_steps, wall0, first_step)
        # the first step compiles or loads the step's kernels (and, on a cold cache, another
        # process may wait for it): the sustained rate and the phase times leave it out
        self.wall_time, self.first_step_time, self.timed_steps = self._elapsed(
            _time.perf_counter())
        return rec

    def _elapsed(self, now):
        """(wall time, first-step time, steps after the first) of the time loop up to ``now``,
        the parts of a restored run before its checkpoint (``_elapsed_before``) included."""
        w0, f0, s0 = getattr(self, "_elapsed_before", (0.0, 0.0, 0))
        w1, n1 = self._first_step_end or (now, self.step_count)
        return w0 + now - self._wall0, f0 + w1 - self._wall0, s0 + self.step_count - n1

    def _advance(self, rec, t_end, interval, n_out, max_steps, wall0, first_step):
        """run()'s loop over output intervals (after the last one recorded in ``rec``); closes
        ``first_step`` after the first step."""
        last_print = wall0
        self._eta_start = None  # (wall clock, step count, time) after the first step
        for k in range(len(rec.times), n_out + 1):
            dt, steps, nsub = self.choose_dt(interval)
            self.dt_used.append(dt)
            self.nsub_used.append(nsub)
            it0 = len(self.ppe_iters)
            t_target = k * interval
            left, halvings = steps, 0
            while left > 0:
                try:
                    self.step(dt, nsub)
                except StepRejected as err:
                    # a burst: redo the step, and the rest of this interval, with dt halved
                    halvings += 1
                    if halvings > self.scheme.step_retries:
                        raise SimulationError(
                            f"{err} (and still after halving dt {halvings - 1} times: "
                            f"step_retries = {self.scheme.step_retries})") from None
                    span = left * dt
                    left *= 2
                    dt = span / left
                    nsub = max(1, math.ceil(nsub / 2))
                    self.steps_rejected += 1
                    self.dt_used.append(dt)
                    continue
                left -= 1
                if self._first_step_end is None:
                    first_step.close()
                    self._first_step_end = (_time.perf_counter(), self.step_count)
                    self._eta_start = (*self._first_step_end, self.time)
                    # phases: the later steps (and those of a restored run before its checkpoint)
                    self.timers = dict(getattr(self, "_timers_before", None)
                                       or dict.fromkeys(self.timers, 0.0))
                if max_steps is not None and self.step_count >= max_steps:
                    break
            self.time = t_target if max_steps is None else self.time
            t0 = _time.perf_counter()
            rec.record(self, ppe_mean=float(np.mean(self.ppe_iters[it0:])) if len(self.ppe_iters) > it0 else 0.0, dt=dt)
            if self.snapshots is not None:
                self.snapshots.on_output(self)
            self.timers["output"] += _time.perf_counter() - t0
            if self._checkpoint is not None and max_steps is None:
                self._checkpoint(self, rec, k, n_out)
            if max_steps is not None and self.step_count >= max_steps:
                break
            now = _time.perf_counter()
            if self.progress and (now - last_print > PROGRESS_EVERY or k == n_out):
                print(f"[mpsflow] t = {self.time:.4g} / {t_end:g} s, step {self.step_count}, "
                      f"{self._progress_rate(now, t_end)}", file=sys.stderr, flush=True)
                last_print = now

    def _progress_rate(self, now, t_end):
        """The progress line's speed and time left, from the steps after the first (which
        compiles or loads the kernels, so it would count the compile as running speed)."""
        if self._eta_start is None:
            return "time left: estimated after the first steps"
        w1, n1, t1 = self._eta_start
        if now <= w1 or self.time <= t1:
            return "time left: estimated after the first steps"
        rate = (self.step_count - n1) / (now - w1)
        left = (now - w1) * (t_end - self.time) / (self.time - t1)
        return f"{rate:.0f} steps/s, about {left:.0f} s left"

    def stats(self):
        it = np.asarray(self.ppe_iters) if self.ppe_iters else np.zeros(1)
        out = dict(self.layout.counts)
        out.update(
            steps=self.step_count,
            dt_min=float(min(self.dt_used)) if self.dt_used else 0.0,
            dt_max=float(max(self.dt_used)) if self.dt_used else 0.0,
            viscous_substeps_max=int(self.substeps_max),
            ppe_iterations_mean=float(it.mean()),
            ppe_iterations_max=int(it.max()),
            neighbour_rebuilds=self.rebuilds,
            neighbour_resorts=self.resorts,
            steps_rejected=self.steps_rejected,
            wall_time_s=float(getattr(self, "wall_time", 0.0)),
            first_step_s=float(getattr(self, "first_step_time", 0.0)),
            n0=self.lc.n0, lambda_m2=self.lc.lam, re_m=self.re,
        )
        n_part = self.x.size
        steps = getattr(self, "timed_steps", 0)
        wall = out["wall_time_s"] - out["first_step_s"]
        if steps > 0 and wall > 0:  # sustained: the steps after the first (see run())
            out["particle_steps_per_s"] = n_part * steps / wall
        return out
