import numpy as np
import pytest

from mpsflow.kernels import FLUID, LatticeConstants
from mpsflow.neighbours import neighbour_list
from mpsflow.operators import active_pairs


class Lattice:
    """A square lattice periodic in x, ny rows; interior rows are >= 3 rows from the y-edges."""

    def __init__(self, nx=12, ny=12, l0=1e-3, re_factor=2.1, jitter=0.0, seed=1):
        self.l0 = l0
        self.Lx = nx * l0
        gx, gy = np.meshgrid((np.arange(nx) + 0.5) * l0, np.arange(ny) * l0, indexing="xy")
        self.x = gx.ravel().copy()
        self.y = gy.ravel().copy()
        if jitter:
            rng = np.random.default_rng(seed)
            self.x = np.mod(self.x + rng.uniform(-jitter, jitter, self.x.size) * l0, self.Lx)
            self.y = self.y + rng.uniform(-jitter, jitter, self.y.size) * l0
        self.kind = np.full(self.x.size, FLUID, dtype=np.int8)
        self.lc = LatticeConstants(l0, re_factor)
        self.re = self.lc.re
        self.start, self.nbr, _ = neighbour_list(self.x, self.y, self.kind, self.Lx, -3 * l0,
                                                 (ny + 2) * l0, self.re)
        self.pairs = active_pairs(self.x, self.y, self.kind, self.start, self.nbr, self.re,
                                  self.Lx)
        self.ps, self.pe, self.pj, self.dx, self.dy, self.r, self.w, self.f = self.pairs
        row = np.rint(gy.ravel() / l0)
        self.interior = (row >= 3) & (row <= ny - 4)


@pytest.fixture
def lattice():
    return Lattice()


@pytest.fixture
def jittered():
    return Lattice(jitter=0.1)


@pytest.fixture(scope="session")
def snapshot_runs(tmp_path_factory):
    """The 15 deg channel at 1 mm for 0.2 s (the particles re-sort by cell several times),
    written by `mpsflow simulate` with particle snapshots every 0.02 s ('with') and without
    ('without'): {name: path}."""
    from mpsflow.cli import main

    d = tmp_path_factory.mktemp("snapshots")
    base = ["simulate", "--case", "poiseuille", "--angle", "15", "--spacing", "0.001",
            "--t-end", "0.2", "--output-interval", "0.01", "--quiet"]
    paths = {"with": d / "with.nc", "without": d / "without.nc"}
    assert main(base + ["--snapshot-interval", "0.02", "--out", str(paths["with"])]) == 0
    assert main(base + ["--out", str(paths["without"])]) == 0
    return paths


@pytest.fixture(scope="session")
def synthetic_runs(tmp_path_factory):
    """Synthetic run files of both cases at 2 and 5 deg, 0.5 and 1 mm (workflow/synthetic.py)."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parent / "workflow"))
    from synthetic import synthetic_grid

    return synthetic_grid(tmp_path_factory.mktemp("synthetic_runs"))


@pytest.fixture(scope="session")
def synthetic_analyses(synthetic_runs):
    """``analysis.analyse_run`` of each synthetic run (snapshot at t_end, window half of it)."""
    from synthetic import GRID_T_END

    from mpsflow.analysis import analyse_run

    return {k: analyse_run(r, GRID_T_END[k[0]], GRID_T_END[k[0]] / 2)
            for k, r in synthetic_runs.items()}


def _ppe_system(case="falling_film", spacing=5e-4, perturbation=0.1):
    """The PPE of one step of a perturbed run: (sim, row, nrow, indptr, indices, data, rhs),
    the matrix in CSR form (``reference_operators.assemble_ppe``)."""
    from mpsflow import operators, ppe, reference_operators
    from mpsflow.scheme import RunParams, Scheme
    from mpsflow.solver import Simulation

    sim = Simulation(RunParams(case=case, spacing=spacing, perturbation=perturbation, seed=2),
                     Scheme())
    dt = 1e-4
    sim.step(dt)
    row, nrow = ppe.unknown_rows(sim.kind, sim.surface)
    ps, pe, pj, _, _, _, w, _ = operators.active_pairs(sim.x, sim.y, sim.kind, sim.start,
                                                       sim.nbr, sim.re, sim.Lx)
    ip, ind, dat = reference_operators.assemble_ppe(ps, pe, pj, w, sim.kind, row, nrow,
                                         sim.lc.laplacian_coef,
                                         sim.scheme.compressibility * 1000 / dt**2)
    rhs = ppe.ppe_source(sim.pnd, np.zeros(sim.x.size), row, nrow, sim.lc.n0, dt, 1000.0,
                              0.2, False, 0.0)
    return sim, row, nrow, ip, ind, dat, rhs


@pytest.fixture
def ppe_system():
    """``_ppe_system``: (case, spacing, perturbation) -> the PPE of one step."""
    return _ppe_system
