"""linsolve.py: AMG-preconditioned CG, the hierarchy's reuse and rebuilds, its setup options."""
import numpy as np
import pytest
import scipy.sparse as sp

from mpsflow import ppe, sparse
from mpsflow.linsolve import AMGSolver


@pytest.mark.parametrize("solver", ["jacobi", "amg"])
def test_ppe_solvers_reach_tolerance(ppe_system, solver):
    sim, row, nrow, ip, ind, dat, rhs = ppe_system("poiseuille", spacing=2.5e-4)
    A = sp.csr_matrix((dat, ind, ip), shape=(nrow, nrow))
    x = np.zeros(nrow)
    if solver == "jacobi":
        it, res = sparse.pcg_ell(*sparse.csr_to_ell(ip, ind, dat), rhs, x, 1e-10, 5000)
    else:
        it, res = AMGSolver().solve(row, ip, ind, dat, rhs, x, 1e-10, 500)
    assert res <= 1e-10
    assert np.linalg.norm(A @ x - rhs) <= 1.0001e-10 * np.linalg.norm(rhs)
    if solver == "amg":
        assert it < 40  # multigrid: iterations do not grow like the grid size


def test_amg_reuses_hierarchy_and_rebuilds_on_new_unknowns(ppe_system):
    sim, row, nrow, ip, ind, dat, rhs = ppe_system("poiseuille", spacing=2.5e-4)
    import scipy.sparse as sp

    s = AMGSolver()
    key = ppe.row_keys(row, nrow, sim.ids)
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
    # one particle different (a flag flickering): the hierarchy is adapted, not rebuilt, and
    # the solve still reaches the tolerance
    key3 = key.copy(); key3[0] = key.max() + 1
    x3 = np.zeros(nrow)
    it3, res3 = s.solve(key3, ip, ind, dat, rhs, x3, 1e-8, 500)
    assert s.setups == 1 and res3 <= 1e-8
    # ...but a near set that persists gets its own setup after near_limit solves
    for _ in range(s.hierarchies[0].near_limit):
        s.solve(key3, ip, ind, dat, rhs, np.zeros(nrow), 1e-8, 500)
    assert s.setups == 2
    # more than adopt_fraction of the particles different: a new hierarchy at once
    key4 = key.copy(); key4[: nrow // 5] += key.max() + 10
    s.solve(key4, ip, ind, dat, rhs, np.zeros(nrow), 1e-8, 500)
    assert s.setups == 3
    # back to the first particles (in the cache): no setup, the setup's own prolongator
    it5, res5 = s.solve(key, ip, ind, dat, rhs, np.zeros(nrow), 1e-8, 500)
    assert s.setups == 3 and res5 <= 1e-8 and abs(it5 - it1) <= 1


def test_a_resorted_key_permutes_the_setups_transfers_to_the_last_bit(ppe_system):
    """A re-sorting (the same particles in another row order): P_0's rows and R_0's columns
    follow the particles, built from the setup's ELL arrays (``_permuted_transfer``), the
    arrays the CSR route (rows of the setup's P_0 taken in the new order, transposed) gives;
    the setup's own order gives back its own arrays."""
    from mpsflow import linsolve

    sim, row, nrow, ip, ind, dat, rhs = ppe_system("poiseuille", spacing=2.5e-4)
    key = ppe.row_keys(row, nrow, sim.ids)
    h = linsolve._Hierarchy(key, ip, ind, dat, "rs", 100)
    own = h._transfer0
    perm = np.random.default_rng(1).permutation(nrow)
    assert h.adopt(key[perm])
    via_csr = linsolve._transfer(h._setup_P0[perm].tocsr())
    assert len(h._transfer0) == len(via_csr) == 4
    for got, ref in zip(h._transfer0, via_csr):
        assert got.dtype == ref.dtype and got.shape == ref.shape
        assert np.array_equal(got, ref)
    assert h.adopt(key)
    for got, ref in zip(h._transfer0, own):
        assert np.array_equal(got, ref)


def test_amg_rebuilds_an_aged_hierarchy(ppe_system):
    """A hierarchy that needs rebuild_after iterations more than its first solve did is set up
    anew at the next solve; one that keeps its count is reused."""
    sim, row, nrow, ip, ind, dat, rhs = ppe_system("poiseuille", spacing=2.5e-4)
    key = ppe.row_keys(row, nrow, sim.ids)
    s = AMGSolver(rebuild_after=2)
    it1, _ = s.solve(key, ip, ind, dat, rhs, np.zeros(nrow), 1e-8, 500)
    it1b, _ = s.solve(key, ip, ind, dat, rhs, np.zeros(nrow), 1e-8, 500)
    assert it1b == it1 and s.setups == 1 and not s.hierarchies[0].stale
    # the same particles, a matrix the old coarse levels no longer fit: D A D, D log-normal
    d = np.exp(np.random.default_rng(3).normal(0.0, 0.7, nrow))
    rows = np.repeat(np.arange(nrow), np.diff(ip))
    dat2 = dat * d[rows] * d[ind]
    it2, res2 = s.solve(key, ip, ind, dat2, rhs, np.zeros(nrow), 1e-8, 500)
    assert res2 <= 1e-8 and it2 >= it1 + 2, "the test matrix did not age the hierarchy"
    assert s.setups == 1 and s.hierarchies[0].stale
    it3, res3 = s.solve(key, ip, ind, dat2, rhs, np.zeros(nrow), 1e-8, 500)
    assert s.setups == 2 and res3 <= 1e-8 and it3 < it2


def test_rs_setup_with_low_threshold_and_second_pass_converges_faster(ppe_system, monkeypatch):
    """The Ruge-Stueben settings (linsolve.RS_THETA, RS_SECOND_PASS) against pyamg's defaults
    (0.25, no second pass) on a disordered channel: fewer CG iterations to the same tolerance."""
    from mpsflow import linsolve

    sim, row, nrow, ip, ind, dat, rhs = ppe_system("poiseuille", spacing=2.5e-4)
    its = {}
    for name, theta, second in (("defaults", 0.25, False),
                                ("ours", linsolve.RS_THETA, linsolve.RS_SECOND_PASS)):
        monkeypatch.setattr(linsolve, "RS_THETA", theta)
        monkeypatch.setattr(linsolve, "RS_SECOND_PASS", second)
        x = np.zeros(nrow)
        it, res = AMGSolver().solve(row, ip, ind, dat, rhs, x, 1e-10, 500)
        assert res <= 1e-10
        its[name] = it
    assert its["ours"] < its["defaults"], its


def test_coarse_inverse_runs_on_one_blas_thread_and_restores_the_setting(monkeypatch):
    """linsolve.coarse_inverse limits BLAS to one thread while it runs (its bits then do not
    depend on OMP_NUM_THREADS) and gives the previous limit back afterwards, call after call."""
    from threadpoolctl import ThreadpoolController, threadpool_limits

    from mpsflow import linsolve

    def blas_threads():
        return [i["num_threads"] for i in ThreadpoolController().info()
                if i["user_api"] == "blas"]

    if not blas_threads():
        pytest.skip("numpy's BLAS is not one threadpoolctl can see")
    seen = []
    pinv = np.linalg.pinv

    def spy(a):
        seen.append(blas_threads())
        return pinv(a)

    monkeypatch.setattr(np.linalg, "pinv", spy)
    rng = np.random.default_rng(3)
    m = rng.standard_normal((12, 12))
    a = sp.csr_matrix(m @ m.T + 12 * np.eye(12))
    with threadpool_limits(limits=2, user_api="blas"):
        before = blas_threads()
        for _ in range(2):
            inv = linsolve.coarse_inverse(a)
            assert blas_threads() == before
    assert len(seen) == 2 and all(s and set(s) == {1} for s in seen)
    np.testing.assert_allclose(inv @ a.toarray(), np.eye(12), atol=1e-12)


def _galerkin_levels(ip, ind, dat, nrow):
    """pyamg's Ruge-Stueben hierarchy of the PPE (the production settings)."""
    import pyamg

    from mpsflow import linsolve

    A = sp.csr_matrix((dat.copy(), ind.copy(), ip.copy()), shape=(nrow, nrow))
    A.sort_indices()
    return pyamg.ruge_stuben_solver(A, max_coarse=100, keep=False,
                                    strength=("classical", {"theta": linsolve.RS_THETA}),
                                    CF=("RS", {"second_pass": linsolve.RS_SECOND_PASS})).levels


@pytest.mark.parametrize("case", ["poiseuille", "falling_film"])
def test_thinned_coarse_levels_keep_symmetry_row_sums_and_definiteness(ppe_system, case):
    """linsolve.thinned on the smoothed coarse levels of a disordered PPE: exactly the entries
    below COARSE_DROP sqrt(m_i m_j) go, into the diagonal, a symmetric choice; the row sums stay, its rows' diagonal dominance does not fall, and it stays positive definite."""
    from mpsflow.linsolve import COARSE_DROP, thinned

    sim, row, nrow, ip, ind, dat, rhs = ppe_system(case, spacing=2.5e-4)
    levels = _galerkin_levels(ip, ind, dat, nrow)
    assert len(levels) >= 3
    for lev in levels[1:-1]:
        A = lev.A.toarray()
        B = thinned(lev.A, COARSE_DROP).toarray()
        off = ~np.eye(A.shape[0], dtype=bool)
        m = np.where(off, np.abs(A), 0.0).max(axis=1)
        small = off & (np.abs(A) < COARSE_DROP * np.sqrt(np.outer(m, m)))
        assert small.sum() > 0.2 * (off & (A != 0)).sum()  # a real thinning
        assert np.all(B[small] == 0.0) and np.array_equal(B[off & ~small], A[off & ~small])
        np.testing.assert_allclose(np.diag(B), np.diag(A) + np.where(small, A, 0.0).sum(1),
                                   rtol=1e-13)
        assert np.array_equal(small, small.T)  # (pyamg's products are symmetric to rounding)
        scale = np.abs(A).sum(1)
        assert np.all(np.abs(B.sum(1) - A.sum(1)) <= 1e-13 * scale)
        margin = lambda M: np.diag(M) - np.where(off, np.abs(M), 0.0).sum(1)  # noqa: E731
        assert np.all(margin(B) >= margin(A) - 1e-13 * scale)
        lo_a, lo_b = np.linalg.eigvalsh(A)[0], np.linalg.eigvalsh(B)[0]
        assert lo_b > 0.9 * lo_a > 0.0, (lo_a, lo_b)


def test_thinned_hierarchy_stores_fewer_coarse_entries_for_the_same_iterations(ppe_system):
    """The production hierarchy (coarse levels thinned) against the same with the Galerkin
    levels as they are: a third fewer coarse ELL entries, the same CG iterations to 1e-10, and
    its V-cycle a symmetric positive definite preconditioner."""
    from mpsflow import linsolve

    sim, row, nrow, ip, ind, dat, rhs = ppe_system("poiseuille", spacing=2.5e-4)
    key = ppe.row_keys(row, nrow, sim.ids)
    its, entries = {}, {}
    for drop in (0.0, linsolve.COARSE_DROP):
        s = AMGSolver(coarse_drop=drop)
        x = np.zeros(nrow)
        its[drop], res = s.solve(key, ip, ind, dat, rhs, x, 1e-10, 500)
        assert res <= 1e-10
        h = s.hierarchies[0]
        ecols, evals, _, eoff, ewidth, voff = h.lv[:6]
        entries[drop] = int(np.count_nonzero(evals[: eoff[-2]]))  # the smoothed levels
    assert its[linsolve.COARSE_DROP] <= its[0.0], its
    assert entries[linsolve.COARSE_DROP] < 0.7 * entries[0.0], entries
    cols, vals = sparse.csr_to_ell(ip, ind, dat)
    fine = h.fine_level(cols, vals)
    rng = np.random.default_rng(5)
    u, v = rng.normal(size=nrow), rng.normal(size=nrow)
    Mu, Mv = np.empty(nrow), np.empty(nrow)
    linsolve._vcycle(fine, h.lv, h.coarse_inv, u, Mu)
    linsolve._vcycle(fine, h.lv, h.coarse_inv, v, Mv)
    assert abs(u @ Mv - v @ Mu) <= 1e-10 * abs(u @ Mv)
    assert u @ Mu > 0.0 and v @ Mv > 0.0


def test_a_solve_that_misses_the_tolerance_is_retried_on_galerkin_levels(ppe_system, monkeypatch):
    """solve_ell's retry (a hierarchy too poor for the tolerance) sets up with the coarse levels
    not thinned."""
    from mpsflow import linsolve

    sim, row, nrow, ip, ind, dat, rhs = ppe_system("poiseuille", spacing=2.5e-4)
    key = ppe.row_keys(row, nrow, sim.ids)
    drops = []
    real = linsolve._Hierarchy.__init__

    def spy(self, *a):
        drops.append(a[-1])
        real(self, *a)
    monkeypatch.setattr(linsolve._Hierarchy, "__init__", spy)
    s = AMGSolver()
    it, res = s.solve(key, ip, ind, dat, rhs, np.zeros(nrow), 1e-10, 2)  # 2 iterations: too few
    assert res > 1e-10 and drops == [linsolve.COARSE_DROP, 0.0]
