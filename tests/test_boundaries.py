import numpy as np

from mpsflow.kernels import FLUID, WALL
from mpsflow.scheme import RunParams, Scheme
from mpsflow.solver import Simulation


def _film_at_rest(**scheme):
    sim = Simulation(RunParams(case="falling_film", spacing=1e-3), Scheme(**scheme))
    sim.step(1e-4)  # computes pnd and the free-surface flags at (essentially) rest
    return sim


def test_mixed_criterion_flags_top_layer_only():
    sim = _film_at_rest()
    fl = sim.kind == FLUID
    top = fl & (np.abs(sim.y - sim.y[fl].max()) < 0.25e-3)
    assert np.all(sim.surface[top])
    assert not np.any(sim.surface[fl & ~top])
    assert not np.any(sim.surface[sim.kind == WALL])


def test_each_criterion_alone_is_looser():
    """With beta_count = 1 only Eq. 8 decides; with beta_pnd = 1 only the count decides.
    On the resting lattice both still flag the top layer and nothing deeper."""
    for opts in ({"surface_beta_count": 1.0}, {"surface_beta_pnd": 1.0}):
        sim = _film_at_rest(**opts)
        fl = sim.kind == FLUID
        ytop = sim.y[fl].max()
        assert np.all(sim.surface[fl & (sim.y > ytop - 0.25e-3)])
        assert not np.any(sim.surface[fl & (sim.y < ytop - 1.5e-3)])


def test_periodic_wrap_keeps_particles_in_box():
    sim = Simulation(RunParams(case="poiseuille", spacing=1e-3), Scheme())
    fl = sim.kind == FLUID
    sim.u[fl] = 3.0  # move ~0.3 mm per step: particles cross x = Lx every few steps
    for _ in range(10):
        sim.step(1e-4)
    assert sim.x.min() >= 0.0 and sim.x.max() < sim.Lx
    assert (sim.kind == FLUID).sum() == fl.sum()
