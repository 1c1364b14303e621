"""ppe.py: the PPE's rows, matrix (against the pairwise form), source, initial guess and clip."""
import numpy as np
import pytest
import scipy.sparse as sp

from mpsflow import operators, ppe, reference_operators, sparse
from mpsflow.kernels import FLUID
from mpsflow.linsolve import AMGSolver
from mpsflow.scheme import PPE_GUESSES, RunParams, Scheme
from mpsflow.solver import Simulation


@pytest.mark.parametrize("case", ["poiseuille", "falling_film"])
def test_ppe_matrix_is_symmetric_and_diagonally_dominant(ppe_system, case):
    sim, row, nrow, ip, ind, dat, rhs = ppe_system(case)
    A = sp.csr_matrix((dat, ind, ip), shape=(nrow, nrow))
    assert abs(A - A.T).max() <= 1e-12 * abs(A).max()
    off = abs(A).sum(axis=1).A1 - A.diagonal()
    assert np.all(A.diagonal() >= off - 1e-9 * A.diagonal())
    # surface particles and dummies are not unknowns
    assert np.all(row[sim.surface] == -1)
    assert np.all(row[sim.kind == 2] == -1)


def _reference_jacobi_cg(A, b, x, rtol, maxiter):
    """Jacobi-CG written out with scipy's CSR product (rows summed in stored order, as CSR
    kernels do) and the package's sequential dot product."""
    x = x.copy()
    inv = 1.0 / A.diagonal()
    r = b - A @ x
    bnorm = np.sqrt(sparse.dot(b, b))
    z = r * inv
    p = z.copy()
    rz = sparse.dot(r, z)
    for it in range(1, maxiter + 1):
        q = A @ p
        alpha = rz / sparse.dot(p, q)
        x += alpha * p
        r -= alpha * q
        rnorm = np.sqrt(sparse.dot(r, r))
        if rnorm <= rtol * bnorm:
            break
        z = r * inv
        rz_new = sparse.dot(r, z)
        p = z + (rz_new / rz) * p
        rz = rz_new
    return it, rnorm / bnorm, x


@pytest.mark.parametrize("case, dirichlet", [("poiseuille", "top"), ("falling_film", "top"),
                                             ("poiseuille", "every_other")])
def test_ppe_assembled_in_ell_form_is_the_pairwise_matrix_and_solves_alike(case, dirichlet):
    """``assemble_ppe_ell`` is the PPE matrix written out from the pairs (diagonal: the extra
    term + coef w over non-dummy neighbours; off-diagonal -coef w per unknown neighbour), each
    row in pair order after its diagonal, to the last bit; ``assemble_ppe`` is its CSR form
    (``ell_to_csr``, the inverse of ``csr_to_ell``).  Jacobi-CG on it is the CSR iteration to
    the last bit (the ELL rows sum in CSR order, then the padding's zeros), and the AMG path
    solves it too.  The Dirichlet particles (flagged free surface) are the top layers, or
    every other fluid particle: then no row keeps all its pairs, and the rows, written 1 +
    most pairs wide, are copied narrower."""
    sim = Simulation(RunParams(case=case, spacing=5e-4, perturbation=0.15, seed=5), Scheme())
    ps, pe, pj, _, _, _, w, _ = operators.active_pairs(sim.x, sim.y, sim.kind, sim.start,
                                                       sim.nbr, sim.re, sim.Lx)
    if dirichlet == "top":
        sim.surface[:] = sim.y > sim.y[sim.kind == FLUID].max() - 1.2e-3
    else:
        sim.surface[:] = (sim.kind == FLUID) & (np.arange(sim.x.size) % 2 == 0)
    row, nrow = ppe.unknown_rows(sim.kind, sim.surface)
    coef, extra = 2.5, 0.1
    cols, vals, counts = ppe.assemble_ppe_ell(ps, pe, pj, w, sim.kind, row, nrow, coef,
                                                   extra)
    assert counts.min() < cols.shape[1] == counts.max()  # some rows padded
    widest = 1 + (pe - ps[:-1])[row >= 0].max()  # the width the rows are first written at
    assert (cols.shape[1] < widest) == (dirichlet == "every_other")
    for i in np.flatnonzero(row >= 0):
        ri, diag, rc, rv = row[i], extra, [row[i]], []
        for k in range(ps[i], pe[i]):
            if sim.kind[pj[k]] != 2:
                diag += coef * w[k]
                if row[pj[k]] >= 0:
                    rc.append(row[pj[k]])
                    rv.append(-coef * w[k])
        n = len(rc)
        assert counts[ri] == n and vals[ri, 0] == diag
        assert list(cols[ri, :n]) == rc and list(vals[ri, 1:n]) == rv
        assert np.all(cols[ri, n:] == ri) and np.all(vals[ri, n:] == 0.0)
    ip, ind, dat = reference_operators.assemble_ppe(ps, pe, pj, w, sim.kind, row, nrow, coef, extra)
    assert np.array_equal(np.diff(ip), counts)
    for a, b in zip(sparse.csr_to_ell(ip, ind, dat), (cols, vals)):
        assert np.array_equal(a, b)
    A = sp.csr_matrix((dat, ind, ip), shape=(nrow, nrow))
    rhs = np.random.default_rng(6).standard_normal(nrow)
    x0 = 1e-3 * np.random.default_rng(7).standard_normal(nrow)
    it1, r1, x1 = _reference_jacobi_cg(A, rhs, x0, 1e-10, 5000)
    x2 = x0.copy()
    it2, r2 = sparse.pcg_ell(cols, vals, rhs, x2, 1e-10, 5000)
    assert r1 <= 1e-10 and (it1, r1) == (it2, r2) and np.array_equal(x1, x2)
    assert nrow >= 2 * AMGSolver().max_coarse  # the multigrid path, not its Jacobi fallback
    x3 = x0.copy()
    it3, r3 = AMGSolver().solve_ell(np.arange(nrow), cols, vals, counts, rhs, x3, 1e-10, 500)
    assert r3 <= 1e-10 and it3 < it1 / 2
    np.testing.assert_allclose(A @ x3, rhs, rtol=0, atol=1e-9 * np.abs(rhs).max())


def test_clip_modes():
    """'free_surface' clips only when the domain has a free surface (the P = 0 reference); the
    old boolean spellings map to 'always' / 'never'; anything else is refused by name."""
    from mpsflow.scheme import ConfigError

    surf, none = np.array([0, 1, 0], dtype=np.bool_), np.zeros(3, dtype=np.bool_)
    assert ppe.clip_now(ppe.CLIP_FREE_SURFACE, surf)
    assert not ppe.clip_now(ppe.CLIP_FREE_SURFACE, none)
    assert ppe.clip_now(ppe.CLIP_ALWAYS, none) and not ppe.clip_now(ppe.CLIP_NEVER, surf)
    assert Scheme().clip_negative_pressure == "free_surface"
    assert Scheme.from_dict({"clip_negative_pressure": True}).clip_negative_pressure == "always"
    assert Scheme.from_dict({"clip_negative_pressure": "false"}).clip_negative_pressure == "never"
    with pytest.raises(ConfigError, match="clip_negative_pressure.*always"):
        Scheme.from_dict({"clip_negative_pressure": "sometimes"})
    p = np.array([5.0, 5.0, 5.0])
    ppe.scatter_rows(np.array([-1.0, 2.0]), np.array([0, -1, 1]), p,
                     ppe.clip_now(ppe.CLIP_FREE_SURFACE, surf))
    assert np.array_equal(p, [0.0, 0.0, 2.0])


@pytest.mark.parametrize("name,order", sorted(PPE_GUESSES.items()))
def test_initial_guess_extrapolates_polynomials_in_time_exactly(name, order):
    """guess_rows: the degree-``order`` extrapolation is exact for a pressure that is a
    polynomial of that degree in time (and not for one degree more), and shifts the history."""
    rng = np.random.default_rng(0)
    n = 50
    row = np.where(rng.random(n) < 0.8, 0, -1)
    nrow = int((row == 0).sum())
    row[row == 0] = np.arange(nrow)
    c = rng.normal(size=(order + 2, n))

    def field(t, degree):
        return sum(c[k] * t**k for k in range(degree + 1))

    for degree, exact in ((order, True), (order + 1, False)):
        p, h1, h2 = field(0.0, degree), field(-1.0, degree), field(-2.0, degree)
        h1_in, p_in = h1.copy(), p.copy()
        guess = ppe.guess_rows(p, h1, h2, order, row, nrow)
        ok = row >= 0
        err = np.abs(guess[row[ok]] - field(1.0, degree)[ok]).max()
        assert (err < 1e-12) == exact, (name, degree, err)
        assert np.array_equal(h1, p_in) and np.array_equal(h2, h1_in)
