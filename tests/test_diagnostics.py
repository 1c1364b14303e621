import numpy as np
import pytest

from mpsflow.diagnostics import washboard_force

SHIFTS = np.linspace(0.0, 1.0, 9)


@pytest.mark.parametrize("pattern", ["shear", "alternate"])
def test_corrected_gradient_exerts_no_washboard_force(pattern):
    f = washboard_force("corrected", SHIFTS, pattern=pattern)
    assert np.abs(f).max() < 1e-9


@pytest.mark.parametrize("gradient,pattern", [("pmin", "shear"), ("pmin", "alternate"),
                                              ("paper", "shear")])
def test_washboard_force_scales_with_normal_gravity(gradient, pattern):
    f1 = washboard_force(gradient, SHIFTS, g_normal=9.81, pattern=pattern)
    f2 = washboard_force(gradient, SHIFTS, g_normal=4.905, pattern=pattern)
    # amplitude comparable with the 0.34 m/s2 that drives the 2 degree case (Table 1)
    assert np.abs(f1).max() > 0.2
    np.testing.assert_allclose(f2, 0.5 * f1, rtol=1e-9, atol=1e-12)
    # zero on the aligned and the half-shifted lattice (symmetric neighbourhoods), odd in between
    assert abs(f1[0]) < 1e-9 and abs(f1[4]) < 1e-9
    np.testing.assert_allclose(f1[1:4], -f1[7:4:-1], atol=1e-9)


def test_bad_pattern():
    with pytest.raises(ValueError, match="pattern"):
        washboard_force("pmin", [0.1], pattern="zigzag")


def test_washboard_force_does_not_shrink_with_spacing():
    """The force per unit mass is set by g_n, not l0: refining the particles does not cure it."""
    coarse = washboard_force("pmin", SHIFTS, l0=1e-3, pattern="alternate")
    fine = washboard_force("pmin", SHIFTS, l0=2e-4, pattern="alternate")
    np.testing.assert_allclose(fine, coarse, rtol=1e-9, atol=1e-12)


def test_laplacian_on_a_sliding_lattice_reads_the_viscosity_low():
    """Eq. 6 with the lattice lambda is exact on the aligned lattice and about 1.3 % low on
    average over the shifts of a sliding one: the source of the ~2 % fast bias of every scheme."""
    shifts = np.linspace(0.0, 1.0, 21)[:-1]
    from mpsflow.diagnostics import sheared_laplacian_ratio

    ratio = sheared_laplacian_ratio("original", shifts)
    assert abs(ratio[0] - 1.0) < 1e-9
    assert 0.98 < ratio.mean() < 0.995
    hl = sheared_laplacian_ratio("khayyer_gotoh", shifts)
    assert abs(hl[0] - 1.0) < 1e-9
    assert abs(hl.mean() - 1.0) > abs(ratio.mean() - 1.0)  # the higher-order form is worse here


def test_least_squares_laplacian_reads_the_viscosity_right_on_a_sliding_lattice():
    shifts = np.linspace(0.0, 1.0, 21)[:-1]
    from mpsflow.diagnostics import sheared_laplacian_ratio

    np.testing.assert_allclose(sheared_laplacian_ratio("least_squares", shifts), 1.0, rtol=1e-9)
