"""Snakemake script: a summary (+ its normal-gravity runs) -> claims.csv (mpsflow.claims)."""
import sys
from pathlib import Path

import xarray as xr

sys.path.insert(0, str(Path(snakemake.scriptdir)))  # noqa: F821
from _log import redirect  # noqa: E402

from mpsflow.claims import write_claims  # noqa: E402

redirect(snakemake)  # noqa: F821
summary = xr.load_dataset(snakemake.input.summary)  # noqa: F821
ng = snakemake.input.get("normal_gravity")  # noqa: F821
normal_gravity = xr.load_dataset(ng) if ng else None
print(write_claims(summary, normal_gravity, snakemake.output[0]))  # noqa: F821
