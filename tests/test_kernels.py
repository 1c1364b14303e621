import numpy as np
import pytest

from mpsflow.kernels import LatticeConstants, lattice_offsets, weight, weight_count


def test_weight_eq3_values_and_support():
    re = 2.1
    assert weight(1.0, re) == pytest.approx(1.1)
    assert weight(2.0, re) == pytest.approx(0.05)
    assert weight(2.1, re) == 0.0 and weight(3.0, re) == 0.0
    assert weight_count(2.0, re) == 1.0 and weight_count(2.1, re) == 0.0


def test_lattice_constants_re21():
    lc = LatticeConstants(1e-3, 2.1)
    # 12 neighbours inside 2.1 l0: 4 at l0, 4 at sqrt(2) l0, 4 at 2 l0
    assert lc.count0 == 12 == len(lattice_offsets(2.1))
    n0 = 4 * 1.1 + 4 * (2.1 / np.sqrt(2) - 1) + 4 * 0.05
    assert lc.n0 == pytest.approx(n0, rel=1e-14)
    lam = (4 * 1.1 * 1 + 4 * (2.1 / np.sqrt(2) - 1) * 2 + 4 * 0.05 * 4) / n0 * 1e-6
    assert lc.lam == pytest.approx(lam, rel=1e-14)
    # lambda scales with l0^2, n0 does not depend on l0
    lc2 = LatticeConstants(2e-4, 2.1)
    assert lc2.n0 == pytest.approx(lc.n0, rel=1e-14)
    assert lc2.lam == pytest.approx(lc.lam * 0.04, rel=1e-12)
