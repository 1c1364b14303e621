"""Snakemake script: results/summary.nc -> results/tables/*.csv (mpsflow.tables.tables)."""
import sys
from pathlib import Path

import xarray as xr

sys.path.insert(0, str(Path(snakemake.scriptdir)))  # noqa: F821
from _log import redirect  # noqa: E402

from mpsflow.tables import tables  # noqa: E402

redirect(snakemake)  # noqa: F821
summary = xr.load_dataset(snakemake.input[0])  # noqa: F821
written = tables(summary, snakemake.params.outdir)  # noqa: F821
expected = {Path(p).resolve() for p in snakemake.output}  # noqa: F821
missing = expected - {p.resolve() for p in written}
if missing:
    raise RuntimeError(f"tables() did not write {sorted(map(str, missing))}")
print("\n".join(map(str, written)))
