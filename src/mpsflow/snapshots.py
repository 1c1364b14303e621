"""Particle snapshots: the state of every particle at chosen output times, in the run file.

``SnapshotRecorder`` is attached to a ``Simulation`` (``sim.snapshots = SnapshotRecorder(...)``)
before ``run()``; the time loop calls ``on_output(sim)`` after each profile record, and every
``snapshot_interval`` the recorder copies position, velocity, pressure, particle number density
(PND), free-surface flag and the pressure-gradient acceleration -(1/rho) <grad P> (paper Eq. 5,
the corrector's term of §2.3) of every particle.  The solver sorts the particles by cell during a
run; the recorder stores them in the order of their ids (the initial layout of ``cases.py``), so
one particle is one index across snapshots.

Layout in the run's netCDF (README "Output contract"): dimensions ``snapshot_time`` and
``particle``; ``particle_kind(particle)`` (0 fluid, 1 wall, 2 dummy) and
``particle_x, particle_y, particle_u, particle_v, particle_pressure, particle_pnd,
particle_free_surface, particle_ax_pressure, particle_ay_pressure (snapshot_time, particle)``,
zlib-compressed.  The snapshot at t holds the state at the end of the step that ends at t: r, u
and P of that step's end; PND, free-surface flag and the gradient were evaluated at the step's
provisional positions r* (before the correction moved the particles by (dt^2/rho) <grad P>).
The snapshots stay in memory until the run file is written (65 bytes a particle and snapshot;
in the file, compressed, about half of that).  ``load_snapshots`` reads them back,
``SnapshotsMissing`` says a file has none.
"""
from __future__ import annotations

import math

import numpy as np
import xarray as xr

from .kernels import DUMMY, FLUID, WALL

KIND_NAMES = {FLUID: "fluid", WALL: "wall", DUMMY: "dummy"}

#: name in the file -> (solver attribute or buffer, units, long name)
FIELDS = {
    "particle_x": ("x", "m", "particle position, x (periodic, wrapped into [0, periodic_length))"),
    "particle_y": ("y", "m", "particle position, y (normal to the plate)"),
    "particle_u": ("u", "m s-1", "particle velocity, x component"),
    "particle_v": ("v", "m s-1", "particle velocity, y component"),
    "particle_pressure": ("p", "Pa", "particle pressure P (0 on the free surface and at dummies)"),
    "particle_pnd": ("pnd", "1", "particle number density n (paper Eq. 4) at r*; n0 in the "
                                 "attribute n0"),
    "particle_ax_pressure": ("gx", "m s-2", "pressure-gradient acceleration -(1/rho) <dP/dx> "
                                            "(paper Eq. 5, the step's gradient model) at r*"),
    "particle_ay_pressure": ("gy", "m s-2", "pressure-gradient acceleration -(1/rho) <dP/dy> "
                                            "(paper Eq. 5, the step's gradient model) at r*"),
}

#: values a snapshot chunk holds at most (chunks of whole snapshots, about 512 kB of float64)
_CHUNK_VALUES = 1 << 16


class SnapshotsMissing(ValueError):
    """A run file without particle snapshots (run with ``--snapshot-interval``)."""


def check_interval(snapshot_interval: float, output_interval: float, t_end: float) -> int:
    """Outputs per snapshot: ``snapshot_interval`` must be a whole multiple (>= 1) of
    ``output_interval`` and at most ``t_end``.  Raises ValueError naming the value otherwise."""
    dt, out = snapshot_interval, output_interval
    if isinstance(dt, bool) or not isinstance(dt, (int, float)) or not math.isfinite(dt) \
            or dt <= 0:
        raise ValueError(f"snapshot_interval={dt!r} must be a finite number > 0 (s)")
    ratio = dt / out
    every = int(round(ratio))
    if every < 1 or abs(ratio - every) > 1e-6 * max(ratio, 1.0):
        raise ValueError(f"snapshot_interval={dt!r} must be a whole multiple of "
                         f"output_interval={out!r} (ratio {ratio:.6g})")
    if dt > t_end * (1 + 1e-12):
        raise ValueError(f"snapshot_interval={dt!r} is longer than t_end={t_end!r}: the run "
                         f"would hold no snapshot")
    return every


class SnapshotRecorder:
    """Copies every particle's state each ``snapshot_interval`` (a multiple of the run's output
    interval, see ``check_interval``); ``add_to(ds)`` puts them into the run dataset."""

    def __init__(self, sim, snapshot_interval: float, output_interval: float | None = None,
                 t_end: float | None = None):
        prm = sim.params
        self.output_interval = prm.output_interval if output_interval is None else output_interval
        t_end = prm.t_end if t_end is None else t_end
        self.every = check_interval(snapshot_interval, self.output_interval, t_end)
        self.interval = float(snapshot_interval)
        self.rho = prm.rho
        self.n0 = sim.lc.n0
        self.kind = np.asarray(sim.layout.kind).copy()  # the layout is in id order
        self.times: list[float] = []
        self.data = {name: [] for name in FIELDS}
        self.surface: list[np.ndarray] = []

    def on_output(self, sim):
        """Called after each profile record: take a snapshot when t is a multiple of the
        snapshot interval (by the output count, so a run resumed part way stays aligned)."""
        k = int(round(sim.time / self.output_interval))
        if k > 0 and k % self.every == 0:
            self.record(sim)

    def record(self, sim):
        ids = sim.ids
        n = ids.size
        for name, (attr, _, _) in FIELDS.items():
            if attr in ("gx", "gy"):  # -(1/rho) <grad P>
                src = -sim._buf[attr] / self.rho
            else:
                src = getattr(sim, attr)
            out = np.empty(n)
            out[ids] = src
            self.data[name].append(out)
        surf = np.empty(n, dtype=np.int8)
        surf[ids] = sim.surface
        self.surface.append(surf)
        self.times.append(float(sim.time))

    def to_dataset(self) -> xr.Dataset:
        """The snapshot variables (see the module docstring), with their netCDF encoding."""
        nt, n = len(self.times), self.kind.size
        dims = ("snapshot_time", "particle")
        chunk = (max(1, min(nt, _CHUNK_VALUES // max(n, 1))), n)
        enc = dict(zlib=True, complevel=4, shuffle=True, chunksizes=chunk)
        vars_ = {}
        for name, (_, units, long_name) in FIELDS.items():
            arr = np.stack(self.data[name]) if nt else np.zeros((0, n))
            vars_[name] = xr.Variable(dims, arr, {"units": units, "long_name": long_name},
                                      encoding=dict(enc))
        surf = np.stack(self.surface) if nt else np.zeros((0, n), np.int8)
        vars_["particle_free_surface"] = xr.Variable(dims, surf, {
            "units": "1", "long_name": "free-surface flag (paper §2.2.2, Eqs. 8-9) at r*",
            "flag_values": np.array([0, 1], np.int8), "flag_meanings": "interior free_surface"},
            encoding=dict(enc))
        vars_["particle_pnd"].attrs["n0"] = self.n0
        kinds = sorted(KIND_NAMES)
        vars_["particle_kind"] = xr.Variable(("particle",), self.kind.astype(np.int8), {
            "long_name": "particle kind (§2.2.1: wall layer and two dummy layers)",
            "flag_values": np.array(kinds, np.int8),
            "flag_meanings": " ".join(KIND_NAMES[k] for k in kinds)})
        coords = {
            "snapshot_time": ("snapshot_time", np.asarray(self.times, float), {
                "units": "s", "long_name": "simulated time of the particle snapshot"}),
            "particle": ("particle", np.arange(n, dtype=np.int64), {
                "units": "1", "long_name": "particle id (index in the initial layout)"}),
        }
        ds = xr.Dataset(vars_, coords=coords)
        ds.attrs["snapshot_interval"] = self.interval
        return ds

    def add_to(self, run: xr.Dataset) -> xr.Dataset:
        """``run`` with the snapshot variables added (its own variables untouched)."""
        snap = self.to_dataset()
        out = run.copy()
        for name, var in snap.variables.items():
            out[name] = var
        out.attrs["snapshot_interval"] = self.interval
        return out


def has_snapshots(ds: xr.Dataset) -> bool:
    return "snapshot_time" in ds.dims and ds.sizes["snapshot_time"] > 0 and "particle_x" in ds


def load_snapshots(ds: xr.Dataset) -> xr.Dataset:
    """The snapshot part of a run dataset (``snapshot_time``, ``particle`` variables) with the
    run's attributes; raises ``SnapshotsMissing`` for a run without snapshots."""
    if not has_snapshots(ds):
        raise SnapshotsMissing("it holds no particle snapshots (write them with `mpsflow "
                               "simulate ... --snapshot-interval DT`)")
    names = [v for v in ds.data_vars if set(ds[v].dims) <= {"snapshot_time", "particle"}
             and ds[v].dims]
    out = ds[names]
    out.attrs = dict(ds.attrs)
    return out


def snapshot_index(ds: xr.Dataset, t: float) -> int:
    """Index of the snapshot nearest to ``t``; ValueError when ``t`` lies outside the
    snapshots' span (by more than half an interval)."""
    times = ds["snapshot_time"].values
    half = 0.5 * float(ds.attrs.get("snapshot_interval", 0.0)) + 1e-9 * max(1.0, abs(t))
    if not math.isfinite(t) or t < times[0] - half or t > times[-1] + half:
        raise ValueError(f"time={t!r} lies outside the run's snapshots ({times.size} from "
                         f"t = {times[0]:g} to {times[-1]:g} s)")
    return int(np.argmin(np.abs(times - t)))


def layer_index(y: np.ndarray, l0: float) -> np.ndarray:
    """Layer number j = round(y / l0) of each particle (``profiles.ProfileRecorder``'s rule)."""
    return np.rint(np.asarray(y) / l0).astype(np.int64)


def row_mean_ax_pressure(ds: xr.Dataset, row: int) -> np.ndarray:
    """Mean x-acceleration from the pressure gradient, -(1/rho) <dP/dx>, over the fluid
    particles of layer ``row`` (j = round(y / l0)) at each snapshot (m/s2): the washboard force
    of docs/damping.md §1 as it acts in the run.  NaN where the layer holds no particle."""
    fluid = ds["particle_kind"].values == FLUID
    l0 = float(ds.attrs["spacing"])
    ax = ds["particle_ax_pressure"].values[:, fluid]
    j = layer_index(ds["particle_y"].values[:, fluid], l0)
    sel = j == row
    cnt = sel.sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(sel, ax, 0.0).sum(axis=1) / np.where(cnt > 0, cnt, np.nan)
