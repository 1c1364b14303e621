"""Operators on a lattice and on disordered particles, with explicit tolerances."""
import numpy as np
import pytest

from mpsflow import operators, reference_operators


def test_pnd_equals_n0_in_lattice_interior(lattice):
    L = lattice
    pnd = np.zeros(L.x.size); count = np.zeros(L.x.size)
    reference_operators.particle_number_density(L.ps, L.pe, L.w, L.kind, pnd, count)
    np.testing.assert_allclose(pnd[L.interior], L.lc.n0, rtol=1e-12)
    assert np.all(count[L.interior] == L.lc.count0)
    assert np.all(pnd[~L.interior] < L.lc.n0 + 1e-12)


@pytest.mark.parametrize("mode", [operators.GRAD_PAPER, operators.GRAD_PMIN,
                                  operators.GRAD_CORRECTED])
def test_gradient_of_linear_field_on_lattice(lattice, mode):
    L = lattice
    b = -2.0
    phi = b * L.y + 7.0  # linear in y (a linear x-part would jump at the periodic boundary)
    gx = np.zeros(L.x.size); gy = np.zeros(L.x.size)
    operators.gradient(L.ps, L.pe, L.pj, L.dx, L.dy, L.f, phi, L.kind, L.lc.gradient_coef, mode,
                       gx, gy)
    # for 'pmin' the P_i - P_min term multiplies sum r_ij w / r^2, which vanishes on the lattice
    np.testing.assert_allclose(gy[L.interior], b, rtol=1e-10)
    np.testing.assert_allclose(gx[L.interior], 0.0, atol=1e-10 * abs(b))


def test_corrected_gradient_is_exact_on_disordered_particles(jittered):
    L = jittered
    phi = 5.0 * L.y - 1.0
    gx = np.zeros(L.x.size); gy = np.zeros(L.x.size)
    operators.gradient(L.ps, L.pe, L.pj, L.dx, L.dy, L.f, phi, L.kind, L.lc.gradient_coef,
                       operators.GRAD_CORRECTED, gx, gy)
    np.testing.assert_allclose(gy[L.interior], 5.0, rtol=1e-10)
    np.testing.assert_allclose(gx[L.interior], 0.0, atol=1e-9)
    # ... while Eq. 5 as printed is not (this is what makes the corrected gradient worth having)
    operators.gradient(L.ps, L.pe, L.pj, L.dx, L.dy, L.f, phi, L.kind, L.lc.gradient_coef,
                       operators.GRAD_PAPER, gx, gy)
    assert np.abs(gy[L.interior] - 5.0).max() > 0.05


def _lap_weights(L, mode):
    coef = L.lc.hl_coef if mode == operators.LAP_HL else L.lc.laplacian_coef
    return operators.laplacian_weights(L.pairs, L.kind,
                                       np.zeros(L.x.size, dtype=np.bool_), L.re, coef, mode,
                                       L.lc.l0, False)


@pytest.mark.parametrize("mode", [operators.LAP_ORIGINAL, operators.LAP_HL, operators.LAP_LS])
def test_laplacian_of_quadratic_field_on_lattice(lattice, mode):
    L = lattice
    phi = 2.5 * L.y**2 + 0.3 * L.y
    out = np.zeros(L.x.size)
    reference_operators.laplacian_scalar(L.ps, L.pe, L.pj, _lap_weights(L, mode), phi, L.kind, out)
    np.testing.assert_allclose(out[L.interior], 5.0, rtol=1e-10)


def test_least_squares_laplacian_is_exact_on_disordered_particles(jittered):
    """The least-squares Laplacian is exact for quadratics on any arrangement; Eq. 6, calibrated
    on the lattice, is not."""
    L = jittered
    phi = 2.5 * L.y**2 + 0.3 * L.y
    out = np.zeros(L.x.size)
    reference_operators.laplacian_scalar(L.ps, L.pe, L.pj, _lap_weights(L, operators.LAP_LS), phi, L.kind,
                               out)
    np.testing.assert_allclose(out[L.interior], 5.0, rtol=1e-9)
    reference_operators.laplacian_scalar(L.ps, L.pe, L.pj, _lap_weights(L, operators.LAP_ORIGINAL), phi,
                               L.kind, out)
    assert np.abs(out[L.interior] - 5.0).max() > 0.05 * 5.0


def test_least_squares_laplacian_keeps_eq6_on_the_free_surface(lattice):
    L = lattice
    surface = np.zeros(L.x.size, dtype=np.bool_)
    surface[::7] = True
    c_ls = operators.laplacian_weights(L.pairs, L.kind, surface,
                                       L.re, L.lc.laplacian_coef, operators.LAP_LS, L.lc.l0,
                                       False)
    c_eq6 = _lap_weights(L, operators.LAP_ORIGINAL)
    for i in np.flatnonzero(surface):
        np.testing.assert_array_equal(c_ls[L.ps[i]:L.pe[i]], c_eq6[L.ps[i]:L.pe[i]])


def test_divergence_of_linear_velocity_on_lattice(lattice):
    L = lattice
    u = np.zeros(L.x.size)
    v = 4.0 * L.y
    out = np.zeros(L.x.size)
    operators.divergence(L.ps, L.pe, L.pj, L.dx, L.dy, L.f, u, v, L.lc.gradient_coef, out)
    np.testing.assert_allclose(out[L.interior], 4.0, rtol=1e-10)


def test_pair_geometry_without_r_is_active_pairs(jittered):
    """The production pair pass (no r) gives the pairs, dx, dy, w and f of ``active_pairs`` to
    the last bit, r = |r_j - r_i| where it is asked for, and the PND and neighbour count of
    ``particle_number_density`` to the last bit."""
    L = jittered
    full = operators.active_pairs(L.x, L.y, L.kind, L.start, L.nbr, L.re, L.Lx)
    pnd, count = np.full(L.x.size, np.nan), np.full(L.x.size, np.nan)
    slim = operators.pair_geometry(L.x, L.y, L.kind, L.start, L.nbr, L.re, L.Lx, False, pnd,
                                   count)
    assert slim[5].size == 0
    ref_pnd, ref_count = np.zeros(L.x.size), np.zeros(L.x.size)
    reference_operators.particle_number_density(full[0], full[1], full[6], L.kind, ref_pnd, ref_count)
    assert np.array_equal(pnd, ref_pnd) and np.array_equal(count, ref_count)
    ps, pe = full[0], full[1]
    used = np.concatenate([np.arange(a, b) for a, b in zip(ps[:-1], pe)])
    assert np.array_equal(full[1], slim[1])
    for k in (2, 3, 4, 6, 7):  # pj, dx, dy, w, f on the slots in use
        assert np.array_equal(full[k][used], slim[k][used])
    np.testing.assert_allclose(full[5][used], np.hypot(full[3][used], full[4][used]),
                               rtol=1e-15)
    assert full[5][used].max() < L.re
