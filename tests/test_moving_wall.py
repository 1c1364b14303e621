"""moving_wall.py: the source of a moving wall in the viscous term, and a Couette run."""
import numpy as np
import pytest

from mpsflow import moving_wall
from mpsflow.cases import couette
from mpsflow.kernels import FLUID
from mpsflow.scheme import RunParams, Scheme, scheme_preset
from mpsflow.solver import Simulation


@pytest.mark.parametrize("preset", ["paper", "consistent"])
def test_fluid_moving_with_its_walls_has_no_viscous_term(preset):
    """Every wall at U and the fluid at U: <lap u> = A u - diag u + s = 0 at every fluid
    particle, so s = U (diag - row sums of A), for 'zero' and 'mirror' wall velocities."""
    prm = RunParams(case="couette", spacing=1e-3, perturbation=0.1, seed=3)
    sim = Simulation(prm, scheme_preset(preset))
    U = 0.02
    wall_u = np.where(sim.kind == FLUID, 0.0, U)
    s = moving_wall.source_at(sim.x, sim.y, sim.kind, sim.plane, sim.normal, sim.start, sim.nbr,
                              sim.re, sim.Lx, sim.lap_coef, sim.lap_mode, sim.wall_mode, sim.l0,
                              sim.surface, wall_u)
    fidx, ip, _, a, diag = sim.viscous_operator()
    rowsum = np.add.reduceat(a, ip[:-1]) * (np.diff(ip) > 0)
    np.testing.assert_allclose(s[fidx], U * (diag - rowsum), rtol=1e-10,
                               atol=1e-10 * np.abs(s).max())
    assert np.all(s[sim.kind != FLUID] == 0.0) and np.abs(s).max() > 0


def test_walls_at_rest_change_nothing():
    sim = Simulation(RunParams(case="poiseuille", spacing=1e-3), Scheme())
    assert sim._wall_u0 is None


@pytest.mark.parametrize("viscosity", ["explicit", "implicit"])
def test_couette_follows_the_series_solution(viscosity):
    """1 mm, 0.1 s: every layer within 1 % of U of the series solution at its mean height
    (the paper scheme gives 0.3 %)."""
    prm = RunParams(case="couette", spacing=1e-3, t_end=0.1, output_interval=0.05)
    sim = Simulation(prm, Scheme(viscosity=viscosity))
    ds = sim.run().to_dataset(sim)
    v = ds["vx"].values[-1]
    exact = couette.velocity(ds["y_mean"].values[-1], 0.1, 0.01, 1e-3, 0.012)
    assert np.abs(v - exact).max() < 0.01 * 0.01
    assert ds.attrs["U"] == 0.01
