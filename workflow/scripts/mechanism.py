"""Snakemake script: -> results/tables/mechanism_*.csv (mpsflow.mechanism.write_tables)."""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(snakemake.scriptdir)))  # noqa: F821
from _log import redirect  # noqa: E402

from mpsflow.mechanism import write_tables  # noqa: E402

redirect(snakemake)  # noqa: F821
print("\n".join(map(str, write_tables(snakemake.params.outdir))))  # noqa: F821
