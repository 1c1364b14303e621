"""Send a script's stdout/stderr to its Snakemake log file (I/O plumbing only)."""
import sys


def redirect(snakemake):
    if snakemake.log:
        fh = open(snakemake.log[0], "w", buffering=1)
        sys.stdout = sys.stderr = fh
