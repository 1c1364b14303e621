# Scheme ablation (issue 6): variant x normal_gravity_scale x case x angle x spacing.
# `snakemake -j2 ablation` -> results/ablation.nc (same measures as results/summary.nc).
# Variants are configured under `ablation.variants` (name -> Scheme options over `scheme`).


rule ablation:
    input:
        ablation_targets(),


rule simulate_ablation:
    output:
        "results/ablation/runs/{variant}/ngs{ngs}/{case}/angle{angle}/dx{spacing}.nc",
    conda:
        "../envs/mpsflow.yaml"
    log:
        "logs/ablation/simulate/{variant}/ngs{ngs}/{case}/angle{angle}/dx{spacing}.log",
    benchmark:
        "benchmarks/out/ablation/simulate/{variant}/ngs{ngs}/{case}/angle{angle}/dx{spacing}.tsv"
    threads: config["threads"]
    params:
        t_end=lambda w: timing(w, "t_end"),
        output_interval=lambda w: timing(w, "output_interval"),
        sets=lambda w: simulate_sets(
            w,
            scheme_extra=config["ablation"]["variants"][w.variant],
            run_extra={"normal_gravity_scale": float(w.ngs)},
        ),
    shell:
        "NUMBA_NUM_THREADS={threads} OMP_NUM_THREADS={threads} "
        "mpsflow simulate --case {wildcards.case} --angle {wildcards.angle} "
        "--spacing {wildcards.spacing} --t-end {params.t_end} "
        "--output-interval {params.output_interval} {params.sets} "
        "--threads {threads} --out {output} > {log} 2>&1"


rule analyse_ablation:
    input:
        "results/ablation/runs/{variant}/ngs{ngs}/{case}/angle{angle}/dx{spacing}.nc",
    output:
        "results/ablation/analysis/{variant}/ngs{ngs}/{case}/angle{angle}/dx{spacing}.nc",
    conda:
        "../envs/mpsflow.yaml"
    log:
        "logs/ablation/analyse/{variant}/ngs{ngs}/{case}/angle{angle}/dx{spacing}.log",
    benchmark:
        "benchmarks/out/ablation/analyse/{variant}/ngs{ngs}/{case}/angle{angle}/dx{spacing}.tsv"
    params:
        analysis=lambda w: {**analysis_params(w), "labels": {"variant": w.variant}},
    script:
        "../scripts/analyse.py"


rule collect_ablation:
    input:
        ablation_analyses,
    output:
        "results/ablation.nc",
    conda:
        "../envs/mpsflow.yaml"
    log:
        "logs/ablation/collect.log",
    benchmark:
        "benchmarks/out/ablation/collect.tsv"
    params:
        config=lambda w: json.dumps(config, sort_keys=True),
        dims=["variant", "normal_gravity_scale", "case", "angle", "spacing"],
    script:
        "../scripts/collect.py"
