"""ParaView output of the particle snapshots: one VTU per snapshot and a PVD time series.

Each VTU (written by meshio) holds the particles as vertex cells, in id order, with the point
fields ``velocity`` and ``pressure_acceleration`` (3-vectors, z = 0: ParaView's glyphs and
streamlines take them as they are), ``pressure``, ``pnd``, ``pnd_over_n0``, ``free_surface``,
``kind`` (0 fluid, 1 wall, 2 dummy) and ``id``.  The times are in the PVD, VTK's collection
index (``<DataSet timestep=... file=...>`` per snapshot, a few lines of XML that meshio does not
write; meshio's VTU writer leaves out field data, so a VTU holds no time of its own): the file to
open in ParaView.
"""
from __future__ import annotations

import os
import shutil
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

import meshio
import numpy as np
import xarray as xr

from .snapshots import load_snapshots


def snapshot_mesh(ds: xr.Dataset, i: int) -> meshio.Mesh:
    """The particles of snapshot i of a run dataset as a meshio point cloud."""
    n = ds.sizes["particle"]
    v = ds.isel(snapshot_time=i)
    zeros = np.zeros(n)
    points = np.column_stack([v["particle_x"].values, v["particle_y"].values, zeros])
    n0 = float(ds["particle_pnd"].attrs["n0"])
    point_data = {
        "velocity": np.column_stack([v["particle_u"].values, v["particle_v"].values, zeros]),
        "pressure_acceleration": np.column_stack([v["particle_ax_pressure"].values,
                                                  v["particle_ay_pressure"].values, zeros]),
        "pressure": v["particle_pressure"].values,
        "pnd": v["particle_pnd"].values,
        "pnd_over_n0": v["particle_pnd"].values / n0,
        "free_surface": v["particle_free_surface"].values.astype(np.int8),
        "kind": ds["particle_kind"].values.astype(np.int8),
        "id": ds["particle"].values.astype(np.int64),
    }
    return meshio.Mesh(points, [("vertex", np.arange(n).reshape(-1, 1))], point_data=point_data)


def pvd_text(entries) -> str:
    """The PVD collection of (time, file name) entries."""
    root = ET.Element("VTKFile", type="Collection", version="0.1", byte_order="LittleEndian")
    coll = ET.SubElement(root, "Collection")
    for t, name in entries:
        ET.SubElement(coll, "DataSet", timestep=repr(float(t)), group="", part="0", file=name)
    ET.indent(root)
    return ET.tostring(root, encoding="unicode", xml_declaration=True) + "\n"


def read_pvd(path) -> list[tuple[float, Path]]:
    """(time, VTU path) of each entry of a PVD file."""
    path = Path(path)
    root = ET.parse(path).getroot()
    return [(float(d.get("timestep")), path.parent / d.get("file"))
            for d in root.iter("DataSet")]


def export_vtk(run: xr.Dataset, directory, stem: str = "particles") -> Path:
    """Write ``{stem}_{k:05d}.vtu`` per snapshot and ``{stem}.pvd`` into ``directory``; returns
    the PVD path.  The files are written in a staging directory inside ``directory`` and moved
    into place when all are complete, the PVD last, so a failure while writing leaves none of
    them (and no directory that was not there before).
    Raises ``snapshots.SnapshotsMissing`` for a run without snapshots."""
    ds = load_snapshots(run)
    directory = Path(directory)
    created = directory  # the outermost directory this call creates (None: it exists)
    while not created.parent.exists():
        created = created.parent
    created = None if directory.exists() else created
    directory.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=f".{stem}.", suffix=".tmp", dir=directory))
    try:
        entries = []
        for i, t in enumerate(ds["snapshot_time"].values):
            name = f"{stem}_{i:05d}.vtu"
            meshio.write(stage / name, snapshot_mesh(ds, i), file_format="vtu", binary=True,
                         compression="zlib")
            entries.append((float(t), name))
        (stage / f"{stem}.pvd").write_text(pvd_text(entries))
        umask = os.umask(0)
        os.umask(umask)
        for _, name in entries + [(None, f"{stem}.pvd")]:
            os.chmod(stage / name, 0o666 & ~umask)
            os.replace(stage / name, directory / name)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        if created is not None:
            shutil.rmtree(created, ignore_errors=True)
        raise
    shutil.rmtree(stage, ignore_errors=True)
    return directory / f"{stem}.pvd"
