"""ParaView export (mpsflow.paraview): VTU per snapshot + PVD, read back with meshio."""
import meshio
import numpy as np
import pytest
import xarray as xr

from mpsflow.cli import main
from mpsflow.paraview import export_vtk, pvd_text, read_pvd
from mpsflow.snapshots import SnapshotsMissing


def test_vtu_round_trip_fields_and_times(snapshot_runs, tmp_path):
    out = tmp_path / "vtk"
    assert main(["export", str(snapshot_runs["with"]), "--vtk", str(out)]) == 0
    entries = read_pvd(out / "with.pvd")
    with xr.open_dataset(snapshot_runs["with"]) as ds:
        times = ds["snapshot_time"].values
        assert [t for t, _ in entries] == [float(t) for t in times]  # repr: exact
        assert sorted(p.name for p in out.iterdir()) == sorted(
            [f"with_{i:05d}.vtu" for i in range(times.size)] + ["with.pvd"])
        n0 = ds["particle_pnd"].attrs["n0"]
        for i, (t, path) in enumerate(entries):
            m = meshio.read(path)
            v = ds.isel(snapshot_time=i)
            np.testing.assert_array_equal(m.points[:, 0], v["particle_x"].values)
            np.testing.assert_array_equal(m.points[:, 1], v["particle_y"].values)
            assert np.all(m.points[:, 2] == 0)
            assert m.cells[0].type == "vertex" and len(m.cells[0].data) == ds.sizes["particle"]
            pd = m.point_data
            np.testing.assert_array_equal(pd["velocity"][:, 0], v["particle_u"].values)
            np.testing.assert_array_equal(pd["velocity"][:, 1], v["particle_v"].values)
            np.testing.assert_array_equal(pd["pressure"], v["particle_pressure"].values)
            np.testing.assert_array_equal(pd["pnd"], v["particle_pnd"].values)
            np.testing.assert_allclose(pd["pnd_over_n0"], v["particle_pnd"].values / n0)
            np.testing.assert_array_equal(pd["pressure_acceleration"][:, 0],
                                          v["particle_ax_pressure"].values)
            np.testing.assert_array_equal(pd["pressure_acceleration"][:, 1],
                                          v["particle_ay_pressure"].values)
            np.testing.assert_array_equal(pd["free_surface"], v["particle_free_surface"].values)
            np.testing.assert_array_equal(pd["kind"], ds["particle_kind"].values)
            np.testing.assert_array_equal(pd["id"], ds["particle"].values)


def test_export_refuses_a_run_without_snapshots_and_writes_nothing(snapshot_runs, tmp_path):
    with xr.open_dataset(snapshot_runs["without"]) as ds:
        with pytest.raises(SnapshotsMissing):
            export_vtk(ds.load(), tmp_path / "vtk")
    assert list(tmp_path.iterdir()) == []


def test_a_failed_export_leaves_nothing(snapshot_runs, tmp_path, monkeypatch):
    calls = []

    def broken(path, mesh, **kw):
        calls.append(path)
        if len(calls) == 3:
            raise OSError("disk full")
        return real(path, mesh, **kw)

    real = meshio.write
    monkeypatch.setattr(meshio, "write", broken)
    with xr.open_dataset(snapshot_runs["with"]) as ds:
        with pytest.raises(OSError, match="disk full"):
            export_vtk(ds.load(), tmp_path / "new" / "vtk")
    assert list(tmp_path.iterdir()) == []  # neither files nor the directories it made


def test_pvd_text():
    text = pvd_text([(0.1, "a_00000.vtu"), (0.30000000000000004, "a_00001.vtu")])
    assert text.startswith("<?xml") and 'type="Collection"' in text
    assert 'timestep="0.30000000000000004" group="" part="0" file="a_00001.vtu"' in text
