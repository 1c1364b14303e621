"""Snakemake script: the validation runs -> results/validation.nc, a table and a figure per
flow (mpsflow.validation)."""
import json
import sys
from pathlib import Path

import xarray as xr

sys.path.insert(0, str(Path(snakemake.scriptdir)))  # noqa: F821
from _log import redirect  # noqa: E402

from mpsflow.io import write_netcdf_atomic  # noqa: E402
from mpsflow.validation import collect, write_figures, write_tables  # noqa: E402

redirect(snakemake)  # noqa: F821
sm = snakemake  # noqa: F821
entries = [(case, preset, float(spacing), xr.load_dataset(path))
           for (case, preset, spacing), path in zip(sm.params.runs, sm.input.runs)]
twins = [(case, preset, float(spacing), int(k), xr.load_dataset(path))
         for (case, preset, spacing, k), path in zip(sm.params.twins, sm.input.twins)]
ds = collect(entries, config=json.loads(sm.params.config), twins=twins)
print(write_netcdf_atomic(ds, sm.output.nc))
print(write_tables(ds, Path(sm.output.tables[0]).parent))
print(write_figures(ds, Path(sm.output.figures[0]).parent))
