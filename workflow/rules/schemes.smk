# Scheme studies: an ablation variant on the main study's grid and timing (the paper's study
# repeated with another scheme).  `snakemake -j2 schemes` -> results/schemes/{variant}/summary.nc,
# results/tables/schemes/{variant}/*.csv (the main tables and claims.csv).


rule schemes:
    input:
        scheme_outputs(),


rule simulate_scheme:
    output:
        "results/schemes/{variant}/runs/{case}/angle{angle}/dx{spacing}.nc",
    conda:
        "../envs/mpsflow.yaml"
    log:
        "logs/schemes/simulate/{variant}/{case}/angle{angle}/dx{spacing}.log",
    benchmark:
        "benchmarks/out/schemes/simulate/{variant}/{case}/angle{angle}/dx{spacing}.tsv"
    threads: config["threads"]
    priority: simulate_priority
    params:
        **simulate_params(None, variant_scheme()),
    shell:
        SIMULATE_SHELL


rule analyse_scheme:
    input:
        "results/schemes/{variant}/runs/{case}/angle{angle}/dx{spacing}.nc",
    output:
        "results/schemes/{variant}/analysis/{case}/angle{angle}/dx{spacing}.nc",
    conda:
        "../envs/mpsflow.yaml"
    log:
        "logs/schemes/analyse/{variant}/{case}/angle{angle}/dx{spacing}.log",
    benchmark:
        "benchmarks/out/schemes/analyse/{variant}/{case}/angle{angle}/dx{spacing}.tsv"
    params:
        analysis=analysis_params(None, lambda w: {"variant": w.variant}),
    script:
        "../scripts/analyse.py"


rule collect_scheme:
    input:
        scheme_analyses,
    output:
        "results/schemes/{variant}/summary.nc",
    conda:
        "../envs/mpsflow.yaml"
    log:
        "logs/schemes/collect/{variant}.log",
    benchmark:
        "benchmarks/out/schemes/collect/{variant}.tsv"
    params:
        config=lambda w: config_sections("scheme_studies", "ablation", *STUDY_SECTIONS),
    script:
        "../scripts/collect.py"


rule scheme_tables:
    input:
        "results/schemes/{variant}/summary.nc",
    output:
        [f"results/tables/schemes/{{variant}}/{t}.csv" for t in TABLE_FILES],
    conda:
        "../envs/mpsflow.yaml"
    log:
        "logs/schemes/tables/{variant}.log",
    benchmark:
        "benchmarks/out/schemes/tables/{variant}.tsv"
    params:
        outdir=lambda w, output: os.path.dirname(output[0]),
    script:
        "../scripts/tables.py"


rule scheme_claims:
    input:
        unpack(
            lambda w: {
                "summary": f"results/schemes/{w.variant}/summary.nc",
                **normal_gravity_input(w.variant),
            }
        ),
    output:
        "results/tables/schemes/{variant}/claims.csv",
    conda:
        "../envs/mpsflow.yaml"
    log:
        "logs/schemes/claims/{variant}.log",
    benchmark:
        "benchmarks/out/schemes/claims/{variant}.tsv"
    script:
        "../scripts/claims.py"
