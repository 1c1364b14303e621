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
        it, res = pressure.pcg_ell(*pressure.csr_to_ell(ip, ind, dat), rhs, x, 1e-10, 5000)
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
    key = pressure.row_keys(row, nrow, sim.ids)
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


def test_amg_rebuilds_an_aged_hierarchy():
    """A hierarchy that needs rebuild_after iterations more than its first solve did is set up
    anew at the next solve; one that keeps its count is reused."""
    sim, row, nrow, ip, ind, dat, rhs = _system("poiseuille", spacing=2.5e-4)
    key = pressure.row_keys(row, nrow, sim.ids)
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


def test_implicit_viscous_matrix_is_spd():
    sim = Simulation(RunParams(case="poiseuille", spacing=1e-3, perturbation=0.1), Scheme())
    fidx, ip, ind, a, d = sim.viscous_operator()
    mip, mind, mdat = pressure.implicit_viscous_matrix(ip, ind, a, d, 1e-3 * 1e-3)
    M = sp.csr_matrix((mdat, mind, mip), shape=(fidx.size,) * 2).toarray()
    np.testing.assert_allclose(M, M.T, rtol=0, atol=1e-12 * abs(M).max())
    assert np.linalg.eigvalsh(M).min() >= 1.0 - 1e-12


def _viscous_op(spacing=1e-3, perturbation=0.1):
    sim = Simulation(RunParams(case="poiseuille", spacing=spacing, perturbation=perturbation),
                     Scheme())
    return sim.viscous_operator()


def _reference_jacobi_cg(A, b, x, rtol, maxiter):
    """Jacobi-CG written out with scipy's CSR product (rows summed in stored order, as CSR
    kernels do) and the package's sequential dot product."""
    x = x.copy()
    inv = 1.0 / A.diagonal()
    r = b - A @ x
    bnorm = np.sqrt(pressure._dot(b, b))
    z = r * inv
    p = z.copy()
    rz = pressure._dot(r, z)
    for it in range(1, maxiter + 1):
        q = A @ p
        alpha = rz / pressure._dot(p, q)
        x += alpha * p
        r -= alpha * q
        rnorm = np.sqrt(pressure._dot(r, r))
        if rnorm <= rtol * bnorm:
            break
        z = r * inv
        rz_new = pressure._dot(r, z)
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
    row, nrow = pressure.unknown_rows(sim.kind, sim.surface)
    coef, extra = 2.5, 0.1
    cols, vals, counts = pressure.assemble_ppe_ell(ps, pe, pj, w, sim.kind, row, nrow, coef,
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
    ip, ind, dat = pressure.assemble_ppe(ps, pe, pj, w, sim.kind, row, nrow, coef, extra)
    assert np.array_equal(np.diff(ip), counts)
    for a, b in zip(pressure.csr_to_ell(ip, ind, dat), (cols, vals)):
        assert np.array_equal(a, b)
    A = sp.csr_matrix((dat, ind, ip), shape=(nrow, nrow))
    rhs = np.random.default_rng(6).standard_normal(nrow)
    x0 = 1e-3 * np.random.default_rng(7).standard_normal(nrow)
    it1, r1, x1 = _reference_jacobi_cg(A, rhs, x0, 1e-10, 5000)
    x2 = x0.copy()
    it2, r2 = pressure.pcg_ell(cols, vals, rhs, x2, 1e-10, 5000)
    assert r1 <= 1e-10 and (it1, r1) == (it2, r2) and np.array_equal(x1, x2)
    assert nrow >= 2 * AMGSolver().max_coarse  # the multigrid path, not its Jacobi fallback
    x3 = x0.copy()
    it3, r3 = AMGSolver().solve_ell(np.arange(nrow), cols, vals, counts, rhs, x3, 1e-10, 500)
    assert r3 <= 1e-10 and it3 < it1 / 2
    np.testing.assert_allclose(A @ x3, rhs, rtol=0, atol=1e-9 * np.abs(rhs).max())


def test_every_cached_kernel_has_a_cache_index_of_its_own():
    """numba names a kernel's cache index by qualname and line; two kernels sharing one (the
    width-specialised sub-steps once did) can be mis-numbered by two processes compiling on a
    cold cache at once, and then load each other's machine code (a segfault in CI)."""
    from mpsflow.jit import package_kernels

    kernels = {id(k): k for k in package_kernels()}
    assert len(kernels) > 20 and pressure._sub16 in kernels.values()
    index = {}
    for k in kernels.values():
        index.setdefault(k._cache._cache_file._index_path, []).append(k.py_func)
    shared = {path: funcs for path, funcs in index.items() if len(funcs) > 1}
    assert not shared


def test_ell_form_gives_the_csr_products():
    _, ip, ind, a, _ = _viscous_op()
    cols, vals = pressure.csr_to_ell(ip, ind, a)
    assert cols.shape[1] == np.diff(ip).max()
    x = np.random.default_rng(1).standard_normal(ip.size - 1)
    ref = sp.csr_matrix((a, ind, ip), shape=(ip.size - 1,) * 2) @ x
    out = np.empty_like(x)
    pressure._spmv_ell(cols, vals, x, out)
    np.testing.assert_allclose(out, ref, rtol=1e-13, atol=1e-13 * np.abs(ref).max())
    csr = np.empty_like(x)  # each row in stored order, then the padding's zeros: the same bits
    pressure._spmv(ip.astype(np.int64), ind.astype(np.int32), a, x, csr)
    np.testing.assert_array_equal(out, csr)


def test_monotone_substeps_keep_the_maximum_principle():
    """With the monotone count every forward-Euler sub-step is a convex combination, so the
    largest |u| of a checkerboard-like field cannot grow; with one sub-step fewer it can."""
    fidx, ip, ind, a, d = _viscous_op()
    nu, dt = 1e-3, 2e-3  # dt nu max(d) of a few
    n = pressure.monotone_substeps(dt, nu, ip, a, d)
    assert n >= 2 and dt / n * nu * d.max() <= 1.0 + 1e-12
    assert dt / (n - 1) * nu * d.max() > 1.0
    u0 = np.where(np.random.default_rng(2).random(fidx.size) < 0.5, -1.0, 1.0)
    cols, vals = pressure.csr_to_ell(ip, ind, a)
    for nsub, grows in ((n, False), (max(1, n // 2), True)):
        u, v = u0.copy(), u0.copy()
        pressure.explicit_viscous_substeps(cols, vals, d, u, v, nu, dt / nsub, 1, 0.0, 0.0)
        assert (np.abs(u).max() > 1.0 + 1e-12) == grows, nsub


@pytest.mark.parametrize("pad", [0, 1, 3, 8])
def test_width_specialised_substeps_match_the_csr_euler_steps(pad):
    """Each row width (the fixed-width kernels of SUBSTEP_WIDTHS and, padded beyond them, the
    generic one) gives the forward-Euler sub-steps written out with the CSR operator, to the
    last bit: same terms in the same order, the padding adding zeros."""
    _, ip, ind, a, d = _viscous_op(perturbation=0.2)
    cols, vals = pressure.csr_to_ell(ip, ind, a)
    m = d.size
    if pad:
        cols = np.hstack([cols, np.repeat(np.arange(m, dtype=np.int32)[:, None], pad, 1)])
        vals = np.hstack([vals, np.zeros((m, pad))])
    rng = np.random.default_rng(4)
    u0, v0 = rng.standard_normal(m), rng.standard_normal(m)
    nu, dts, nsub, fx, fy = 1e-3, 2e-5, 3, 0.7, -9.8
    u, v = u0.copy(), v0.copy()
    pressure.explicit_viscous_substeps(cols, vals, d, u, v, nu, dts, nsub, fx, fy)
    ru, rv = _csr_euler_steps(ip, ind, a, d, u0, v0, nu, dts, nsub, fx, fy)
    assert cols.shape[1] in pressure.SUBSTEP_WIDTHS or pad == 8
    assert np.array_equal(u, ru) and np.array_equal(v, rv)


def _csr_euler_steps(ip, ind, a, d, u0, v0, nu, dts, nsub, fx, fy):
    """Forward-Euler sub-steps written out with the CSR operator (the reference)."""
    m = d.size
    ru, rv = u0.copy(), v0.copy()
    for _ in range(nsub):
        nu_, nv_ = np.empty(m), np.empty(m)
        for r in range(m):
            su = sv = 0.0
            for k in range(ip[r], ip[r + 1]):
                su += a[k] * ru[ind[k]]
                sv += a[k] * rv[ind[k]]
            nu_[r] = ru[r] + dts * (nu * (su - d[r] * ru[r]) + fx)
            nv_[r] = rv[r] + dts * (nu * (sv - d[r] * rv[r]) + fy)
        ru, rv = nu_, nv_
    return ru, rv


def test_width_groups_hold_every_row_once_with_its_entries_in_order():
    """Rows of 0 .. 22 entries (beyond the widest kernel): each row in the group of its width,
    groups by increasing width and rows in increasing order, the entries as in the source."""
    rng = np.random.default_rng(7)
    count = rng.integers(0, 23, 300)
    first = np.concatenate([[0], np.cumsum(count)[:-1]]) + 5  # entries need not start at 0
    col_src = rng.integers(0, 300, count.sum() + 5).astype(np.int32)
    val_src = rng.standard_normal(count.sum() + 5)
    rows, row_start, width, cols, vals, entry_start = pressure.width_groups(
        col_src, val_src, first, count)
    assert np.array_equal(np.sort(rows), np.arange(300))
    assert np.array_equal(width, np.unique(count)) and np.all(np.diff(width) > 0)
    for g, w in enumerate(width):
        members = rows[row_start[g]:row_start[g + 1]]
        assert np.array_equal(members, np.flatnonzero(count == w))
        for t, i in enumerate(members):
            e = entry_start[g] + t * w
            assert np.array_equal(cols[e:e + w], col_src[first[i]:first[i] + w])
            assert np.array_equal(vals[e:e + w], val_src[first[i]:first[i] + w])


def test_grouped_substeps_match_the_csr_euler_steps():
    """The production sub-steps (rows grouped by width, no padding) on a disordered operator,
    whose rows have many widths, give the CSR Euler steps to the last bit."""
    _, ip, ind, a, d = _viscous_op(perturbation=0.2)
    widths = np.diff(ip)
    assert np.unique(widths).size >= 4
    groups = pressure.width_groups(ind, a, ip[:-1], widths)
    rng = np.random.default_rng(5)
    u0, v0 = rng.standard_normal(d.size), rng.standard_normal(d.size)
    args = (1e-3, 2e-5, 4, 0.7, -9.8)
    u, v = u0.copy(), v0.copy()
    pressure.explicit_viscous_substeps_grouped(groups, d, u, v, *args)
    ru, rv = _csr_euler_steps(ip, ind, a, d, u0, v0, *args)
    assert np.array_equal(u, ru) and np.array_equal(v, rv)


@pytest.mark.parametrize("case", ["poiseuille", "falling_film"])
@pytest.mark.parametrize("wall_velocity", ["zero", "mirror"])
def test_eq6_viscous_operator_from_the_verlet_list_is_the_pairwise_one(case, wall_velocity):
    """The direct build (no pair arrays) must give the pairwise operator to the last bit, on a
    disordered arrangement where the skin holds pairs beyond r_e."""
    sim = Simulation(RunParams(case=case, spacing=1e-3, perturbation=0.15, seed=3),
                     Scheme(wall_velocity=wall_velocity))
    ps, pe, pj, _, _, _, w, _ = operators.active_pairs(sim.x, sim.y, sim.kind, sim.start,
                                                       sim.nbr, sim.re, sim.Lx)
    assert (pe - ps[:-1]).sum() < sim.nbr.size  # some Verlet pairs lie beyond r_e
    ref = pressure.viscous_operator(ps, pe, pj, w, sim.lap_coef, sim.y, sim.kind, sim.plane,
                                    sim.normal, sim.wall_mode, sim.l0)
    got = pressure.viscous_operator_eq6(sim.x, sim.y, sim.kind, sim.start, sim.nbr, sim.re,
                                        sim.Lx, sim.lap_coef, sim.plane, sim.normal,
                                        sim.wall_mode, sim.l0)
    for a, b in zip(ref, got):
        assert np.array_equal(a, b)
    # and its grouping by row width for the explicit sub-steps is that of the CSR operator
    fidx, groups, diag = pressure.viscous_groups_eq6(sim.x, sim.y, sim.kind, sim.start,
                                                     sim.nbr, sim.re, sim.Lx, sim.lap_coef,
                                                     sim.plane, sim.normal, sim.wall_mode,
                                                     sim.l0)
    ip = ref[1]
    ref_groups = pressure.width_groups(ref[2], ref[3], ip[:-1], ip[1:] - ip[:-1])
    for a, b in zip((fidx, diag) + tuple(groups), (ref[0], ref[4]) + tuple(ref_groups)):
        assert np.array_equal(a, b)


def _same_groups(a, b):
    """Two width groupings hold the same rows in the same groups with the same entries (the
    kept groups leave free places after each group, which nothing reads)."""
    rows, row_start, width, cols, vals, entry_start = a
    assert np.array_equal(rows, b[0]) and np.array_equal(row_start, b[1])
    assert np.array_equal(width, b[2])
    for g, w in enumerate(width):
        n = (row_start[g + 1] - row_start[g]) * w
        assert np.array_equal(cols[entry_start[g]:entry_start[g] + n],
                              b[3][b[5][g]:b[5][g] + n])
        assert np.array_equal(vals[entry_start[g]:entry_start[g] + n],
                              b[4][b[5][g]:b[5][g] + n])


def test_kept_viscous_groups_are_the_groups_made_anew_step_after_step():
    """``viscous_groups_eq6_kept`` (the serial step's builder) against ``viscous_groups_eq6``
    over 150 steps of a disordered film, where rows change width from step to step and the
    particles are re-sorted: the same rows, groups, entries and diag every step, on the steps
    where the kept groups are rewritten in place as on those where they are rebuilt, and the
    sub-steps on the two give the same velocities to the last bit."""
    sim = Simulation(RunParams(case="falling_film", angle=15, spacing=5e-4, perturbation=0.15,
                               seed=3))
    dt, _, nsub = sim.choose_dt(0.01)
    m = int((sim.kind == FLUID).sum())
    buf = pressure.viscous_group_buffers(m, int(np.diff(sim.start).max()) + 6)
    kept = rebuilt = 0
    resorts = sim.resorts
    for _ in range(150):
        args = (sim.x, sim.y, sim.kind, sim.start, sim.nbr, sim.re, sim.Lx, sim.lap_coef,
                sim.plane, sim.normal, sim.wall_mode, sim.l0)
        half = buf[1][-1]
        fidx, groups, diag = pressure.viscous_groups_eq6_kept(*args, *buf)
        rebuilt += buf[1][-1] != half
        kept += buf[1][-1] == half
        ref = pressure.viscous_groups_eq6(*args)
        assert np.array_equal(fidx, ref[0]) and np.array_equal(diag, ref[2])
        _same_groups(groups, ref[1])
        sub = (1e-3, dt / nsub, nsub, sim.fx, sim.fy)
        u, v, ru, rv = sim.u.copy(), sim.v.copy(), sim.u.copy(), sim.v.copy()
        pressure.explicit_viscous_substeps_at(groups, diag, u, v, fidx, *sub)
        pressure.explicit_viscous_substeps_at(ref[1], ref[2], ru, rv, ref[0], *sub)
        assert np.array_equal(u, ru) and np.array_equal(v, rv)
        sim.step(dt, nsub)
    assert kept >= 5 and rebuilt >= 5  # both ways were taken (13 and 137 here)
    assert sim.resorts > resorts


def test_kept_viscous_groups_refuse_buffers_too_small_for_the_neighbour_list():
    sim = Simulation(RunParams(case="poiseuille", spacing=1e-3))
    m = int((sim.kind == FLUID).sum())
    buf = pressure.viscous_group_buffers(m, int(np.diff(sim.start).max()) - 1)
    with pytest.raises(ValueError, match="viscous_group_buffers"):
        pressure.viscous_groups_eq6_kept(sim.x, sim.y, sim.kind, sim.start, sim.nbr, sim.re,
                                         sim.Lx, sim.lap_coef, sim.plane, sim.normal,
                                         sim.wall_mode, sim.l0, *buf)


def test_clip_modes():
    """'free_surface' clips only when the domain has a free surface (the P = 0 reference); the
    old boolean spellings map to 'always' / 'never'; anything else is refused by name."""
    from mpsflow.scheme import ConfigError

    surf, none = np.array([0, 1, 0], dtype=np.bool_), np.zeros(3, dtype=np.bool_)
    assert pressure.clip_now(2, surf) and not pressure.clip_now(2, none)
    assert pressure.clip_now(1, none) and not pressure.clip_now(0, surf)
    assert Scheme().clip_negative_pressure == "free_surface"
    assert Scheme.from_dict({"clip_negative_pressure": True}).clip_negative_pressure == "always"
    assert Scheme.from_dict({"clip_negative_pressure": "false"}).clip_negative_pressure == "never"
    with pytest.raises(ConfigError, match="clip_negative_pressure.*always"):
        Scheme.from_dict({"clip_negative_pressure": "sometimes"})
    p = np.array([5.0, 5.0, 5.0])
    pressure.scatter_rows(np.array([-1.0, 2.0]), np.array([0, -1, 1]), p,
                          pressure.clip_now(2, surf))
    assert np.array_equal(p, [0.0, 0.0, 2.0])


@pytest.mark.parametrize("name,order", sorted(pressure.GUESS_ORDER.items()))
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
        guess = pressure.guess_rows(p, h1, h2, order, row, nrow)
        ok = row >= 0
        err = np.abs(guess[row[ok]] - field(1.0, degree)[ok]).max()
        assert (err < 1e-12) == exact, (name, degree, err)
        assert np.array_equal(h1, p_in) and np.array_equal(h2, h1_in)


def test_rs_setup_with_low_threshold_and_second_pass_converges_faster(monkeypatch):
    """The Ruge-Stueben settings (linsolve.RS_THETA, RS_SECOND_PASS) against pyamg's defaults
    (0.25, no second pass) on a disordered channel: fewer CG iterations to the same tolerance."""
    from mpsflow import linsolve

    sim, row, nrow, ip, ind, dat, rhs = _system("poiseuille", spacing=2.5e-4)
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
