# Scheme ablation (issue 6): variant x normal_gravity_scale x case x angle x spacing.
# `snakemake -j2 ablation` -> results/ablation.nc (same measures as results/summary.nc), the
# tables results/tables/ablation_*.csv, the figures results/figures/ablation_*.png, and the
# dt study results/ablation_dt.nc (+ its tables and figure) when ablation.dt_study.variants is set.
# Variants are configured under `ablation.variants` (name -> Scheme options over `scheme`); the
# runs use `timing` overridden per case by `ablation.timing`.  See docs/pipeline.md.


include: "ablation_common.smk"


rule ablation:
    input:
        ablation_outputs(),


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
    priority: simulate_priority
    params:
        t_end=lambda w: ablation_timing(w.case)["t_end"],
        output_interval=lambda w: ablation_timing(w.case)["output_interval"],
        sets=lambda w: simulate_sets(
            w,
            scheme_extra=config["ablation"]["variants"][w.variant],
            run_extra={"normal_gravity_scale": float(w.ngs)},
        ),
        checkpoint_every_s=config["checkpoint_every_s"],
    shell:
        "NUMBA_NUM_THREADS={threads} OMP_NUM_THREADS={threads} "
        "mpsflow simulate --case {wildcards.case} --angle {wildcards.angle} "
        "--spacing {wildcards.spacing} --t-end {params.t_end} "
        "--output-interval {params.output_interval} {params.sets} "
        "--checkpoint-every-s {params.checkpoint_every_s} --resume "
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
        analysis=lambda w: ablation_analysis_params(
            w, config["ablation"]["timing"], {"variant": w.variant}
        ),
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
        config=lambda w: config_sections("ablation", *RUN_SECTIONS),
        dims=["variant", "normal_gravity_scale", "case", "angle", "spacing"],
    script:
        "../scripts/collect.py"


rule ablation_tables:
    input:
        "results/ablation.nc",
    output:
        [f"results/tables/ablation_{v}.csv" for v in ABLATION_TABLES],
    conda:
        "../envs/mpsflow.yaml"
    log:
        "logs/ablation/tables.log",
    benchmark:
        "benchmarks/out/ablation/tables.tsv"
    params:
        outdir=lambda w, output: os.path.dirname(output[0]),
        prefix="ablation",
        column_dim="spacing",
        order_dim="spacing",
    script:
        "../scripts/ablation_tables.py"


rule ablation_figures:
    input:
        "results/ablation.nc",
    output:
        normal_gravity="results/figures/ablation_{case}_normal_gravity.png",
        convergence="results/figures/ablation_{case}_convergence.png",
    conda:
        "../envs/mpsflow.yaml"
    log:
        "logs/ablation/figures_{case}.log",
    benchmark:
        "benchmarks/out/ablation/figures_{case}.tsv"
    script:
        "../scripts/ablation_figures.py"


# ---- dt study: the named variants at every dt_max (the dt_study block) -------------------------
rule ablation_dt:
    input:
        ablation_dt_outputs(),


rule simulate_ablation_dt:
    output:
        "results/ablation_dt/runs/{variant}/dt{dt}/{case}/angle{angle}/dx{spacing}.nc",
    conda:
        "../envs/mpsflow.yaml"
    log:
        "logs/ablation_dt/simulate/{variant}/dt{dt}/{case}/angle{angle}/dx{spacing}.log",
    benchmark:
        "benchmarks/out/ablation_dt/simulate/{variant}/dt{dt}/{case}/angle{angle}/dx{spacing}.tsv"
    threads: config["threads"]
    priority: simulate_priority
    params:
        t_end=lambda w: ablation_timing(w.case)["t_end"],
        output_interval=lambda w: ablation_timing(w.case)["output_interval"],
        sets=lambda w: simulate_sets(
            w,
            scheme_extra=dt_scheme_extra(w),
            run_extra={
                "normal_gravity_scale": float(config["ablation"]["dt_study"]["normal_gravity_scale"])
            },
        ),
        checkpoint_every_s=config["checkpoint_every_s"],
    shell:
        "NUMBA_NUM_THREADS={threads} OMP_NUM_THREADS={threads} "
        "mpsflow simulate --case {wildcards.case} --angle {wildcards.angle} "
        "--spacing {wildcards.spacing} --t-end {params.t_end} "
        "--output-interval {params.output_interval} {params.sets} "
        "--checkpoint-every-s {params.checkpoint_every_s} --resume "
        "--threads {threads} --out {output} > {log} 2>&1"


rule analyse_ablation_dt:
    input:
        dt_run_input,
    output:
        "results/ablation_dt/analysis/{variant}/dt{dt}/{case}/angle{angle}/dx{spacing}.nc",
    conda:
        "../envs/mpsflow.yaml"
    log:
        "logs/ablation_dt/analyse/{variant}/dt{dt}/{case}/angle{angle}/dx{spacing}.log",
    benchmark:
        "benchmarks/out/ablation_dt/analyse/{variant}/dt{dt}/{case}/angle{angle}/dx{spacing}.tsv"
    params:
        analysis=lambda w: ablation_analysis_params(
            w, config["ablation"]["timing"], {"variant": w.variant, "scheme_dt_max": float(w.dt)}
        ),
    script:
        "../scripts/analyse.py"


rule collect_ablation_dt:
    input:
        dt_analyses,
    output:
        "results/ablation_dt.nc",
    conda:
        "../envs/mpsflow.yaml"
    log:
        "logs/ablation_dt/collect.log",
    benchmark:
        "benchmarks/out/ablation_dt/collect.tsv"
    params:
        config=lambda w: config_sections("ablation", *RUN_SECTIONS),
        dims=["variant", "scheme_dt_max", "case", "angle", "spacing"],
    script:
        "../scripts/collect.py"


rule ablation_dt_tables:
    input:
        "results/ablation_dt.nc",
    output:
        [f"results/tables/ablation_dt_{v}.csv" for v in ABLATION_DT_TABLES],
    conda:
        "../envs/mpsflow.yaml"
    log:
        "logs/ablation_dt/tables.log",
    benchmark:
        "benchmarks/out/ablation_dt/tables.tsv"
    params:
        outdir=lambda w, output: os.path.dirname(output[0]),
        prefix="ablation_dt",
        column_dim="scheme_dt_max",
        order_dim="scheme_dt_max",
    script:
        "../scripts/ablation_tables.py"


rule ablation_dt_figure:
    input:
        "results/ablation_dt.nc",
    output:
        "results/figures/ablation_dt_convergence.png",
    conda:
        "../envs/mpsflow.yaml"
    log:
        "logs/ablation_dt/figure.log",
    benchmark:
        "benchmarks/out/ablation_dt/figure.tsv"
    script:
        "../scripts/ablation_figures.py"


include: "ensemble.smk"
