import numpy as np
import pytest
import scipy.sparse as sp

from mpsflow import operators, pressure
from mpsflow.kernels import FLUID
from mpsflow.linsolve import AMGSolver
from mpsflow.scheme import RunParams, Scheme
from mpsflow.solver import Simulation


def _system(case="falling_film", spacing=5e-4, perturbation=0.1):
    sim = Simulation(RunParams(case=case, spacing=spacing, perturbation=perturbation, seed=2),
                     Scheme())
    dt = 1e-4
    sim.step(dt)
    row, nrow = pressure.unknown_rows(sim.kind, sim.surface)
    ps, pe, pj, _, _, _, w, _ = operators.active_pairs(sim.x, sim.y, sim.kind, sim.start,
                                                       sim.nbr, sim.re, sim.Lx)
    ip, ind, dat = pressure.assemble_ppe(ps, pe, pj, w, sim.kind, row, nrow,
                                         sim.lc.laplacian_coef,
                                         sim.scheme.compressibility * 1000 / dt**2)
    rhs = pressure.ppe_source(sim.pnd, np.zeros(sim.x.size), row, nrow, sim.lc.n0, dt, 1000.0,
                              0.2, False, 0.0)
    return sim, row, nrow, ip, ind, dat, rhs


@pytest.mark.parametrize("case", ["poiseuille", "falling_film"])
def test_ppe_matrix_is_symmetric_and_diagonally_dominant(case):
    sim, row, nrow, ip, ind, dat, rhs = _system(case)
    A = sp.csr_matrix((dat, ind, ip), shape=(nrow, nrow))
    assert abs(A - A.T).max() <= 1e-12 * abs(A).max()
    off = abs(A).sum(axis=1).A1 - A.diagonal()
    assert np.all(A.diagonal() >= off - 1e-9 * A.diagonal())
    # surface particles and dummies are not unknowns
    assert np.all(row[sim.surface] == -1)
    assert np.all(row[sim.kind == 2] == -1)


@pytest.mark.parametrize("solver", ["jacobi", "amg"])
def test_ppe_solvers_reach_tolerance(solver):
    sim, row, nrow, ip, ind, dat, rhs = _system("poiseuille", spacing=2.5e-4)
    A = sp.csr_matrix((dat, ind, ip), shape=(nrow, nrow))
    x = np.zeros(nrow)
    if solver == "jacobi":
        it, res = pressure.pcg(ip, ind, dat, rhs, x, 1e-10, 5000)
    else:
        it, res = AMGSolver().solve(row, ip, ind, dat, rhs, x, 1e-10, 500)
    assert res <= 1e-10
    assert np.linalg.norm(A @ x - rhs) <= 1.0001e-10 * np.linalg.norm(rhs)
    if solver == "amg":
        assert it < 40  # multigrid: iterations do not grow like the grid size


def test_amg_reuses_hierarchy_and_rebuilds_on_new_unknowns():
    sim, row, nrow, ip, ind, dat, rhs = _system("poiseuille", spacing=2.5e-4)
    import scipy.sparse as sp

    s = AMGSolver()
    key = sim.ids[pressure.row_owner(row, nrow)]
    x1 = np.zeros(nrow)
    it1, _ = s.solve(key, ip, ind, dat, rhs, x1, 1e-8, 500)
    s.solve(key, ip, ind, dat * 1.01, rhs, np.zeros(nrow), 1e-8, 500)
    assert s.setups == 1
    # the same particles in another order: the hierarchy is permuted, not rebuilt
    perm = np.random.default_rng(0).permutation(nrow)
    A = sp.csr_matrix((dat, ind, ip), shape=(nrow, nrow))[perm][:, perm]
    Ad = A.tolil()
    Ad = sp.csr_matrix(Ad)
    from mpsflow.linsolve import diag_first
    pp, pi, pd = diag_first(Ad)
    x2 = np.zeros(nrow)
    it2, res2 = s.solve(key[perm], pp, pi.astype(np.int32), pd, rhs[perm], x2, 1e-8, 500)
    assert s.setups == 1 and res2 <= 1e-8 and abs(it2 - it1) <= 1
    np.testing.assert_allclose(x2, x1[perm], rtol=1e-6, atol=1e-6 * np.abs(x1).max())
    # other particles: a new hierarchy
    key3 = key.copy(); key3[0] = key.max() + 1
    s.solve(key3, ip, ind, dat, rhs, np.zeros(nrow), 1e-8, 500)
    assert s.setups == 2


def test_implicit_viscous_matrix_is_spd():
    sim = Simulation(RunParams(case="poiseuille", spacing=1e-3, perturbation=0.1), Scheme())
    ps, pe, pj, _, _, r, w, _ = operators.active_pairs(sim.x, sim.y, sim.kind, sim.start,
                                                       sim.nbr, sim.re, sim.Lx)
    fidx, ip, ind, a, d = pressure.viscous_operator(
        ps, pe, pj, r, w, sim.y, sim.kind, sim.plane, sim.normal, sim.re, sim.lap_coef,
        sim.lap_mode, sim.wall_mode, sim.l0)
    mip, mind, mdat = pressure.implicit_viscous_matrix(ip, ind, a, d, 1e-3 * 1e-3)
    M = sp.csr_matrix((mdat, mind, mip), shape=(fidx.size,) * 2).toarray()
    np.testing.assert_allclose(M, M.T, rtol=0, atol=1e-12 * abs(M).max())
    assert np.linalg.eigvalsh(M).min() >= 1.0 - 1e-12
