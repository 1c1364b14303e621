"""Snakemake script: ensemble analyses -> results/ensemble.nc (mpsflow.summary.collect +
mpsflow.ensemble.ensemble_stats: members, mean / std / min / max, the delta_nu sign verdict)."""
import json
import sys
from pathlib import Path


sys.path.insert(0, str(Path(snakemake.scriptdir)))  # noqa: F821
from _log import redirect  # noqa: E402

from mpsflow import io  # noqa: E402
from mpsflow.ensemble import ensemble_stats  # noqa: E402
from mpsflow.summary import collect  # noqa: E402

redirect(snakemake)  # noqa: F821
analyses = io.load_datasets(snakemake.input)  # noqa: F821
p = snakemake.params  # noqa: F821
summary = collect(analyses, dims=p.dims, config=json.loads(p.config))
ens = ensemble_stats(summary, dim="seed")
ens.attrs["perturbation"] = float(p.perturbation)
ens.attrs["title"] = "mpsflow: seeded-perturbation ensembles of error and delta_nu"
io.write_netcdf_atomic(ens, snakemake.output[0])  # noqa: F821
print(f"collected {len(analyses)} runs into {snakemake.output[0]}")  # noqa: F821
print(ens["delta_nu_sign"].to_dataframe().to_string())
