"""Particles -> velocity profile v_x(y, t): the x-average of each fluid particle layer.

A fluid particle belongs to layer j = round(y / l0) (clipped to the case's layers), the layer
that it started in on the lattice of ``cases``.  The recorder also keeps the layers' mean
heights, so a free surface's height L_eff = (top-layer mean height) + l0/2 is measured (the
case's ``surface_rule``), and the time series of the case's own ``record`` hook.
"""
from __future__ import annotations

import json

import numpy as np
import xarray as xr

from .cases import get as get_case
from .io import host_description, provenance
from .kernels import FLUID


class ProfileRecorder:
    def __init__(self, sim):
        self.layer_y = sim.layout.layer_y
        self.j0 = int(round(self.layer_y[0] / sim.l0)) if self.layer_y.size else 0
        self.l0 = sim.l0
        self.times, self.vx, self.ymean, self.count = [], [], [], []
        self.umax, self.ppe, self.dt, self.nsurf = [], [], [], []
        self.case = get_case(sim.params.case)
        self.extra = {name: [] for name in self.case.series}

    def record(self, sim, ppe_mean: float, dt: float):
        fl = sim.kind == FLUID
        y = sim.y[fl]
        nl = self.layer_y.size
        if nl:  # a flow without layers (no layer_y) records no profile
            j = np.clip(np.rint(y / self.l0).astype(np.int64) - self.j0, 0, nl - 1)
            cnt = np.bincount(j, minlength=nl).astype(float)
            with np.errstate(invalid="ignore", divide="ignore"):
                self.vx.append(np.bincount(j, weights=sim.u[fl], minlength=nl) / cnt)
                self.ymean.append(np.bincount(j, weights=y, minlength=nl) / cnt)
            self.count.append(cnt)
        self.times.append(sim.time)
        self.umax.append(float(np.sqrt((sim.u[fl] ** 2 + sim.v[fl] ** 2).max())))
        self.ppe.append(ppe_mean)
        self.dt.append(dt)
        self.nsurf.append(int((sim.surface & fl).sum()))
        if self.case.record is not None:
            for name, val in self.case.record(sim, self).items():
                self.extra[name].append(val)

    def to_dataset(self, sim, extra_attrs: dict | None = None) -> xr.Dataset:
        """The per-run dataset of the output contract (README, 'Output contract')."""
        prm = sim.params
        t = np.asarray(self.times)
        case = self.case
        layers = self.layer_y.size > 0
        shape = (t.size, self.layer_y.size)
        ymean = np.asarray(self.ymean) if layers else np.zeros(shape)
        if case.surface_rule:
            L_eff = ymean[:, -1] + 0.5 * self.l0
        else:
            L_eff = np.full(t.size, case.run_length(prm) if case.run_length else np.nan)
        leff_doc = case.leff_doc
        ds = xr.Dataset(
            data_vars=dict(
                vx=(("time", "y"), np.asarray(self.vx) if layers else np.zeros(shape), {
                    "units": "m s-1", "long_name": "x-averaged fluid velocity of the particle layer",
                    "standard_name": "x_velocity"}),
                y_mean=(("time", "y"), ymean, {
                    "units": "m", "long_name": "mean height of the layer's particles"}),
                count=(("time", "y"), np.asarray(self.count) if layers else np.zeros(shape), {
                    "units": "1", "long_name": "number of fluid particles in the layer"}),
                L_eff=(("time",), L_eff, {
                    "units": "m", "long_name": "length used in the series solution",
                    "description": leff_doc}),
                u_max=(("time",), np.asarray(self.umax), {
                    "units": "m s-1", "long_name": "largest fluid particle speed"}),
                ppe_iterations=(("time",), np.asarray(self.ppe), {
                    "units": "1", "long_name": "mean PPE solver iterations over the interval"}),
                dt=(("time",), np.asarray(self.dt), {
                    "units": "s", "long_name": "time step used in the interval ending here"}),
                n_surface=(("time",), np.asarray(self.nsurf), {
                    "units": "1", "long_name": "fluid particles flagged as free surface"}),
            ),
            coords=dict(
                time=("time", t, {"units": "s", "long_name": "simulated time"}),
                y=("y", self.layer_y.astype(float), {
                    "units": "m", "long_name": "nominal height of the fluid particle layer",
                    "description": "wall particles at y = 0 (and y = L for the channel)"}),
            ),
        )
        if not layers:  # no layer profile: the flow's own series (Case.record) instead
            ds = ds.drop_vars(["vx", "y_mean", "count", "L_eff", "y"])
        for name, attrs in case.series.items():
            ds[name] = (("time",), np.asarray(self.extra[name], dtype=float), dict(attrs))
        fx, fy = prm.force
        config = {"run": prm.to_dict(), "scheme": sim.scheme.to_dict()}
        attrs = provenance(config)
        angle = f", angle {prm.angle:g} deg" if case.inclined else ""
        attrs.update(
            title=f"MPS {prm.case} run{angle}, spacing {prm.spacing:g} m",
            case=prm.case, angle=prm.angle, spacing=prm.spacing, L=prm.L,
            periodic_length=prm.periodic_length, nu=prm.nu, rho=prm.rho, g=prm.g,
            normal_gravity_scale=prm.normal_gravity_scale, F_x=fx, F_y=fy,
            perturbation=prm.perturbation, seed=prm.seed,
        )
        if not case.inclined:
            del attrs["angle"]
        if case.run_attrs is not None:
            attrs.update(case.run_attrs(prm))
        for k, v in sim.scheme.to_dict().items():
            attrs[f"scheme_{k}"] = int(v) if isinstance(v, bool) else v
        for k, v in sim.stats().items():
            attrs[k] = v
        attrs["phase_seconds"] = json.dumps({k: round(v, 6) for k, v in sim.timers.items()})
        attrs["host"] = host_description()  # what wall_time_s was measured on
        if extra_attrs:
            attrs.update(extra_attrs)
        ds.attrs = attrs
        return ds
