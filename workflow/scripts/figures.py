"""Snakemake script: results/summary.nc -> the figures of one case (mpsflow.plots)."""
import sys
from pathlib import Path

import xarray as xr

sys.path.insert(0, str(Path(snakemake.scriptdir)))  # noqa: F821
from _log import redirect  # noqa: E402

from mpsflow.plots import FIGURES  # noqa: E402

redirect(snakemake)  # noqa: F821
case = snakemake.wildcards.case  # noqa: F821
summary = xr.load_dataset(snakemake.input[0])  # noqa: F821
for name, plot in FIGURES.items():
    print(plot(summary, case, getattr(snakemake.output, name)))  # noqa: F821
