"""sparse.py: the ELL and CSR forms and the Jacobi-preconditioned CG on them."""
import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from mpsflow import sparse


def _diag_first_csr(A):
    """(indptr, indices, data) of scipy CSR matrix A with each row's diagonal entry first."""
    A = A.tocsr()
    A.sort_indices()
    ip = A.indptr.astype(np.int64)
    ind, dat = A.indices.astype(np.int32), A.data.astype(np.float64)
    for r in range(A.shape[0]):
        a, b = ip[r], ip[r + 1]
        k = a + int(np.nonzero(ind[a:b] == r)[0][0])
        ind[[a, k]], dat[[a, k]] = ind[[k, a]], dat[[k, a]]
    return ip, ind, dat


def _random_spd(n, density, seed):
    """A random sparse SPD matrix of rows of different lengths (diagonally dominant)."""
    rng = np.random.default_rng(seed)
    B = sp.random(n, n, density=density, random_state=rng, format="csr")
    B = B + B.T
    return (B + sp.diags(np.asarray(abs(B).sum(axis=1)).ravel() + 1.0)).tocsr()


def test_ell_and_csr_round_trip_keeps_every_entry_in_order():
    A = _random_spd(60, 0.08, seed=1)
    ip, ind, dat = _diag_first_csr(A)
    cols, vals = sparse.csr_to_ell(ip, ind, dat)
    counts = np.diff(ip)
    assert cols.shape == vals.shape == (60, counts.max())
    for r in range(60):  # padding: the row itself with value 0
        assert np.all(cols[r, counts[r]:] == r) and np.all(vals[r, counts[r]:] == 0.0)
    ip2, ind2, dat2 = sparse.ell_to_csr(cols, vals, counts)
    assert np.array_equal(ip2, ip) and np.array_equal(ind2, ind) and np.array_equal(dat2, dat)
    assert sparse.longest_row(ip) == counts.max()


def test_pack_ell_takes_each_row_from_its_first_entry():
    col_src = np.array([5, 6, 7, 8, 9], dtype=np.int32)
    val_src = np.array([1.0, 2.0, 3.0, 4.0, 5.0])
    cols, vals = sparse.pack_ell(col_src, val_src, np.array([3, 0, 4]), np.array([2, 1, 0]))
    assert np.array_equal(cols, [[8, 9], [5, 1], [2, 2]])
    assert np.array_equal(vals, [[4.0, 5.0], [1.0, 0.0], [0.0, 0.0]])


def test_ell_products_are_the_csr_product():
    """``ell_product_exact`` sums each row in stored order: the CSR product to the last bit."""
    A = _random_spd(80, 0.1, seed=2)
    ip, ind, dat = _diag_first_csr(A)
    cols, vals = sparse.csr_to_ell(ip, ind, dat)
    x = np.random.default_rng(3).standard_normal(80)
    ref, exact = np.empty(80), np.empty(80)
    sparse.csr_product(ip, ind, dat, x, ref)
    sparse.ell_product_exact(cols, vals, x, exact)
    assert np.array_equal(exact, ref)
    np.testing.assert_allclose(ref, A @ x, rtol=1e-13, atol=1e-13 * np.abs(ref).max())


def test_fused_products_are_the_product_then_the_sum_or_dot():
    """``ell_product_add`` is the product added to ``out``, ``ell_product_dot`` the product and
    ``dot(x, A x)``: each to the last bit."""
    A = _random_spd(90, 0.1, seed=4)
    cols, vals = sparse.csr_to_ell(*_diag_first_csr(A))
    rng = np.random.default_rng(5)
    x, base = rng.standard_normal(90), rng.standard_normal(90)
    prod = np.empty(90)
    sparse.ell_product_exact(cols, vals, x, prod)
    added = base.copy()
    sparse.ell_product_add(cols, vals, x, added)
    assert np.array_equal(added, base + prod)
    fused = np.empty(90)
    d = sparse.ell_product_dot(cols, vals, x, fused)
    assert np.array_equal(fused, prod) and d == sparse.dot(x, prod)


def test_rectangular_ell_is_the_csr_product_to_the_last_bit():
    """A prolongator-like matrix (90 x 30, rows of 0-5 entries, some empty): its ELL form pads
    with column 0 and value 0, and its product is the CSR product's bits."""
    rng = np.random.default_rng(6)
    keep = np.ones(90)
    keep[::7] = 0.0  # empty rows
    P = (sp.diags(keep) @ sp.random(90, 30, density=0.06, random_state=rng)).tocsr()
    P.eliminate_zeros()
    P.sort_indices()
    ip, ind, dat = P.indptr.astype(np.int64), P.indices.astype(np.int32), P.data
    counts = np.diff(ip)
    assert counts.min() == 0
    cols, vals = sparse.csr_to_ell_rect(ip, ind, dat)
    assert cols.shape == (90, counts.max())
    for r in range(90):
        assert np.array_equal(cols[r, :counts[r]], ind[ip[r]:ip[r + 1]])
        assert np.all(cols[r, counts[r]:] == 0) and np.all(vals[r, counts[r]:] == 0.0)
    for shape in ((30,), (90,)):  # P x and P^T y
        M = P if shape == (30,) else P.T.tocsr()
        c, v = (cols, vals) if shape == (30,) else sparse.csr_to_ell_rect(
            M.indptr.astype(np.int64), M.indices.astype(np.int32), M.data)
        x = rng.standard_normal(shape)
        ref, ell = np.empty(M.shape[0]), np.empty(M.shape[0])
        sparse.csr_product(M.indptr.astype(np.int64), M.indices.astype(np.int32), M.data, x,
                           ref)
        sparse.ell_product_exact(c, v, x, ell)
        assert np.array_equal(ell, ref)


@pytest.mark.parametrize("seed", [0, 1])
def test_pcg_solves_a_random_spd_system_like_scipy(seed):
    """Jacobi-CG on a random SPD system: the relative residual it reports is the true one and
    below rtol, and the solution is scipy's direct solve to within the condition-bounded error."""
    A = _random_spd(200, 0.03, seed)
    ip, ind, dat = _diag_first_csr(A)
    cols, vals = sparse.csr_to_ell(ip, ind, dat)
    b = np.random.default_rng(seed + 10).standard_normal(200)
    x = np.zeros(200)
    it, res = sparse.pcg_ell(cols, vals, b, x, 1e-10, 1000)
    assert 0 < it < 200 and res <= 1e-10
    true_res = np.linalg.norm(b - A @ x) / np.linalg.norm(b)
    assert true_res == pytest.approx(res, rel=1e-3, abs=1e-13)
    ref = spla.spsolve(A.tocsc(), b)
    cond = np.linalg.cond(A.toarray())
    np.testing.assert_allclose(x, ref, rtol=0, atol=cond * 1e-10 * np.abs(ref).max())


def test_pcg_stops_at_once_on_a_zero_rhs_and_reports_no_convergence_at_maxiter():
    A = _random_spd(50, 0.1, seed=4)
    cols, vals = sparse.csr_to_ell(*_diag_first_csr(A))
    x = np.ones(50)
    assert sparse.pcg_ell(cols, vals, np.zeros(50), x, 1e-10, 100) == (0, 0.0)
    assert np.all(x == 0.0)
    it, res = sparse.pcg_ell(cols, vals, np.ones(50), np.zeros(50), 1e-14, 2)
    assert it == 2 and res > 1e-14
