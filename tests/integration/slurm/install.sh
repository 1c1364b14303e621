#!/usr/bin/env bash
# Install what the local one-node SLURM test needs: Debian's SLURM 22.05 daemons and clients,
# munge, and Snakemake's SLURM executor plugin.  Idempotent; needs root and apt-get.
#
#   bash tests/integration/slurm/install.sh
#
# PYTHON selects the interpreter whose pip gets the plugin (default: python3 on PATH).
set -euo pipefail

PYTHON=${PYTHON:-python3}
PLUGIN_SPEC=${MPSFLOW_SLURM_PLUGIN_SPEC:-snakemake-executor-plugin-slurm==2.8.0}

if [ "$(id -u)" -ne 0 ]; then
    echo "install.sh: needs root (apt-get install)" >&2
    exit 2
fi

need_apt=0
for exe in slurmctld slurmd sbatch squeue munged mungekey; do
    command -v "$exe" >/dev/null 2>&1 || need_apt=1
done
if [ "$need_apt" -eq 1 ]; then
    command -v apt-get >/dev/null 2>&1 || { echo "install.sh: no apt-get on this machine" >&2; exit 2; }
    export DEBIAN_FRONTEND=noninteractive
    timeout -k 10 300 apt-get update -q
    # slurm-wlm = slurmctld + slurmd + slurm-client; recommends (extra plugins, hdf5, rrd, ...) are not needed.
    timeout -k 10 600 apt-get install -y -q --no-install-recommends slurm-wlm munge
else
    echo "install.sh: SLURM and munge already installed"
fi

if ! "$PYTHON" -c "import snakemake_executor_plugin_slurm" >/dev/null 2>&1; then
    timeout -k 10 300 "$PYTHON" -m pip install -q "$PLUGIN_SPEC"
else
    echo "install.sh: snakemake-executor-plugin-slurm already installed"
fi

slurmctld -V
"$PYTHON" -m pip show snakemake-executor-plugin-slurm 2>/dev/null | sed -n 's/^Version: /snakemake-executor-plugin-slurm /p'
