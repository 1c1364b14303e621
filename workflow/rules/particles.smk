# Particle pictures of the damping (issue 26): `snakemake -j2 particles` -> the runs of the
# `particles` block with particle snapshots (results/particles/runs/...), the figures
# results/figures/particles_{pressure_deviation,velocity_ratio,row_force}.png and the table
# results/tables/particles_row_force.csv (docs/damping.md §5).  One run per scheme preset, side
# by side; the numerics are mpsflow.snapshots and mpsflow.particle_plots.
include: "particles_common.smk"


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
        t_end=config["particles"]["t_end"],
        output_interval=config["particles"]["output_interval"],
        snapshot_interval=config["particles"]["snapshot_interval"],
        sets=lambda w: simulate_sets(w),
    shell:
        "NUMBA_NUM_THREADS={threads} OMP_NUM_THREADS={threads} "
        "mpsflow simulate --case {wildcards.case} --angle {wildcards.angle} "
        "--spacing {wildcards.spacing} --t-end {params.t_end} "
        "--output-interval {params.output_interval} --preset {wildcards.preset} {params.sets} "
        "--snapshot-interval {params.snapshot_interval} --threads {threads} --out {output} "
        "> {log} 2>&1"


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
