# Particle pictures of the damping: `snakemake -j2 particles` -> the runs of the
# `particles` block with particle snapshots (results/particles/runs/...), the figures
# results/figures/particles_{pressure_deviation,velocity_ratio,row_force}.png and the table
# results/tables/particles_row_force.csv (docs/damping.md §5).  One run per scheme preset, side
# by side; the numerics are mpsflow.snapshots and mpsflow.particle_plots.


rule particles:
    input:
        particles_outputs(),


rule simulate_particles:
    output:
        "results/particles/runs/{preset}/{case}/angle{angle}/dx{spacing}.nc",
    conda:
        "../envs/mpsflow.yaml"
    log:
        "logs/particles/simulate/{preset}/{case}/angle{angle}/dx{spacing}.log",
    benchmark:
        "benchmarks/out/particles/simulate/{preset}/{case}/angle{angle}/dx{spacing}.tsv"
    wildcard_constraints:
        preset="|".join(PRESETS),
    threads: config["threads"]
    params:
        **simulate_params(
            extra=lambda w: (
                f"--preset {w.preset} "
                f"--snapshot-interval {config['particles']['snapshot_interval']}"
            ),
            timing=config["particles"],
        ),
    shell:
        SIMULATE_SHELL


rule particle_figures:
    input:
        [particle_run_path(p) for p in config["particles"]["presets"]],
    output:
        pressure_deviation=report(
            "results/figures/particles_pressure_deviation.png",
            caption="../report/particles_pressure_deviation.rst",
            category="Particles",
        ),
        velocity_ratio=report(
            "results/figures/particles_velocity_ratio.png",
            caption="../report/particles_velocity_ratio.rst",
            category="Particles",
        ),
        row_force=report(
            "results/figures/particles_row_force.png",
            caption="../report/particles_row_force.rst",
            category="Particles",
        ),
        table="results/tables/particles_row_force.csv",
    conda:
        "../envs/mpsflow.yaml"
    log:
        "logs/particles/figures.log",
    benchmark:
        "benchmarks/out/particles/figures.tsv"
    params:
        names=config["particles"]["presets"],
        times=config["particles"]["times"],
        rows=config["particles"]["rows"],
        force_window_start=config["particles"]["force_window_start"],
    script:
        "../scripts/particle_figures.py"
