"""The benchmarks' yardstick, and their record of figures (``results.csv``).

A figure in ns per particle-step says as much about the host as about the code: the same code
costs twice as much on one x86 host as on another, and a shared host drifts by tens of per cent
within an hour.  So each benchmark also times, in the same process, a reference kernel: a plain
numba pass over the neighbour pairs of the lattice of the case measured (the paper case:
Poiseuille, l0 = 0.2 mm, 12 mm box; pairs within r_e = 2.1 l0 at the initial positions,
periodic in x), for each particle the sum over its neighbours
of (u_j - u_i) w_ij from a CSR neighbour list, w = r_e / r - 1.  A figure divided by it, the
"cost in pair passes per particle-step", compares across machines.

Both are CPU times of the benchmark's process (``time.process_time``), not wall times: on a
host shared with other work a process is descheduled now and then, which stretches a wall
time by up to the number of runnable processes per core (a pass of 10.3 CPU-ns per particle
read 18.6 wall-ns in the median of long blocks at a load average of 6 on 2 cores), and the
CPU time does not see that.  What it does see (caches and memory bandwidth shared with the
other work, clock changes) the reference kernel, timed between the benchmark's blocks,
shares.

``record`` writes the figures with host and commit to ``benchmarks/results.csv``: one row per
host, commit, benchmark, case and figure; a rerun on the same host and commit keeps, figure by
figure, the row of the lower cost in ns (other load only ever slows a run down), with the
reference timed in that run.
"""
from __future__ import annotations

import csv
import datetime as _dt
import io
import time
from pathlib import Path

import numpy as np
from numba import njit

RESULTS = Path(__file__).resolve().parent / "results.csv"
COLUMNS = ("host", "commit", "date", "benchmark", "case", "figure", "ns_per_particle",
           "pair_pass_ns", "pair_passes")
KEY = ("host", "commit", "benchmark", "case", "figure")


def lattice_pairs(x, y, Lx, re):
    """CSR neighbour list (start, nbr, w) of the particles at (x, y) within ``re`` of each
    other, periodic in x with period ``Lx``; each row in index order."""
    from scipy.spatial import cKDTree

    x = np.mod(x, Lx)
    ghost_lo, ghost_hi = np.flatnonzero(x < re), np.flatnonzero(x > Lx - re)
    src = np.concatenate([np.arange(x.size), ghost_lo, ghost_hi])  # original of each point
    gx = np.concatenate([x, x[ghost_lo] + Lx, x[ghost_hi] - Lx])
    near = cKDTree(np.c_[x, y]).sparse_distance_matrix(
        cKDTree(np.c_[gx, y[src]]), re, output_type="coo_matrix")
    keep = (near.data > 0.0) & (near.data < re)
    i, j, r = near.row[keep], src[near.col[keep]], near.data[keep]
    order = np.lexsort((j, i))
    i, j, r = i[order], j[order], r[order]
    start = np.zeros(x.size + 1, dtype=np.int64)
    np.cumsum(np.bincount(i, minlength=x.size), out=start[1:])
    return start, j.astype(np.int32), re / r - 1.0


@njit
def pair_pass(start, nbr, w, u, out):
    """out_i = sum over the neighbours j of i of (u_j - u_i) w_ij."""
    for i in range(start.shape[0] - 1):
        ui = u[i]
        s = 0.0
        for k in range(start[i], start[i + 1]):
            s += (u[nbr[k]] - ui) * w[k]
        out[i] = s


class PairPass:
    """The reference kernel on the lattice of a case (``RunParams`` keywords; default the paper
    case), built once per process."""

    def __init__(self, **params):
        from mpsflow.scheme import RunParams, Scheme
        from mpsflow.solver import Simulation

        prm = dict(case="poiseuille", angle=5.0, spacing=0.0002, periodic_length=0.012,
                   t_end=1.0, output_interval=0.01) | params
        sim = Simulation(RunParams(**prm), Scheme())
        self.start, self.nbr, self.w = lattice_pairs(sim.x, sim.y, sim.Lx, sim.re)
        self.n = sim.x.size
        self.u = np.random.default_rng(0).standard_normal(self.n)
        self.out = np.empty(self.n)
        self.pairs_per_particle = self.nbr.size / self.n
        self.best = float("inf")
        self.time(calls=5, repeats=1)  # compile
        self.best = float("inf")

    def time(self, calls=200, repeats=5):
        """Best of ``repeats`` blocks of ``calls`` passes, in CPU ns per particle
        (``time.process_time``); the best over every call of this method so far."""
        a = (self.start, self.nbr, self.w, self.u, self.out)
        for _ in range(repeats):
            t0 = time.process_time()
            for _ in range(calls):
                pair_pass(*a)
            self.best = min(self.best, (time.process_time() - t0) / calls / self.n * 1e9)
        return self.best


def codegen_label():
    """`` NUMBA_CPU_NAME=...`` (and features) when the kernels are compiled for another
    processor than the host, for the case label of a row; else empty."""
    import os

    return "".join(f" {k}={os.environ[k]}" for k in ("NUMBA_CPU_NAME", "NUMBA_CPU_FEATURES")
                   if os.environ.get(k) is not None)


def record(rows, benchmark, commit, host):
    """Put ``rows`` (dicts with case, figure, ns_per_particle, pair_pass_ns) into
    ``results.csv`` for this host and commit (``mpsflow.io.git_commit``, shortened); where a
    row repeats one there, the lower cost stays."""
    from mpsflow.io import write_text_atomic

    date = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
    commit = commit[:12] + ("-dirty" if commit.endswith("-dirty") else "")
    new = [{"host": host, "commit": commit, "date": date, "benchmark": benchmark,
            "case": r["case"], "figure": r["figure"],
            "ns_per_particle": f"{r['ns_per_particle']:.1f}",
            "pair_pass_ns": f"{r['pair_pass_ns']:.2f}",
            "pair_passes": f"{r['ns_per_particle'] / r['pair_pass_ns']:.2f}"} for r in rows]
    rows = {}
    if RESULTS.exists():
        with open(RESULTS, newline="") as fh:
            rows = {tuple(r[k] for k in KEY): r for r in csv.DictReader(fh)}
    for r in new:  # a repeat keeps the lower cost: other load only ever slows a run down
        k = tuple(r[c] for c in KEY)
        if k not in rows or float(r["ns_per_particle"]) < float(rows[k]["ns_per_particle"]):
            rows[k] = r
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=COLUMNS, lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows.values())
    write_text_atomic(buf.getvalue(), RESULTS)
    return RESULTS
