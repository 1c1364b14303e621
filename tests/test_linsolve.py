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
