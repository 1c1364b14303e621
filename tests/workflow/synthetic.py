"""Synthetic run files of exactly the run-file contract (for tests without the solver).

``synthetic_run`` builds a dataset whose profiles are the series solution with a viscosity
``nu * (1 + damping)`` (so the expected delta_nu is known) plus optional seeded noise.
"""
from __future__ import annotations

import numpy as np
import xarray as xr

from mpsflow import io
from mpsflow.cases import CASES
from mpsflow.scheme import RunParams, Scheme


def synthetic_run(case="poiseuille", angle=5.0, spacing=0.001, t_end=0.2, output_interval=0.02,
                  damping=0.0, noise=0.0, seed=0, scheme=None, **run_kw) -> xr.Dataset:
    p = RunParams.from_dict(dict(case=case, angle=float(angle), spacing=float(spacing),
                                 t_end=float(t_end), output_interval=float(output_interval),
                                 **run_kw))
    sch = Scheme.from_dict(scheme or {})
    l0, L = p.spacing, p.L
    Fx, Fy = p.force
    n_out = int(round(p.t_end / p.output_interval))
    time = np.arange(n_out + 1) * p.output_interval
    if case == "poiseuille":
        n = int(round(L / l0)) - 1
    else:
        n = int(round(L / l0))
    y = np.arange(1, n + 1) * l0
    rng = np.random.default_rng(seed)
    if case == "poiseuille":
        L_eff = np.full(time.shape, L)
    else:
        L_eff = n * l0 + 0.5 * l0 + 1e-3 * l0 * np.sin(time)
    nu_eff = p.nu * (1.0 + damping)
    sol = CASES[case].solution
    y_mean = y[None, :] + 1e-3 * l0 * np.cos(time)[:, None] * (y[None, :] / L)
    vx = np.stack([sol(y_mean[i], time[i], Fx, nu_eff, L_eff[i]) for i in range(time.size)])
    if noise:
        vx = vx + noise * rng.standard_normal(vx.shape) * np.max(np.abs(vx))
    nx = int(round(p.periodic_length / l0))
    count = np.full(vx.shape, nx, dtype="i4")
    ds = xr.Dataset(
        {
            "vx": (("time", "y"), vx, {"units": "m s-1", "long_name": "x-averaged fluid velocity"}),
            "y_mean": (("time", "y"), y_mean, {"units": "m"}),
            "count": (("time", "y"), count, {"units": "1"}),
            "L_eff": ("time", L_eff, {"units": "m"}),
            "u_max": ("time", np.max(np.abs(vx), axis=1), {"units": "m s-1"}),
            "ppe_iterations": ("time", np.full(time.shape, 10.0), {"units": "1"}),
        },
        coords={"time": ("time", time, {"units": "s"}), "y": ("y", y, {"units": "m"})},
    )
    cfg = {"run": p.to_dict(), "scheme": sch.to_dict()}
    ds.attrs.update(io.provenance(cfg))
    ds.attrs.update(
        case=case, angle=p.angle, spacing=l0, L=L, periodic_length=p.periodic_length, nu=p.nu,
        rho=p.rho, g=p.g, normal_gravity_scale=p.normal_gravity_scale, F_x=Fx, F_y=Fy,
        n_fluid=int(n * nx), n_wall=nx * (2 if case == "poiseuille" else 1),
        n_dummy=nx * (4 if case == "poiseuille" else 2), steps=n_out * 10, wall_time_s=0.01,
        ppe_iterations_mean=10.0, ppe_iterations_max=12, synthetic=1,
    )
    return ds


#: simulated time of the runs of :func:`synthetic_grid`, per case
GRID_T_END = {"poiseuille": 0.6, "falling_film": 0.4}


def synthetic_grid(directory, t_spinup=None):
    """Synthetic runs of both cases at 2 and 5 deg, 0.5 and 1 mm, damped by 0.2 spacing / 1 mm,
    written to ``directory`` and read back (as the pipeline does): {(case, angle, spacing): run}."""
    from pathlib import Path

    out = {}
    for case in ("poiseuille", "falling_film"):
        for angle in (2.0, 5.0):
            for spacing in (0.0005, 0.001):
                ds = synthetic_run(case, angle, spacing, GRID_T_END[case], 0.02,
                                   damping=0.2 * spacing / 0.001)
                path = io.write_netcdf_atomic(ds, Path(directory) / f"{case}_{angle:g}_{spacing:g}.nc")
                out[(case, angle, spacing)] = xr.load_dataset(path)
    return out
