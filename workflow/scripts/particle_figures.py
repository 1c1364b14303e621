"""Snakemake script: the particle runs -> the damping figures and the row-force table
(mpsflow.particle_plots; rule particle_figures)."""
import sys
from pathlib import Path

import xarray as xr

sys.path.insert(0, str(Path(snakemake.scriptdir)))  # noqa: F821
from _log import redirect  # noqa: E402

from mpsflow.io import write_text_atomic  # noqa: E402
from mpsflow.particle_plots import (plot_damping_field, plot_row_force,  # noqa: E402
                                    row_force_table)

redirect(snakemake)  # noqa: F821
p, out = snakemake.params, snakemake.output  # noqa: F821
runs = {name: xr.load_dataset(path) for name, path in zip(p.names, snakemake.input)}  # noqa: F821
print(plot_damping_field(runs, "pressure_deviation", p.times, out.pressure_deviation))
print(plot_damping_field(runs, "vx_ratio", p.times, out.velocity_ratio))
print(plot_row_force(runs, p.rows, out.row_force))
table = row_force_table(runs, p.rows, t_from=p.force_window_start)
print(write_text_atomic(table.to_csv(index=False), out.table))
print(table.to_string())
