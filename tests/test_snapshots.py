"""Particle snapshots in the run file (mpsflow.snapshots): layout, id order across re-sorts,
the solver's state, profiles unchanged, bad intervals refused."""
import numpy as np
import pytest
import xarray as xr

from mpsflow.cases import build
from mpsflow.kernels import DUMMY, FLUID, WALL
from mpsflow.scheme import RunParams
from mpsflow.snapshots import (FIELDS, SnapshotRecorder, SnapshotsMissing, check_interval,
                               load_snapshots, row_mean_ax_pressure, snapshot_index)


def test_profiles_bitwise_identical_with_and_without_snapshots(snapshot_runs):
    with xr.open_dataset(snapshot_runs["with"]) as a, xr.open_dataset(snapshot_runs["without"]) as b:
        assert "snapshot_time" not in b.dims and "snapshot_time" in a.dims
        profile_vars = [v for v in b.variables]
        assert {"vx", "y_mean", "count", "L_eff", "u_max", "ppe_iterations", "dt",
                "n_surface"} <= set(profile_vars)
        for v in profile_vars:
            x, y = a[v].values, b[v].values
            assert x.dtype == y.dtype and x.shape == y.shape, v
            assert x.tobytes() == y.tobytes(), f"{v} differs with snapshots on"
        for k in ("steps", "neighbour_rebuilds", "neighbour_resorts", "ppe_iterations_mean"):
            assert a.attrs[k] == b.attrs[k], k


def test_snapshot_layout_units_and_compression(snapshot_runs):
    with xr.open_dataset(snapshot_runs["with"]) as ds:
        np.testing.assert_allclose(ds["snapshot_time"].values, np.arange(1, 11) * 0.02,
                                   rtol=0, atol=1e-12)
        assert ds.attrs["snapshot_interval"] == 0.02
        n = ds.sizes["particle"]
        assert n == ds.attrs["n_fluid"] + ds.attrs["n_wall"] + ds.attrs["n_dummy"]
        kind = ds["particle_kind"].values
        for k, name in ((FLUID, "n_fluid"), (WALL, "n_wall"), (DUMMY, "n_dummy")):
            assert (kind == k).sum() == ds.attrs[name]
        assert ds["particle_kind"].attrs["flag_meanings"] == "fluid wall dummy"
        for name in list(FIELDS) + ["particle_free_surface"]:
            var = ds[name]
            assert var.dims == ("snapshot_time", "particle"), name
            assert var.attrs["units"] and var.attrs["long_name"], name
            assert var.encoding["zlib"] and var.encoding["shuffle"], name
        assert ds["particle_pressure"].attrs["units"] == "Pa"
        assert ds["particle_pnd"].attrs["n0"] == pytest.approx(ds.attrs["n0"])
        fl = kind == FLUID
        # no pressure force on the boundary particles; the closed channel has no free surface
        assert np.all(ds["particle_ax_pressure"].values[:, ~fl] == 0)
        assert not ds["particle_free_surface"].values.any()
        # the hydrostatic support: mean pressure acceleration up ~ g cos(15 deg)
        ay = ds["particle_ay_pressure"].values[-1, fl].mean()
        assert ay == pytest.approx(-ds.attrs["F_y"], rel=0.05)


def test_particles_keep_their_index_across_resorts(snapshot_runs):
    """The solver re-sorted the particles by cell during the run; in the file a particle is one
    index: boundary particles stand still, fluid ones move between snapshots as their
    velocities say, and stay in their initial layer."""
    with xr.open_dataset(snapshot_runs["with"]) as ds:
        assert ds.attrs["neighbour_resorts"] > 2
        params = RunParams(case="poiseuille", angle=15.0, spacing=0.001, t_end=0.2)
        lay = build(params)
        kind = ds["particle_kind"].values
        np.testing.assert_array_equal(kind, lay.kind)
        x, y = ds["particle_x"].values, ds["particle_y"].values
        u = ds["particle_u"].values
        bnd = kind != FLUID
        assert np.all(x[:, bnd] == lay.x[bnd]) and np.all(y[:, bnd] == lay.y[bnd])
        fl = kind == FLUID
        lx, l0 = params.periodic_length, params.spacing
        step = np.diff(x[:, fl], axis=0)
        step -= lx * np.rint(step / lx)  # the periodic wrap
        assert np.abs(step).max() > 0.5 * l0  # they do move (so a mix-up would show)
        mid = 0.5 * (u[1:, fl] + u[:-1, fl]) * 0.02
        assert np.abs(step - mid).max() < 0.1 * np.abs(mid).max()
        assert np.abs(y[:, fl] - lay.y[fl]).max() < 0.5 * l0


def test_a_snapshot_is_the_solver_state_in_id_order():
    from mpsflow.solver import Simulation

    params = RunParams(case="poiseuille", angle=15.0, spacing=0.001, t_end=0.04,
                       output_interval=0.01)
    sim = Simulation(params)
    rec = SnapshotRecorder(sim, 0.02)
    sim.snapshots = rec
    sim.run()
    # the same state in another slot order (as a re-sort makes it), recorded by hand
    for name in ("x", "y", "u", "v", "p", "pnd", "surface", "ids"):
        setattr(sim, name, getattr(sim, name)[::-1].copy())
    for name in ("gx", "gy"):
        sim._buf[name] = sim._buf[name][::-1].copy()
    rec.record(sim)
    assert rec.times == pytest.approx([0.02, 0.04, 0.04])
    ds = rec.to_dataset()
    ids = sim.ids
    for name, (attr, _, _) in FIELDS.items():
        got = ds[name].values[-1][ids]
        want = (-sim._buf[attr] / params.rho) if attr in ("gx", "gy") else getattr(sim, attr)
        np.testing.assert_array_equal(got, want, err_msg=name)
        # the run's last step, recorded by the hook, is the same state
        np.testing.assert_array_equal(ds[name].values[1], ds[name].values[2], err_msg=name)
    assert np.any(ds["particle_ax_pressure"].values[-1] != 0)


@pytest.mark.parametrize("dt, expect", [
    (0.015, "whole multiple of output_interval=0.01"),
    (0.005, "whole multiple"),
    (0.0, "> 0"),
    (-0.02, "> 0"),
    (float("nan"), "finite"),
    (0.3, "longer than t_end=0.2"),
])
def test_check_interval_refuses(dt, expect):
    with pytest.raises(ValueError, match="snapshot_interval=") as err:
        check_interval(dt, 0.01, 0.2)
    assert expect in str(err.value)


def test_check_interval_accepts_multiples():
    assert check_interval(0.01, 0.01, 0.2) == 1
    assert check_interval(0.03, 0.01, 0.2) == 3
    assert check_interval(0.1, 0.01, 5.0) == 10  # 0.1 / 0.01 is 10.000000000000002


def test_a_run_without_snapshots_is_refused(snapshot_runs):
    with xr.open_dataset(snapshot_runs["without"]) as ds:
        with pytest.raises(SnapshotsMissing, match="--snapshot-interval"):
            load_snapshots(ds)
    with xr.open_dataset(snapshot_runs["with"]) as ds:
        snap = load_snapshots(ds)
        assert "vx" not in snap and "particle_x" in snap and snap.attrs["spacing"] == 0.001
        assert snapshot_index(snap, 0.1) == 4 and snapshot_index(snap, 0.109) == 4
        with pytest.raises(ValueError, match="outside"):
            snapshot_index(snap, 0.25)


def test_row_mean_ax_pressure_by_layer():
    """Layer j = round(y / l0) of the fluid particles, per snapshot; NaN where it is empty."""
    l0 = 1e-3
    y = np.array([[1.0, 1.1, 2.0, 0.0], [1.0, 2.4, 2.0, 0.0]]) * l0
    ax = np.array([[1.0, 3.0, 5.0, 100.0], [2.0, 4.0, 6.0, 100.0]])
    ds = xr.Dataset({"particle_y": (("snapshot_time", "particle"), y),
                     "particle_ax_pressure": (("snapshot_time", "particle"), ax),
                     "particle_kind": ("particle", np.array([FLUID, FLUID, FLUID, WALL]))},
                    attrs={"spacing": l0})
    np.testing.assert_array_equal(row_mean_ax_pressure(ds, 1), [2.0, 2.0])
    np.testing.assert_array_equal(row_mean_ax_pressure(ds, 2), [5.0, 5.0])
    assert np.all(np.isnan(row_mean_ax_pressure(ds, 0)))  # the wall's layer holds no fluid
