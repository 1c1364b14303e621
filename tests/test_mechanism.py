"""mpsflow.mechanism: the washboard, the one-layer sliding model and the sheared Laplacians."""
import numpy as np
import pytest

from mpsflow import mechanism


def test_sliding_ratio_of_a_sinusoidal_washboard():
    """For f = A sin(2 pi s) the time-mean speed is sqrt(1 - (A/F)^2) of the free speed."""
    s = np.linspace(0.0, 1.0, 4097)[:-1]
    for a_over_f in (0.1, 0.5, 0.9):
        ratio = mechanism.sliding_ratio(1.0, a_over_f * np.sin(2 * np.pi * s))
        assert ratio == pytest.approx(np.sqrt(1 - a_over_f ** 2), rel=1e-6)
    assert mechanism.sliding_ratio(1.0, 1.01 * np.sin(2 * np.pi * s)) == 0.0
    assert mechanism.sliding_ratio(1.0, np.zeros(8)) == 1.0


def test_washboard_table_separates_the_two_error_terms():
    df = mechanism.washboard_table(spacings=(0.001, 0.0005)).set_index(
        ["pattern", "gradient", "spacing"])
    amp = df["amplitude"]
    # uniformly sheared: the P_min term vanishes, pmin and paper agree (the moment-matrix error)
    for l0 in (0.001, 0.0005):
        assert amp[("shear", "pmin", l0)] == pytest.approx(amp[("shear", "paper", l0)], rel=1e-9)
        assert amp[("shear", "pmin", l0)] > 0.3
        # alternate rows: Eq. 5 as printed is exact there, the P_min term is not
        assert amp[("alternate", "paper", l0)] < 1e-9
        assert amp[("alternate", "pmin", l0)] > 0.5
        for pat in ("shear", "alternate"):
            assert amp[(pat, "corrected", l0)] < 1e-9
    # the washboard averages to zero over one period
    assert np.all(np.abs(df["shift_mean"]) < 1e-9)


def test_sliding_table_pins_the_weakest_drive_only():
    df = mechanism.sliding_table(angles=(2, 15)).set_index("angle")
    assert df.loc[2.0, "pinned"] == 1 and df.loc[2.0, "speed_ratio"] == 0.0
    assert df.loc[15.0, "pinned"] == 0 and 0.95 < df.loc[15.0, "speed_ratio"] < 1.0


def test_laplacian_table_signs():
    df = mechanism.laplacian_table().set_index("laplacian")["mean"]
    assert df["original"] < 1.0 < df["khayyer_gotoh"]
    assert df["least_squares"] == pytest.approx(1.0, rel=1e-12)
