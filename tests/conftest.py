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


def _ppe_system(case="falling_film", spacing=5e-4, perturbation=0.1):
    """The PPE of one step of a perturbed run: (sim, row, nrow, indptr, indices, data, rhs),
    the matrix in CSR form (``reference.assemble_ppe``)."""
    from mpsflow import operators, ppe, reference
    from mpsflow.scheme import RunParams, Scheme
    from mpsflow.solver import Simulation

    sim = Simulation(RunParams(case=case, spacing=spacing, perturbation=perturbation, seed=2),
                     Scheme())
    dt = 1e-4
    sim.step(dt)
    row, nrow = ppe.unknown_rows(sim.kind, sim.surface)
    ps, pe, pj, _, _, _, w, _ = operators.active_pairs(sim.x, sim.y, sim.kind, sim.start,
                                                       sim.nbr, sim.re, sim.Lx)
    ip, ind, dat = reference.assemble_ppe(ps, pe, pj, w, sim.kind, row, nrow,
                                         sim.lc.laplacian_coef,
                                         sim.scheme.compressibility * 1000 / dt**2)
    rhs = ppe.ppe_source(sim.pnd, np.zeros(sim.x.size), row, nrow, sim.lc.n0, dt, 1000.0,
                              0.2, False, 0.0)
    return sim, row, nrow, ip, ind, dat, rhs


@pytest.fixture
def ppe_system():
    """``_ppe_system``: (case, spacing, perturbation) -> the PPE of one step."""
    return _ppe_system
