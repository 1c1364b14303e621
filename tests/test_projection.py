"""projection.py: the PPE start's projection onto past corrections (Fischer 1998)."""
import numpy as np
import pytest
import scipy.sparse as sp

from mpsflow import projection, sparse
from mpsflow.scheme import PROJECTION_MAX, ConfigError, RunParams, Scheme
from mpsflow.solver import Simulation


def _spd_ell(n, seed):
    """A random SPD matrix in ELL form with its diagonal first (a 1-D Laplacian with random
    positive weights plus a positive diagonal), and the same matrix in CSR."""
    rng = np.random.default_rng(seed)
    w = rng.uniform(0.5, 2.0, n - 1)
    A = sp.diags([-w, -w], [-1, 1], shape=(n, n)).tocsr()
    A = A + sp.diags(np.r_[w, 0] + np.r_[0, w] + rng.uniform(0.01, 0.1, n))
    A = A.tocsr()
    A.sort_indices()
    ip = A.indptr.astype(np.int64)
    ind = A.indices.astype(np.int32).copy()
    dat = A.data.copy()
    for i in range(n):  # diagonal first, as the PPE's rows store it
        a, b = ip[i], ip[i + 1]
        k = a + int(np.flatnonzero(ind[a:b] == i)[0])
        ind[[a, k]], dat[[a, k]] = ind[[k, a]], dat[[k, a]]
    cols, vals = sparse.csr_to_ell(ip, ind, dat)
    return A, cols, vals


def _history(A, D, n_particles, row):
    """dhist / rhist holding the corrections D (rows x k) with their exact residuals A D, and
    the state (all k stored)."""
    k = D.shape[1]
    dhist = np.zeros((n_particles, k))
    rhist = np.zeros((n_particles, k))
    mine = row >= 0
    dhist[mine] = D[row[mine]]
    rhist[mine] = (A @ D)[row[mine]]
    return dhist, rhist, np.array([k, 0], dtype=np.int64)


@pytest.mark.parametrize("m", [1, 2, 4, 6])
def test_solve_small_solves_an_spd_system(m):
    rng = np.random.default_rng(m)
    B = rng.normal(size=(m, m))
    H = B @ B.T + m * np.eye(m)
    f = rng.normal(size=m)
    np.testing.assert_allclose(projection.solve_small(H, f), np.linalg.solve(H, f), rtol=1e-12)


def test_solve_small_leaves_out_a_repeated_direction():
    """Two equal corrections give a singular Gram matrix: the second adds nothing, and the
    solution of the first alone comes out, with no inf or nan."""
    H = np.array([[4.0, 4.0], [4.0, 4.0]])
    f = np.array([2.0, 2.0])
    c = projection.solve_small(H, f)
    assert np.all(np.isfinite(c))
    np.testing.assert_allclose(H @ c, f, rtol=1e-12)
    np.testing.assert_allclose(c, [0.5, 0.0], rtol=1e-12)


def test_a_correction_in_the_span_is_found_exactly():
    """When the start's error lies in the span of the stored corrections (with their exact
    residuals), the projected start is the solution."""
    n, k = 40, 3
    A, cols, vals = _spd_ell(n, 1)
    rng = np.random.default_rng(2)
    D = rng.normal(size=(n, k))
    x_true = rng.normal(size=n)
    b = A @ x_true
    x = x_true - D @ np.array([0.7, -1.2, 0.3])
    row = np.arange(n, dtype=np.int64)
    dhist, rhist, state = _history(A, D, n, row)
    x0, r0 = projection.project_start(x, cols, vals, b, row, dhist, rhist, state)
    np.testing.assert_allclose(x, x_true, rtol=1e-10, atol=1e-10 * np.abs(x_true).max())
    np.testing.assert_allclose(r0, b - A @ x0, rtol=1e-12, atol=1e-12 * np.abs(b).max())


def test_the_projection_never_raises_the_a_norm_error():
    """With exact residuals the move is the Galerkin projection: the A-norm error of the start
    does not grow, whatever the stored directions, and it falls unless they are A-orthogonal
    to the error.  Rows belong to particles in another order (and some particles have none)."""
    n, k = 60, 4
    A, cols, vals = _spd_ell(n, 3)
    rng = np.random.default_rng(4)
    x_true = rng.normal(size=n)
    b = A @ x_true
    n_particles = n + 5
    row = np.full(n_particles, -1, dtype=np.int64)
    row[rng.permutation(n_particles)[:n]] = np.arange(n)
    for trial in range(5):
        D = rng.normal(size=(n, k))
        x = x_true + rng.normal(size=n)
        before = (x - x_true) @ A @ (x - x_true)
        dhist, rhist, state = _history(A, D, n_particles, row)
        projection.project_start(x, cols, vals, b, row, dhist, rhist, state)
        after = (x - x_true) @ A @ (x - x_true)
        assert after < before


def test_no_history_leaves_the_start_alone():
    n = 20
    A, cols, vals = _spd_ell(n, 5)
    b = np.ones(n)
    row = np.arange(n, dtype=np.int64)
    x = np.linspace(0.0, 1.0, n)
    keep = x.copy()
    none = np.zeros((n, 0))
    x0, r0 = projection.project_start(x, cols, vals, b, row, none, none,
                                      np.zeros(2, np.int64))
    assert x0.size == 0 and r0.size == 0 and np.array_equal(x, keep)
    empty = np.zeros((n, 3))
    x0, r0 = projection.project_start(x, cols, vals, b, row, empty, empty,
                                      np.zeros(2, np.int64))
    assert np.array_equal(x, keep) and np.array_equal(x0, keep)  # nothing stored yet


def test_push_correction_keeps_the_newest_corrections_in_a_ring():
    n_particles, k = 6, 3
    row = np.array([0, -1, 1, 2, -1, 3], dtype=np.int64)
    dhist, rhist = np.full((n_particles, k), np.nan), np.full((n_particles, k), np.nan)
    state = np.zeros(2, dtype=np.int64)
    for step in range(k + 2):
        x = np.full(4, step + 1.0)
        x0 = np.zeros(4)
        r0 = np.full(4, -(step + 1.0))
        projection.push_correction(x, x0, r0, row, dhist, rhist, state)
    assert list(state) == [k, (k + 2) % k]
    assert np.array_equal(dhist[row >= 0], np.tile([4.0, 5.0, 3.0], (4, 1)))
    assert np.array_equal(rhist[row >= 0], -np.tile([4.0, 5.0, 3.0], (4, 1)))
    assert np.all(dhist[row < 0] == 0.0) and np.all(rhist[row < 0] == 0.0)
    projection.forget(dhist, rhist, state)
    assert list(state) == [0, 0] and not dhist.any() and not rhist.any()


@pytest.mark.parametrize("k", range(1, PROJECTION_MAX + 1))
def test_every_history_length_projects_alike(k):
    """Each column count has a kernel of its own (``projection._projection_kernel``): each sums
    the Gram matrix of its columns as numpy does, and moves the start by the solution."""
    n = 30
    rng = np.random.default_rng(k)
    row = np.arange(n + 3, dtype=np.int64) - 3  # three particles without a row
    dhist, rhist = rng.normal(size=(n + 3, k)), rng.normal(size=(n + 3, k))
    rhist[3:] += 3.0 * dhist[3:]  # a Gram matrix near the SPD one of exact residuals
    r0 = rng.normal(size=n)
    x = np.zeros(n)
    H, f = projection.project(row, dhist, rhist, r0, x)
    D, R = dhist[3:], rhist[3:]
    np.testing.assert_allclose(H, 0.5 * (D.T @ R + R.T @ D), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(f, D.T @ r0, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(x, D @ np.linalg.solve(H, f), rtol=1e-8, atol=1e-10)


@pytest.mark.parametrize("bad", [-1, PROJECTION_MAX + 1, 2.5, True, "four"])
def test_ppe_projection_refuses_what_it_cannot_do(bad):
    with pytest.raises(ConfigError, match=r"ppe_projection=.* must be an integer in 0\.\.8"):
        Scheme(ppe_projection=bad)


@pytest.mark.parametrize("solver", ["amg", "jacobi"])
def test_projected_start_saves_iterations_not_accuracy(solver):
    """The projection changes where CG starts, not what it converges to: 300 steps of the
    0.5 mm channel at 2 deg give the same flow with and without it, within the PPE tolerance's
    reach (1e-6 of the velocity), and the solves after the first 100 steps take fewer
    iterations with it."""
    prm = RunParams(case="poiseuille", angle=2.0, spacing=5e-4)
    sims = {}
    for k in (0, 4):
        sim = Simulation(prm, Scheme(ppe_solver=solver, ppe_projection=k))
        dt, _, nsub = sim.choose_dt(0.01)
        for _ in range(300):
            sim.step(dt, nsub)
        sims[k] = sim
    a, b = sims[0], sims[4]
    ua, ub = a.u[np.argsort(a.ids)], b.u[np.argsort(b.ids)]
    assert np.abs(ua - ub).max() <= 1e-6 * np.abs(ua).max()
    assert np.mean(b.ppe_iters[100:]) < 0.8 * np.mean(a.ppe_iters[100:])
    assert a._dhist.shape == (a.x.size, 0) and b._dhist.shape == (b.x.size, 4)
    assert list(b._proj_state) == [4, 300 % 4]


def test_projection_history_restarts_with_a_new_dt_and_after_a_rejected_step():
    from mpsflow.solver import StepRejected

    prm = RunParams(case="poiseuille", angle=5.0, spacing=1e-3)
    sim = Simulation(prm, Scheme())
    for _ in range(5):
        sim.step(1e-4)
    assert sim._proj_state[0] == 4
    sim.step(5e-5)
    assert sim._proj_state[0] == 1  # the old dt's corrections are not used

    def burst(dt, nsub):
        raise StepRejected("burst")

    step, sim._step = sim._step, burst
    with pytest.raises(StepRejected):
        sim.step(5e-5)
    sim._step = step
    assert sim._proj_state[0] == 0 and not sim._dhist.any() and not sim._rhist.any()
