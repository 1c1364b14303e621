# Sensitivity to the unstated L (channel width / film thickness): the named ablation variants at
# every L of `L_study`, with the ablation timing.  `snakemake -j2 L_study` -> results/L_study.nc,
# results/tables/L_study_*.csv (one column per L).


rule L_study:
    input:
        L_outputs(),


rule simulate_L:
    output:
        "results/L_study/runs/{variant}/L{L}/{case}/angle{angle}/dx{spacing}.nc",
    conda:
        "../envs/mpsflow.yaml"
    log:
        "logs/L_study/simulate/{variant}/L{L}/{case}/angle{angle}/dx{spacing}.log",
    benchmark:
        "benchmarks/out/L_study/simulate/{variant}/L{L}/{case}/angle{angle}/dx{spacing}.tsv"
    threads: config["threads"]
    priority: simulate_priority
    params:
        **simulate_params(ABLATION_TIMING, variant_scheme(), lambda w: {"L": float(w.L)}),
    shell:
        SIMULATE_SHELL


rule analyse_L:
    input:
        "results/L_study/runs/{variant}/L{L}/{case}/angle{angle}/dx{spacing}.nc",
    output:
        "results/L_study/analysis/{variant}/L{L}/{case}/angle{angle}/dx{spacing}.nc",
    conda:
        "../envs/mpsflow.yaml"
    log:
        "logs/L_study/analyse/{variant}/L{L}/{case}/angle{angle}/dx{spacing}.log",
    benchmark:
        "benchmarks/out/L_study/analyse/{variant}/L{L}/{case}/angle{angle}/dx{spacing}.tsv"
    params:
        analysis=analysis_params(ABLATION_TIMING, lambda w: {"variant": w.variant}),
    script:
        "../scripts/analyse.py"


rule collect_L:
    input:
        L_analyses,
    output:
        "results/L_study.nc",
    conda:
        "../envs/mpsflow.yaml"
    log:
        "logs/L_study/collect.log",
    benchmark:
        "benchmarks/out/L_study/collect.tsv"
    params:
        config=lambda w: config_sections("L_study", "ablation", *RUN_SECTIONS),
        dims=["variant", "L", "case", "angle", "spacing"],
    script:
        "../scripts/collect.py"


rule L_tables:
    input:
        "results/L_study.nc",
    output:
        [f"results/tables/L_study_{v}.csv" for v in ABLATION_TABLES],
    conda:
        "../envs/mpsflow.yaml"
    log:
        "logs/L_study/tables.log",
    benchmark:
        "benchmarks/out/L_study/tables.tsv"
    params:
        outdir=lambda w, output: os.path.dirname(output[0]),
        prefix="L_study",
        column_dim="L",
        order_dim="spacing",
    script:
        "../scripts/ablation_tables.py"
