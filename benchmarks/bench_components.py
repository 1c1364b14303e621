"""Time per particle of each compiled component of one MPS step, on a frozen state.

Runs the paper case (Poiseuille, 0.2 mm, 12 mm box, paper scheme) for ``--warmup`` steps, then
times each component of the next step on copies of that state, best of ``--repeats`` blocks
(CPU time of this one-thread process, so other load on the host does not stretch it):
the viscous stage (operator build + explicit sub-steps, each also alone), the provisional pair
pass, PND, PPE assembly, the PPE's start (its extrapolation and projection), the
AMG-preconditioned CG solve and one of its V-cycles (and one on a hierarchy set up on this
step's matrix, with its smoothed coarse levels thinned as in production and not), the correction
and its gradient, and the whole step.  Each figure is also given in pair passes
(``pair_pass.py``: the reference kernel, timed in this process between the components), and the
figures go to ``benchmarks/results.csv`` with the host and commit.

    python benchmarks/bench_components.py
    python benchmarks/bench_components.py --set gradient=corrected --warmup 300
    python benchmarks/bench_components.py --angle 15
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--angle", type=float, default=5.0, help="inclination in degrees")
    ap.add_argument("--warmup", type=int, default=1000)
    ap.add_argument("--calls", type=int, default=100, help="calls per timed block")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="scheme option (as for mpsflow simulate)")
    a = ap.parse_args()
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    import numpy as np

    from pair_pass import PairPass, codegen_label, record

    from mpsflow import jit, linsolve, operators, ppe, projection, sparse, stepper, viscosity
    from mpsflow.io import git_commit, host_description
    from mpsflow.scheme import RunParams, Scheme
    from mpsflow.solver import Simulation

    host = host_description()
    print(f"host: {host}")
    ref = PairPass()

    prm = RunParams(case="poiseuille", angle=a.angle, spacing=0.0002, periodic_length=0.012,
                    t_end=1.0, output_interval=0.01)
    s = Simulation(prm, Scheme.from_dict(dict(kv.split("=", 1) for kv in a.set)))
    dt, _, nsub = s.choose_dt(0.01)
    for _ in range(a.warmup):
        s.step(dt, nsub)
    n = s.x.size
    saved = {k: getattr(s, k).copy() for k in ("x", "y", "u", "v", "p", "surface", "_h1", "_h2",
                                               "_dhist", "_rhist", "_proj_state")}
    avail = s._guess_avail

    def reset():
        for k, v in saved.items():
            np.copyto(getattr(s, k), v)
        s._guess_avail = avail  # the PPE's start extrapolates the saved pressure history

    def timed(name, fn, restore=False):
        if restore:
            reset()
        fn()
        best = float("inf")
        for _ in range(a.repeats):
            total = 0.0
            for _ in range(a.calls):
                if restore:
                    reset()
                t0 = time.process_time()
                fn()
                total += time.process_time() - t0
            best = min(best, total / a.calls)
            ref.time(calls=20, repeats=1)  # the reference, between the blocks
        figures[name] = best / n * 1e9
        print(f"{name:34s} {figures[name]:8.1f} ns per particle", flush=True)

    step_groups = s._groups(dt, nsub)  # the step kernels' argument groups (stepper.py)
    P, N, G, L, O, S, W, V = step_groups
    out, figures = {}, {}
    ref.time()

    def predict():
        out["p"] = stepper.predict(*step_groups)

    print(f"paper case at {a.angle:g} deg, {n} particles, {nsub} viscous sub-steps, "
          f"after {a.warmup} steps")
    timed("predict (viscous .. PPE assembly)", predict, restore=True)
    timed("  viscous stage", lambda: viscosity.viscous_stage(P, N, G, L, O, S, s.surface, V),
          restore=True)
    timed("    viscous operator build", lambda: s.viscous_operator())
    if s.lap_mode == operators.LAP_ORIGINAL and s.scheme.viscosity == "explicit":
        build = lambda: viscosity.viscous_groups_eq6(  # noqa: E731 (the parallel step's builder)
            s.x, s.y, s.kind, s.start, s.nbr, s.re, s.Lx, s.lap_coef, s.plane, s.normal,
            s.wall_mode, s.l0)
        timed("    Eq. 6 rows grouped by width", build)
        if not jit.PARALLEL:  # the serial step's builder (viscosity.viscous_groups_eq6_kept)
            timed("    the same, groups kept", lambda: (
                viscosity.viscous_groups_eq6_kept(s.x, s.y, s.kind, s.start, s.nbr, s.re, s.Lx,
                                                 s.lap_coef, s.plane, s.normal, s.wall_mode,
                                                 s.l0, s._vgroups)))
        fidx, groups, vd = build()
        uf, vf = s.u[fidx], s.v[fidx]
        timed(f"    {nsub} explicit sub-steps", lambda: viscosity.explicit_viscous_substeps_grouped(
            groups, vd, uf.copy(), vf.copy(), prm.nu, dt / nsub, nsub, s.fx, s.fy))
    reset()
    predict()
    pairs, row, nrow, cols, vals, counts, rhs, _, _ = out["p"]
    ps, pe, pj, dx, dy, _, _, f = pairs
    pnd, count = np.empty(s.x.size), np.empty(s.x.size)
    timed("  provisional pair pass and PND", lambda: operators.pair_geometry(  # as predict runs it
        s.x, s.y, s.kind, s.start, s.nbr, s.re, s.Lx, s.scheme.collision, pnd, count))
    w = operators.pair_geometry(s.x, s.y, s.kind, s.start, s.nbr, s.re, s.Lx, False, pnd,
                                count)[6]
    timed("  PPE assembly", lambda: ppe.assemble_ppe_ell(
        ps, pe, pj, w, s.kind, row, nrow, s.lc.laplacian_coef, 1.0))
    def start():  # the production start: extrapolation, then its projection (projection.py)
        x = ppe.guess_rows(s.p, saved["_h1"].copy(), saved["_h2"].copy(), s._guess_order_now(),
                           row, nrow)
        projection.project_start(x, cols, vals, rhs, row, saved["_dhist"], saved["_rhist"],
                                 saved["_proj_state"])
        return x

    sol0 = start()
    key = ppe.row_keys(row, nrow, s.ids)

    def solve():
        x = sol0.copy()
        out["it"] = s._amg.solve_ell(key, cols, vals, counts, rhs, x, s.scheme.ppe_rtol,
                                     s.scheme.ppe_maxiter)
        out["x"] = x

    timed("PPE start (extrapolation, projection)", start)
    timed("PPE solve (CG + AMG)", solve)
    print(f"  iterations {out['it'][0]}, relative residual {out['it'][1]:.2e}")
    if not s._use_jacobi and s._amg.hierarchies:
        h = s._amg.hierarchies[0]
        fine = h.fine_level(cols, vals)
        z = np.empty(nrow)
        timed(f"  one V-cycle ({h.levels} levels)",
              lambda: linsolve._vcycle(fine, h.lv, h.coarse_inv, rhs, z))
        # a hierarchy set up on this matrix, its smoothed coarse levels thinned (production) and
        # not (linsolve.COARSE_DROP): the two set-ups differ in that alone
        csr = sparse.ell_to_csr(cols, vals, counts)
        for label, drop in (("  one V-cycle, fresh hierarchy", linsolve.COARSE_DROP),
                            ("  the same, levels not thinned", 0.0)):
            hf = linsolve._Hierarchy(key, *csr, "rs", s._amg.max_coarse, coarse_drop=drop)
            fine_f = hf.fine_level(cols, vals)
            timed(label, lambda: linsolve._vcycle(fine_f, hf.lv, hf.coarse_inv, rhs, z))
    b = s._buf
    timed("correction", lambda: stepper.correct(out["x"], row, pairs, P, G, L, O, S, W),
          restore=True)
    timed("  gradient", lambda: operators.gradient(
        ps, pe, pj, dx, dy, f, s.p, s.kind, s.d_over_n0, s.grad_mode, b["gx"], b["gy"]))
    timed("whole step", lambda: s.step(dt, nsub), restore=True)
    ref.time()
    print(f"\nreference pair pass ({ref.pairs_per_particle:.1f} pairs per particle): "
          f"{ref.best:.2f} ns per particle (best of the blocks between the components)")
    for name, ns in figures.items():
        print(f"{name:34s} {ns / ref.best:8.2f} pair passes")
    f = {k.strip().split(" (")[0]: v for k, v in figures.items()}
    vc = next((v for k, v in f.items() if k.startswith("one V-cycle")), None)
    if vc is not None:
        print(f"one V-cycle / viscous stage: {vc / f['viscous stage']:.2f}")
    ppe_phase = f["PPE start"] + f["PPE solve"]  # what a run's 'ppe_solve' phase holds
    print(f"PPE start and solve / whole step: {ppe_phase / f['whole step']:.2f}; whole step: "
          f"{f['whole step'] / ref.best:.1f} pair passes per particle-step")
    case = (f"poiseuille {a.angle:g} deg 0.2 mm" + "".join(f" {kv}" for kv in a.set)
            + codegen_label())
    path = record([dict(case=case, figure=k.strip(), ns_per_particle=v, pair_pass_ns=ref.best)
                   for k, v in figures.items()], "bench_components",
                  git_commit(Path(jit.__file__).parent), host)
    print(f"recorded in {path}")


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parent))  # pair_pass
    main()
