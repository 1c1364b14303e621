"""Snakemake script: one run file -> its analysis file (numerics in mpsflow.analysis)."""
import sys
from pathlib import Path

import xarray as xr

sys.path.insert(0, str(Path(snakemake.scriptdir)))  # noqa: F821
from _log import redirect  # noqa: E402

from mpsflow import io  # noqa: E402
from mpsflow.analysis import analyse_run  # noqa: E402

redirect(snakemake)  # noqa: F821
run = xr.load_dataset(snakemake.input[0])  # noqa: F821
ds = analyse_run(run, **snakemake.params.analysis)  # noqa: F821
io.write_netcdf_atomic(ds, snakemake.output[0])  # noqa: F821
print(f"error_pct={ds['error_pct'].values} delta_nu={ds['delta_nu'].values}")
