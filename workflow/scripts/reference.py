"""Snakemake script: the study's tables -> docs/results/ (mpsflow.reference.write_reference)."""
import json
import sys
from pathlib import Path

import xarray as xr

sys.path.insert(0, str(Path(snakemake.scriptdir)))  # noqa: F821
from _log import redirect  # noqa: E402

from mpsflow.reference import write_reference  # noqa: E402

redirect(snakemake)  # noqa: F821
p = snakemake.params  # noqa: F821
summaries = {name: xr.load_dataset(path) for name, path in p.summaries.items()}
written = write_reference(p.tables, p.outdir, summaries, json.loads(p.config))
print("\n".join(map(str, written)))
