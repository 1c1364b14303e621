# Snakemake workflow profile: run the mpsflow study on a SLURM cluster, one SLURM job per rule job.
#
#   pip install snakemake-executor-plugin-slurm       # once, in the environment that has mpsflow
#   snakemake --workflow-profile workflow/profiles/slurm            # the full study
#   snakemake --workflow-profile workflow/profiles/slurm --configfile config/quick.yaml
#
# Run it from a login node, inside tmux/screen: the snakemake process stays alive for the whole
# study, submitting jobs and polling their state.  The working directory (results/, logs/,
# .snakemake/) must be on a file system that the compute nodes share.  See docs/cluster.md.
#
# Every key is a snakemake command-line option without its leading "--"; a flag given on the
# command line overrides the key here.

executor: slurm
jobs: 100                    # SLURM jobs queued or running at once
latency-wait: 60             # seconds to wait for outputs to appear on a shared file system
printshellcmds: true

# squeue instead of sacct: works on clusters without accounting (no slurmdbd), where sacct fails
# and the plugin would wait forever.  The plugin itself falls back to sacct when the cluster's
# MinJobAge is below 3 x slurm-init-seconds-before-status-checks (jobs could vanish from squeue
# before they are seen finished).  With accounting you may prefer `sacct` for detailed failure
# reasons (out of memory, timeout) in snakemake's error messages.
slurm-status-command: squeue
slurm-init-seconds-before-status-checks: 40   # plugin default; 3 x 40 = 120 s <= MinJobAge (300 s default)

default-resources:
  mem_mb: 2000               # analyse, collect, tables, figures: small (measured < 300 MB)
  runtime: 15                # minutes
  # Edit for your cluster (or pass --default-resources slurm_partition=... on the command line):
  # slurm_partition: "standard"
  # slurm_account: "myproject"   # leave out where the cluster needs no account
  # slurm_extra: "'--qos=normal'"

# Threads: the simulate rule takes its thread count from the config key `threads`
# (config.yaml, default 1) and hands it to numba and to sbatch --cpus-per-task, so one place sets
# both.  To force a count for the cluster only:
# set-threads:
#   simulate: 4

set-resources:
  simulate: &simulation
    # One MPS run: ~230 MB resident at every spacing from 1 mm to 0.2 mm (measured).
    mem_mb: 1000
    # Minutes, from the spacing wildcard (metres: 0.001 = 1 mm).  Measured on a 2-core machine,
    # one thread, dt = 1e-4 s: 0.3-0.5 ms per step at 1 mm, 2-3.4 ms at 0.5 mm, 13-19 ms at
    # 0.2 mm (cost ~ l0^-2.3: particle count x PPE work).  The study's longest run is 5 s of
    # simulated time (Poiseuille, 50 000 steps): ~0.5 min at 1 mm, ~3 min at 0.5 mm, 11-16 min at
    # 0.2 mm (extrapolated from 200- and 1000-step runs).  The expression follows an l0^-2.5 law
    # with a 5-minute floor, at least 3x the measured cost: 1 mm -> 5, 0.8 mm -> 5, 0.5 mm -> 9,
    # 0.2 mm -> 84 minutes.  Each retry
    # (--retries N) multiplies it by the attempt number.  Raise the 1.5 for a longer t_end or
    # slower nodes.
    runtime: "attempt * max(5, int(1.5 * (0.001 / float(wildcards.spacing)) ** 2.5) + 1)"
  simulate_ablation: *simulation
