"""Snakemake script: results/ablation{,_dt}.nc -> results/tables/{prefix}_*.csv (mpsflow.tables)."""
import sys
from pathlib import Path

import xarray as xr

sys.path.insert(0, str(Path(snakemake.scriptdir)))  # noqa: F821
from _log import redirect  # noqa: E402

from mpsflow.tables import ablation_tables  # noqa: E402

redirect(snakemake)  # noqa: F821
p = snakemake.params  # noqa: F821
ds = xr.load_dataset(snakemake.input[0])  # noqa: F821
written = ablation_tables(ds, p.outdir, prefix=p.prefix, column_dim=p.column_dim,
                          order_dim=p.order_dim)
expected = {Path(x).resolve() for x in snakemake.output}  # noqa: F821
missing = expected - {x.resolve() for x in written}
if missing:
    raise RuntimeError(f"ablation_tables() did not write {sorted(map(str, missing))}")
print("\n".join(map(str, written)))
