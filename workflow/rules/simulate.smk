# One MPS simulation per (case, angle, spacing): calls the package CLI, nothing else.
# Its params are only this run's options, so editing one spacing or angle reruns only its jobs.


rule simulate:
    output:
        "results/runs/{case}/angle{angle}/dx{spacing}.nc",
    conda:
        "../envs/mpsflow.yaml"
    log:
        "logs/simulate/{case}/angle{angle}/dx{spacing}.log",
    benchmark:
        "benchmarks/out/simulate/{case}/angle{angle}/dx{spacing}.tsv"
    threads: config["threads"]
    priority: simulate_priority
    params:
        t_end=lambda w: timing(w, "t_end"),
        output_interval=lambda w: timing(w, "output_interval"),
        sets=simulate_sets,
        checkpoint_every_s=config["checkpoint_every_s"],
    shell:
        "NUMBA_NUM_THREADS={threads} OMP_NUM_THREADS={threads} "
        "mpsflow simulate --case {wildcards.case} --angle {wildcards.angle} "
        "--spacing {wildcards.spacing} --t-end {params.t_end} "
        "--output-interval {params.output_interval} {params.sets} "
        "--checkpoint-every-s {params.checkpoint_every_s} --resume "
        "--threads {threads} --out {output} > {log} 2>&1"
