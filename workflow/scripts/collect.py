"""Snakemake script: every analysis file -> results/summary.nc (numerics in mpsflow.summary)."""
import json
import sys
from pathlib import Path


sys.path.insert(0, str(Path(snakemake.scriptdir)))  # noqa: F821
from _log import redirect  # noqa: E402

from mpsflow import io  # noqa: E402
from mpsflow.summary import collect  # noqa: E402

redirect(snakemake)  # noqa: F821
analyses = io.load_datasets(snakemake.input)  # noqa: F821
dims = snakemake.params.get("dims", ["case", "angle", "spacing"])  # noqa: F821
summary = collect(analyses, dims=dims, config=json.loads(snakemake.params.config))  # noqa: F821
io.write_netcdf_atomic(summary, snakemake.output[0])  # noqa: F821
print(f"collected {len(analyses)} runs into {snakemake.output[0]}")  # noqa: F821
