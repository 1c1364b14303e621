"""Snakemake script: ablation figures (mpsflow.plots).

rule ablation_figures: results/ablation.nc -> ablation_{case}_{normal_gravity,convergence}.png;
rule ablation_dt_figure: results/ablation_dt.nc -> ablation_dt_convergence.png.
"""
import sys
from pathlib import Path

import xarray as xr

sys.path.insert(0, str(Path(snakemake.scriptdir)))  # noqa: F821
from _log import redirect  # noqa: E402

from mpsflow.plots import (plot_ablation_convergence, plot_ablation_dt,  # noqa: E402
                           plot_ablation_normal_gravity)

redirect(snakemake)  # noqa: F821
ds = xr.load_dataset(snakemake.input[0])  # noqa: F821
if snakemake.rule == "ablation_dt_figure":  # noqa: F821
    print(plot_ablation_dt(ds, snakemake.output[0]))  # noqa: F821
else:
    case = snakemake.wildcards.case  # noqa: F821
    print(plot_ablation_normal_gravity(ds, case, snakemake.output.normal_gravity))  # noqa: F821
    print(plot_ablation_convergence(ds, case, snakemake.output.convergence))  # noqa: F821
