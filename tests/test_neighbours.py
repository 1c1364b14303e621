import numpy as np
import pytest

from mpsflow.kernels import DUMMY, FLUID
from mpsflow import neighbours
from mpsflow.neighbours import neighbour_list
from mpsflow.reference_operators import brute_force_pairs


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_verlet_list_equals_brute_force_across_periodic_boundary(seed):
    rng = np.random.default_rng(seed)
    Lx, n = 0.012, 600
    x = rng.uniform(0, Lx, n)
    y = rng.uniform(-0.002, 0.01, n)
    # put some particles right at both periodic edges
    x[:20] = rng.uniform(0, 1e-4, 20)
    x[20:40] = Lx - rng.uniform(1e-9, 1e-4, 20)
    kind = np.full(n, FLUID, dtype=np.int8)
    cutoff = 2.4e-3
    start, nbr, order = neighbour_list(x, y, kind, Lx, -0.003, 0.011, cutoff)
    got = {(i, int(j)) for i in range(n) for j in nbr[start[i]:start[i + 1]]}
    ref = brute_force_pairs(x, y, Lx, cutoff)
    assert got == ref
    assert any(abs(x[i] - x[j]) > Lx / 2 for i, j in ref), "test must cover wrapped pairs"
    assert sorted(order.tolist()) == list(range(n))
    # each row in increasing index (the particles here are in no cell order at all)
    assert all(np.all(np.diff(nbr[start[i]:start[i + 1]]) > 0) for i in range(n))


def test_dummy_rows_are_empty_but_dummies_are_neighbours():
    x = np.array([0.5e-3, 0.5e-3, 1.5e-3, 3.5e-3, 5.5e-3])
    y = np.array([0.0, -1e-3, 0.0, 0.0, 0.0])
    kind = np.array([FLUID, DUMMY, FLUID, FLUID, FLUID], dtype=np.int8)
    start, nbr, _ = neighbour_list(x, y, kind, 8e-3, -3e-3, 3e-3, 2.1e-3)
    assert start[2] - start[1] == 0
    assert 1 in nbr[start[0]:start[1]]


def test_too_short_periodic_box_is_refused():
    x = np.array([0.0]); y = np.array([0.0]); kind = np.zeros(1, dtype=np.int8)
    with pytest.raises(ValueError, match="periodic_length"):
        neighbour_list(x, y, kind, 5e-3, -1e-3, 1e-3, 2.1e-3)


@pytest.mark.parametrize("flow", ["random", "shear", "translation"])
def test_displacement_bounds_bound_every_pair_and_discount_a_common_drift(flow):
    """b of ``displacement_bounds``: |d_i - d_j| <= 2 b for every pair (brute force), b <= the
    largest displacement, and a displacement shared by all particles does not count."""
    rng = np.random.default_rng(3)
    n, Lx = 300, 0.012
    xref = rng.uniform(0, Lx, n)
    yref = rng.uniform(0, 0.01, n)
    if flow == "random":
        dx, dy = rng.normal(0, 1e-5, n), rng.normal(0, 1e-5, n)
    elif flow == "shear":  # a film over a wall: 0 at the wall, fastest at the top
        dx, dy = 4e-5 * yref / 0.01, np.zeros(n)
    else:
        dx, dy = np.full(n, 3e-5), np.full(n, -1e-5)
    x = np.mod(xref + dx, Lx)  # wrapped, as the solver keeps x: minimum image must undo it
    y = yref + dy
    xs, ys = xref - 1e-4, yref.copy()
    b, m = neighbours.displacement_bounds(x, y, xref, yref, xs, ys, Lx)
    rel = np.hypot(dx[:, None] - dx[None, :], dy[:, None] - dy[None, :])
    assert rel.max() <= 2 * b * (1 + 1e-12)
    assert b <= np.hypot(dx, dy).max() * (1 + 1e-12)  # never worse than the largest path
    assert m == pytest.approx(np.hypot(dx + 1e-4, dy).max(), rel=1e-9)
    if flow == "translation":
        assert b <= 1e-12 * Lx
    if flow == "shear":  # half the spread, not the fastest particle's path
        assert b == pytest.approx(0.5 * (dx.max() - dx.min()), rel=1e-9)
