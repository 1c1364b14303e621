"""viscosity.py: the viscous operator (against the pairwise Laplacian), its width groups and
sub-steps (against plain CSR Euler steps), the kept groups and the implicit matrix."""
import numpy as np
import pytest
import scipy.sparse as sp

from mpsflow import operators, reference_operators, sparse, viscosity
from mpsflow.kernels import FLUID
from mpsflow.scheme import RunParams, Scheme
from mpsflow.solver import Simulation


def _viscous_op(spacing=1e-3, perturbation=0.1):
    sim = Simulation(RunParams(case="poiseuille", spacing=spacing, perturbation=perturbation),
                     Scheme())
    return sim.viscous_operator()


def test_implicit_viscous_matrix_is_spd():
    sim = Simulation(RunParams(case="poiseuille", spacing=1e-3, perturbation=0.1), Scheme())
    fidx, ip, ind, a, d = sim.viscous_operator()
    mip, mind, mdat = viscosity.implicit_viscous_matrix(ip, ind, a, d, 1e-3 * 1e-3)
    M = sp.csr_matrix((mdat, mind, mip), shape=(fidx.size,) * 2).toarray()
    np.testing.assert_allclose(M, M.T, rtol=0, atol=1e-12 * abs(M).max())
    assert np.linalg.eigvalsh(M).min() >= 1.0 - 1e-12


def test_monotone_substeps_keep_the_maximum_principle():
    """With the monotone count every forward-Euler sub-step is a convex combination, so the
    largest |u| of a checkerboard-like field cannot grow; with one sub-step fewer it can."""
    fidx, ip, ind, a, d = _viscous_op()
    nu, dt = 1e-3, 2e-3  # dt nu max(d) of a few
    n = viscosity.monotone_substeps(dt, nu, ip, a, d)
    assert n >= 2 and dt / n * nu * d.max() <= 1.0 + 1e-12
    assert dt / (n - 1) * nu * d.max() > 1.0
    u0 = np.where(np.random.default_rng(2).random(fidx.size) < 0.5, -1.0, 1.0)
    cols, vals = sparse.csr_to_ell(ip, ind, a)
    for nsub, grows in ((n, False), (max(1, n // 2), True)):
        u, v = u0.copy(), u0.copy()
        reference_operators.explicit_viscous_substeps(cols, vals, d, u, v, nu, dt / nsub, 1, 0.0, 0.0)
        assert (np.abs(u).max() > 1.0 + 1e-12) == grows, nsub


@pytest.mark.parametrize("pad", [0, 1, 3, 8])
def test_width_specialised_substeps_match_the_csr_euler_steps(pad):
    """Each row width (the fixed-width kernels of SUBSTEP_WIDTHS and, padded beyond them, the
    generic one) gives the forward-Euler sub-steps written out with the CSR operator, to the
    last bit: same terms in the same order, the padding adding zeros."""
    _, ip, ind, a, d = _viscous_op(perturbation=0.2)
    cols, vals = sparse.csr_to_ell(ip, ind, a)
    m = d.size
    if pad:
        cols = np.hstack([cols, np.repeat(np.arange(m, dtype=np.int32)[:, None], pad, 1)])
        vals = np.hstack([vals, np.zeros((m, pad))])
    rng = np.random.default_rng(4)
    u0, v0 = rng.standard_normal(m), rng.standard_normal(m)
    nu, dts, nsub, fx, fy = 1e-3, 2e-5, 3, 0.7, -9.8
    u, v = u0.copy(), v0.copy()
    reference_operators.explicit_viscous_substeps(cols, vals, d, u, v, nu, dts, nsub, fx, fy)
    ru, rv = _csr_euler_steps(ip, ind, a, d, u0, v0, nu, dts, nsub, fx, fy)
    assert cols.shape[1] in viscosity.SUBSTEP_WIDTHS or pad == 8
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
    rows, row_start, width, cols, vals, entry_start = viscosity.width_groups(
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
    groups = viscosity.width_groups(ind, a, ip[:-1], widths)
    rng = np.random.default_rng(5)
    u0, v0 = rng.standard_normal(d.size), rng.standard_normal(d.size)
    args = (1e-3, 2e-5, 4, 0.7, -9.8)
    u, v = u0.copy(), v0.copy()
    viscosity.explicit_viscous_substeps_grouped(groups, d, u, v, *args)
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
    ref = viscosity.viscous_operator(ps, pe, pj, w, sim.lap_coef, sim.y, sim.kind, sim.plane,
                                    sim.normal, sim.wall_mode, sim.l0)
    got = viscosity.viscous_operator_eq6(sim.x, sim.y, sim.kind, sim.start, sim.nbr, sim.re,
                                        sim.Lx, sim.lap_coef, sim.plane, sim.normal,
                                        sim.wall_mode, sim.l0)
    for a, b in zip(ref, got):
        assert np.array_equal(a, b)
    # and its grouping by row width for the explicit sub-steps is that of the CSR operator
    fidx, groups, diag = viscosity.viscous_groups_eq6(sim.x, sim.y, sim.kind, sim.start,
                                                     sim.nbr, sim.re, sim.Lx, sim.lap_coef,
                                                     sim.plane, sim.normal, sim.wall_mode,
                                                     sim.l0)
    ip = ref[1]
    ref_groups = viscosity.width_groups(ref[2], ref[3], ip[:-1], ip[1:] - ip[:-1])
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
    buf = viscosity.viscous_group_buffers(m, int(np.diff(sim.start).max()) + 6)
    kept = rebuilt = 0
    resorts = sim.resorts
    for _ in range(150):
        args = (sim.x, sim.y, sim.kind, sim.start, sim.nbr, sim.re, sim.Lx, sim.lap_coef,
                sim.plane, sim.normal, sim.wall_mode, sim.l0)
        half = buf[1][-1]
        fidx, groups, diag = viscosity.viscous_groups_eq6_kept(*args, buf)
        rebuilt += buf[1][-1] != half
        kept += buf[1][-1] == half
        ref = viscosity.viscous_groups_eq6(*args)
        assert np.array_equal(fidx, ref[0]) and np.array_equal(diag, ref[2])
        _same_groups(groups, ref[1])
        sub = (1e-3, dt / nsub, nsub, sim.fx, sim.fy)
        u, v, ru, rv = sim.u.copy(), sim.v.copy(), sim.u.copy(), sim.v.copy()
        viscosity.explicit_viscous_substeps_at(groups, diag, u, v, fidx, *sub)
        viscosity.explicit_viscous_substeps_at(ref[1], ref[2], ru, rv, ref[0], *sub)
        assert np.array_equal(u, ru) and np.array_equal(v, rv)
        sim.step(dt, nsub)
    assert kept >= 5 and rebuilt >= 5  # both ways were taken (13 and 137 here)
    assert sim.resorts > resorts


def test_kept_viscous_groups_refuse_buffers_too_small_for_the_neighbour_list():
    sim = Simulation(RunParams(case="poiseuille", spacing=1e-3))
    m = int((sim.kind == FLUID).sum())
    buf = viscosity.viscous_group_buffers(m, int(np.diff(sim.start).max()) - 1)
    with pytest.raises(ValueError, match="viscous_group_buffers"):
        viscosity.viscous_groups_eq6_kept(sim.x, sim.y, sim.kind, sim.start, sim.nbr, sim.re,
                                         sim.Lx, sim.lap_coef, sim.plane, sim.normal,
                                         sim.wall_mode, sim.l0, buf)


@pytest.mark.parametrize("laplacian", ["original", "least_squares"])
@pytest.mark.parametrize("wall_mode", [viscosity.WALLV_ZERO, viscosity.WALLV_MIRROR])
def test_viscous_operator_matches_direct_laplacian(wall_mode, laplacian):
    from mpsflow.scheme import RunParams, Scheme
    from mpsflow.solver import Simulation

    sim = Simulation(RunParams(case="poiseuille", spacing=1e-3, perturbation=0.1, seed=3),
                     Scheme(wall_velocity="mirror" if wall_mode else "zero", laplacian=laplacian))
    rng = np.random.default_rng(0)
    fl = sim.kind == FLUID
    sim.u[fl] = rng.normal(size=fl.sum()); sim.v[fl] = rng.normal(size=fl.sum())
    lu = np.zeros(sim.u.size); lv = np.zeros(sim.u.size)
    pairs = operators.active_pairs(sim.x, sim.y, sim.kind, sim.start, sim.nbr, sim.re, sim.Lx)
    ps, pe, pj, dx, dy, r, w, f = pairs
    c = operators.laplacian_weights(pairs, sim.kind, sim.surface, sim.re, sim.lap_coef,
                                    sim.lap_mode, sim.l0, True)
    reference_operators.laplacian_velocity(ps, pe, pj, c, sim.y, sim.u, sim.v, sim.kind, sim.plane,
                                 sim.normal, wall_mode, sim.l0, lu, lv)
    fidx, ip, ind, a, d = sim.viscous_operator()
    A = sp.csr_matrix((a, ind, ip), shape=(fidx.size, fidx.size))
    for comp, ref in ((sim.u, lu), (sim.v, lv)):
        got = A @ comp[fidx] - d * comp[fidx]
        np.testing.assert_allclose(got, ref[fidx], rtol=1e-12, atol=1e-12 * np.abs(ref).max())


def test_mirror_wall_velocity_makes_linear_shear_exact():
    """With the antisymmetric (Morris) wall image, the Laplacian of u = a y vanishes next to the
    wall, as it should; with u_wall = 0 (the paper) it does not."""
    from mpsflow.scheme import RunParams, Scheme
    from mpsflow.solver import Simulation

    out = {}
    for mode in ("zero", "mirror"):
        sim = Simulation(RunParams(case="falling_film", spacing=1e-3), Scheme(wall_velocity=mode))
        fl = sim.kind == FLUID
        sim.u[fl] = 2.0 * sim.y[fl]
        lu = np.zeros(sim.u.size); lv = np.zeros(sim.u.size)
        pairs = operators.active_pairs(sim.x, sim.y, sim.kind, sim.start, sim.nbr, sim.re,
                                       sim.Lx)
        ps, pe, pj, dx, dy, r, w, f = pairs
        c = operators.laplacian_weights(pairs, sim.kind, sim.surface, sim.re, sim.lap_coef,
                                        sim.lap_mode, sim.l0, True)
        reference_operators.laplacian_velocity(ps, pe, pj, c, sim.y, sim.u, sim.v, sim.kind, sim.plane,
                                     sim.normal, sim.wall_mode, sim.l0, lu, lv)
        first = fl & (np.abs(sim.y - 1e-3) < 1e-9)
        out[mode] = np.abs(lu[first]).max()
    assert out["mirror"] < 1e-9 * 2.0 / 1e-3
    assert out["zero"] > 1.0
