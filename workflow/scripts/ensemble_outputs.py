"""Snakemake script: results/ensemble.nc -> results/tables/ensemble.csv (rule ensemble_table) or
results/figures/ensemble_{delta_nu,error}.png (rule ensemble_figures)."""
import sys
from pathlib import Path

import xarray as xr

sys.path.insert(0, str(Path(snakemake.scriptdir)))  # noqa: F821
from _log import redirect  # noqa: E402

from mpsflow.plots import plot_ensemble  # noqa: E402
from mpsflow.ensemble import write_ensemble_table  # noqa: E402

redirect(snakemake)  # noqa: F821
ens = xr.load_dataset(snakemake.input[0])  # noqa: F821
if snakemake.rule == "ensemble_table":  # noqa: F821
    print(write_ensemble_table(ens, snakemake.output[0]))  # noqa: F821
else:
    print(plot_ensemble(ens, snakemake.output.delta_nu, var="delta_nu"))  # noqa: F821
    print(plot_ensemble(ens, snakemake.output.error_pct, var="error_pct"))  # noqa: F821
